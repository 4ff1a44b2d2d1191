//! EULUMDAT (`.ldt`): one field a line, intensities in cd per 1,000 lm of lamp flux.

use super::fields::{positive, scaled, MAX_ANGLES};
use crate::scene::photometry::{Photometry, PhotometryError, Symmetry};
use std::path::Path;

/// Parse the text of a EULUMDAT (`.ldt`) file read from `path`: one field a line, the
/// intensities in cd per 1,000 lm of lamp flux, times the lamps' total flux (the first
/// set of lamps) and the conversion factor (line 24).
///
/// # Errors
/// A malformed file, naming the line.
// Long: the EULUMDAT fields in the file's line order, each read and checked with its own error.
pub fn parse_ldt(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
    let f = Fields {
        lines: text.lines().collect(),
        path,
    };
    let symmetry = match f.count(3, "symmetry indicator Isym", 0.0)? {
        0 => Symmetry::Full,
        1 => Symmetry::Axial,
        2 => Symmetry::Bilateral,
        3 => Symmetry::BilateralAcross,
        4 => Symmetry::Quadrant,
        i => return Err(f.fail(3, format!("symmetry indicator Isym {i}: must be 0 to 4"))),
    };
    let mc = f.count(4, "number of C planes Mc", 1.0)?;
    let ng = f.count(6, "number of intensities per plane Ng", 1.0)?;
    let label = [9, 10]
        .iter()
        .filter_map(|&k| f.field(k).ok())
        .filter(|t| !t.is_empty())
        .collect::<Vec<_>>()
        .join(" ");
    let mm = 1e-3;
    // The luminous area: length (or diameter, width 0) and width, and its mean height.
    let (length, width) = (
        f.number(16, "luminous length")?,
        f.number(17, "luminous width")?,
    );
    let heights: Vec<f64> = (18..=21)
        .map(|k| f.number(k, "luminous height"))
        .collect::<Result<_, _>>()?;
    let height = heights.iter().sum::<f64>() / 4.0;
    let fail = |line: usize, message: String| f.fail(line, message);
    let conversion = positive(
        f.number(24, "conversion factor")?,
        24,
        "conversion factor",
        &fail,
    )?;
    let sets = f.count(26, "number of lamp sets", 1.0)?;
    // Per set, one line each of: lamp count, type, total flux, colour temperature,
    // colour rendering, watts.
    let at = |field: usize, set: usize| 27 + field * sets + set;
    let lamp_flux = positive(
        f.number(at(2, 0), "total lamp flux")?,
        at(2, 0),
        "total lamp flux",
        &fail,
    )?;
    let watts = f.number(at(5, 0), "wattage")?;
    let after_sets = 27 + 6 * sets;
    // Ten direct ratios, then the C angles and the gamma angles.
    let c_first = after_sets + 10;
    let c_all = f.angles(c_first, mc, "C angle")?;
    let g_first = c_first + mc;
    let gamma = f.angles(g_first, ng, "gamma angle")?;
    if gamma[0] < 0.0 || gamma[ng - 1] > 180.0 {
        return Err(f.fail(g_first, "gamma angles must lie in [0, 180]".into()));
    }
    if c_all[0] < 0.0 || c_all[mc - 1] >= 360.0 {
        return Err(f.fail(c_first, "C angles must lie in [0, 360)".into()));
    }
    let kept = kept_planes(symmetry, &c_all);
    let factor = lamp_flux / 1000.0 * conversion;
    let table = f.table(kept.len(), ng, g_first + ng, factor)?;
    Ok(Photometry::assemble(
        Photometry {
            file: path.to_path_buf(),
            text: std::sync::Arc::from(text),
            gamma_deg: gamma,
            c_deg: kept,
            candela: table,
            tilt: Vec::new(),
            // EULUMDAT's length runs along C0-C180 and its width along C90-C270 (a round
            // area: width 0, as LM-63's negative width).
            opening_m: if width > 0.0 {
                [length * mm, width * mm, height * mm]
            } else {
                [-length * mm, -length * mm, height * mm]
            },
            watts: (watts > 0.0).then_some(watts),
            lamp_lumens: Some(lamp_flux),
            label,
            flux: 0.0,
        },
        symmetry,
    ))
}

/// The C planes a file holds for its symmetry, of all `c_all` it lists.
fn kept_planes(symmetry: Symmetry, c_all: &[f64]) -> Vec<f64> {
    match symmetry {
        Symmetry::Full => c_all.to_vec(),
        Symmetry::Axial => vec![0.0],
        Symmetry::Bilateral => c_all.iter().copied().filter(|&c| c <= 180.0).collect(),
        Symmetry::BilateralAcross => c_all
            .iter()
            .copied()
            .filter(|&c| (90.0..=270.0).contains(&c))
            .collect(),
        Symmetry::Quadrant => c_all.iter().copied().filter(|&c| c <= 90.0).collect(),
    }
}

/// A EULUMDAT file's lines, read by their (1-based) line number, as the format numbers its
/// fields.
struct Fields<'a> {
    lines: Vec<&'a str>,
    path: &'a Path,
}

impl Fields<'_> {
    /// The error at `line`, naming the file.
    fn fail(&self, line: usize, message: String) -> PhotometryError {
        PhotometryError {
            file: self.path.to_path_buf(),
            line,
            message,
        }
    }

    /// Line `k`, trimmed.
    fn field(&self, k: usize) -> Result<&str, PhotometryError> {
        self.lines
            .get(k - 1)
            .map(|l| l.trim())
            .ok_or_else(|| self.fail(self.lines.len(), format!("the file ends before line {k}")))
    }

    /// Line `k` as a finite number (a decimal comma read as a point).
    fn number(&self, k: usize, what: &str) -> Result<f64, PhotometryError> {
        let t = self.field(k)?;
        let v: f64 = t
            .replace(',', ".")
            .parse()
            .map_err(|_| self.fail(k, format!("{what}: '{t}' is not a number")))?;
        if !v.is_finite() {
            return Err(self.fail(k, format!("{what}: '{t}' is not finite")));
        }
        Ok(v)
    }

    /// Line `k` as a whole number from `least` to `MAX_ANGLES`.
    fn count(&self, k: usize, what: &str, least: f64) -> Result<usize, PhotometryError> {
        let v = self.number(k, what)?;
        if v.fract() != 0.0 || v < least || v > MAX_ANGLES as f64 {
            return Err(self.fail(
                k,
                format!("{what} {v}: must be a whole number from {least} to {MAX_ANGLES}"),
            ));
        }
        Ok(v as usize)
    }

    /// `n` angles from line `first` on; they must increase.
    fn angles(&self, first: usize, n: usize, what: &str) -> Result<Vec<f64>, PhotometryError> {
        let mut v: Vec<f64> = Vec::with_capacity(n);
        for k in first..first + n {
            let a = self.number(k, what)?;
            if v.last().is_some_and(|&p| a <= p) {
                return Err(self.fail(k, format!("{what}s must increase")));
            }
            v.push(a);
        }
        Ok(v)
    }

    /// `planes` rows of `ng` intensities from line `first` on, each times `factor`, cd.
    fn table(
        &self,
        planes: usize,
        ng: usize,
        first: usize,
        factor: f64,
    ) -> Result<Vec<Vec<f64>>, PhotometryError> {
        let fail = |line: usize, message: String| self.fail(line, message);
        let mut table = Vec::with_capacity(planes);
        let mut k = first;
        for _ in 0..planes {
            let mut row = Vec::with_capacity(ng);
            for _ in 0..ng {
                row.push(scaled(
                    self.number(k, "intensity")?,
                    factor,
                    k,
                    "intensity",
                    &fail,
                )?);
                k += 1;
            }
            table.push(row);
        }
        Ok(table)
    }
}
