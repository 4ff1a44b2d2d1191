//! Luminaire photometry: the candela table of an IES LM-63 file (the 1986, 1991, 1995, 2002 and
//! 2019 revisions; photometric type C) or a EULUMDAT file (symmetry indicators 0 to 4), read
//! into one full table over `gamma` (0 at nadir to
//! 180 at zenith) and `C` (0 to 360, counter-clockwise seen from above), and interpolated
//! smoothly in both angles.
//!
//! The file's intensities are multiplied as LM-63-2002 section 5 defines: by the candela
//! multiplier, the ballast factor and (1991 and 1995 files) the ballast-lamp photometric factor;
//! with `TILT=INCLUDE`, by the tilt factor at the luminaire's tilt. The lamp lumens only name
//! what the table was measured with (-1: absolute photometry); they scale nothing.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

/// A luminaire's intensity distribution, in candela.
#[derive(Debug, Clone)]
pub struct Photometry {
    /// Where it was read from.
    pub file: PathBuf,
    /// The file's text, which a baked file carries (`io::baked`), so that it keeps its
    /// luminaires wherever it goes.
    pub text: std::sync::Arc<str>,
    /// Vertical angles, degrees from nadir, ascending, within [0, 180] (no light outside).
    pub gamma_deg: Vec<f64>,
    /// Horizontal angles, degrees, ascending, from 0 to 360 (the last equal to the first
    /// plane, so that interpolation wraps).
    pub c_deg: Vec<f64>,
    /// `candela[c][g]`: intensity toward (`c_deg[c]`, `gamma_deg[g]`) with every factor
    /// applied, cd.
    pub candela: Vec<Vec<f64>>,
    /// Tilt factors against the lamp's tilt angle (degrees), from `TILT=INCLUDE`; empty for
    /// `TILT=NONE`.
    pub tilt: Vec<(f64, f64)>,
    /// The luminous opening: its size along C0-C180, along C90-C270, and its height, metres
    /// (negative sizes: a round opening of that diameter, as LM-63 writes it).
    pub opening_m: [f64; 3],
    /// Input watts, if the file gives them.
    pub watts: Option<f64>,
    /// Rated lumens of all the lamps (`None` for absolute photometry).
    pub lamp_lumens: Option<f64>,
    /// `[MANUFAC]`, `[LUMCAT]`, `[LUMINAIRE]` as the file has them, for the report.
    pub label: String,
    /// Luminous flux of the table (`flux_lm`), lm.
    pub flux: f64,
}

/// A file that cannot be read as photometry: the file, the line (1-based) and why.
#[derive(Debug, Clone, PartialEq)]
pub struct PhotometryError {
    pub file: PathBuf,
    pub line: usize,
    pub message: String,
}

impl std::fmt::Display for PhotometryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.file.display(), self.message)
        } else {
            write!(f, "{}:{}: {}", self.file.display(), self.line, self.message)
        }
    }
}

/// More angles than this in either direction are refused: no goniophotometer measures them,
/// and the table would be the memory.
const MAX_ANGLES: usize = 10_000;

/// Intensities above this are refused, cd (a lighthouse is about 2e7).
const MAX_CANDELA: f64 = 1e9;

impl Photometry {
    /// Parse the text of a photometric file read from `path`: EULUMDAT for a `.ldt` name, IES
    /// LM-63 otherwise (`io::luminaires::read_photometry` reads the file).
    ///
    /// # Errors
    /// A malformed file, naming the line.
    pub fn parse(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
        let ldt = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("ldt"));
        if ldt {
            Photometry::parse_ldt(text, path)
        } else {
            Photometry::parse_ies(text, path)
        }
    }

    /// Parse the text of a EULUMDAT (`.ldt`) file read from `path`: one field a line, the
    /// intensities in cd per 1,000 lm of lamp flux, times the lamps' total flux (the first
    /// set of lamps) and the conversion factor (line 24).
    ///
    /// # Errors
    /// A malformed file, naming the line.
    pub fn parse_ldt(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
        let fail = |line: usize, message: String| PhotometryError {
            file: path.to_path_buf(),
            line,
            message,
        };
        let lines: Vec<&str> = text.lines().collect();
        let field = |k: usize| -> Result<&str, PhotometryError> {
            lines
                .get(k - 1)
                .map(|l| l.trim())
                .ok_or_else(|| fail(lines.len(), format!("the file ends before line {k}")))
        };
        let number = |k: usize, what: &str| -> Result<f64, PhotometryError> {
            let t = field(k)?;
            let v: f64 = t
                .replace(',', ".")
                .parse()
                .map_err(|_| fail(k, format!("{what}: '{t}' is not a number")))?;
            if !v.is_finite() {
                return Err(fail(k, format!("{what}: '{t}' is not finite")));
            }
            Ok(v)
        };
        let count = |k: usize, what: &str, least: f64| -> Result<usize, PhotometryError> {
            let v = number(k, what)?;
            if v.fract() != 0.0 || v < least || v > MAX_ANGLES as f64 {
                return Err(fail(
                    k,
                    format!("{what} {v}: must be a whole number from {least} to {MAX_ANGLES}"),
                ));
            }
            Ok(v as usize)
        };
        let symmetry = match count(3, "symmetry indicator Isym", 0.0)? {
            0 => Symmetry::Full,
            1 => Symmetry::Axial,
            2 => Symmetry::Bilateral,
            3 => Symmetry::BilateralAcross,
            4 => Symmetry::Quadrant,
            i => {
                return Err(fail(
                    3,
                    format!("symmetry indicator Isym {i}: must be 0 to 4"),
                ))
            }
        };
        let mc = count(4, "number of C planes Mc", 1.0)?;
        let ng = count(6, "number of intensities per plane Ng", 1.0)?;
        let label = [9, 10]
            .iter()
            .filter_map(|&k| field(k).ok())
            .filter(|t| !t.is_empty())
            .collect::<Vec<_>>()
            .join(" ");
        let mm = 1e-3;
        // The luminous area: length (or diameter, width 0) and width, and its mean height.
        let (length, width) = (
            number(16, "luminous length")?,
            number(17, "luminous width")?,
        );
        let heights: Vec<f64> = (18..=21)
            .map(|k| number(k, "luminous height"))
            .collect::<Result<_, _>>()?;
        let height = heights.iter().sum::<f64>() / 4.0;
        let conversion = positive(
            number(24, "conversion factor")?,
            24,
            "conversion factor",
            &fail,
        )?;
        let sets = count(26, "number of lamp sets", 1.0)?;
        // Per set, one line each of: lamp count, type, total flux, colour temperature,
        // colour rendering, watts.
        let at = |field: usize, set: usize| 27 + field * sets + set;
        let lamp_flux = positive(
            number(at(2, 0), "total lamp flux")?,
            at(2, 0),
            "total lamp flux",
            &fail,
        )?;
        let watts = number(at(5, 0), "wattage")?;
        let after_sets = 27 + 6 * sets;
        // Ten direct ratios, then the C angles and the gamma angles.
        let c_first = after_sets + 10;
        let angles = |first: usize, n: usize, what: &str| -> Result<Vec<f64>, PhotometryError> {
            let mut v: Vec<f64> = Vec::with_capacity(n);
            for k in first..first + n {
                let a = number(k, what)?;
                if v.last().is_some_and(|&p| a <= p) {
                    return Err(fail(k, format!("{what}s must increase")));
                }
                v.push(a);
            }
            Ok(v)
        };
        let c_all = angles(c_first, mc, "C angle")?;
        let g_first = c_first + mc;
        let gamma = angles(g_first, ng, "gamma angle")?;
        if gamma[0] < 0.0 || gamma[ng - 1] > 180.0 {
            return Err(fail(g_first, "gamma angles must lie in [0, 180]".into()));
        }
        if c_all[0] < 0.0 || c_all[mc - 1] >= 360.0 {
            return Err(fail(c_first, "C angles must lie in [0, 360)".into()));
        }
        // The planes the file holds for its symmetry.
        let kept: Vec<f64> = match symmetry {
            Symmetry::Full => c_all.clone(),
            Symmetry::Axial => vec![0.0],
            Symmetry::Bilateral => c_all.iter().copied().filter(|&c| c <= 180.0).collect(),
            Symmetry::BilateralAcross => c_all
                .iter()
                .copied()
                .filter(|&c| (90.0..=270.0).contains(&c))
                .collect(),
            Symmetry::Quadrant => c_all.iter().copied().filter(|&c| c <= 90.0).collect(),
        };
        let factor = lamp_flux / 1000.0 * conversion;
        let mut table = Vec::with_capacity(kept.len());
        let mut k = g_first + ng;
        for _ in &kept {
            let mut row = Vec::with_capacity(ng);
            for _ in 0..ng {
                row.push(scaled(
                    number(k, "intensity")?,
                    factor,
                    k,
                    "intensity",
                    &fail,
                )?);
                k += 1;
            }
            table.push(row);
        }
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

    /// Parse the text of an IES LM-63 file read from `path`.
    ///
    /// # Errors
    /// A malformed file, naming the line.
    pub fn parse_ies(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
        let fail = |line: usize, message: String| PhotometryError {
            file: path.to_path_buf(),
            line,
            message,
        };
        let lines: Vec<&str> = text.lines().collect();
        let mut at = 0;
        let mut label = Vec::new();
        let mut revision = 1986;
        if let Some(first) = lines.first() {
            let f = first.trim().to_ascii_uppercase();
            if f.starts_with("IESNA:LM-63-2019") || f.starts_with("IES:LM-63-2019") {
                revision = 2019;
            } else if f.starts_with("IESNA:LM-63-2002") {
                revision = 2002;
            } else if f.starts_with("IESNA:LM-63-1995") {
                revision = 1995;
            } else if f.starts_with("IESNA91") {
                revision = 1991;
            }
            if revision != 1986 {
                at = 1;
            }
        }
        // Keyword lines up to TILT=.
        let tilt_line = loop {
            let Some(line) = lines.get(at) else {
                return Err(fail(at, "no TILT= line: not an IES LM-63 file".into()));
            };
            let t = line.trim();
            if t.to_ascii_uppercase().starts_with("TILT") {
                break at;
            }
            for key in ["[MANUFAC]", "[LUMCAT]", "[LUMINAIRE]"] {
                if let Some(rest) = t.strip_prefix(key) {
                    label.push(rest.trim().to_string());
                }
            }
            at += 1;
        };
        let tilt_value = lines[tilt_line]
            .split_once('=')
            .map(|(_, v)| v.trim().to_ascii_uppercase())
            .ok_or_else(|| fail(tilt_line + 1, "TILT line without '='".into()))?;
        // The numbers after TILT=, with the line each came from.
        let mut numbers = Vec::new();
        for (k, line) in lines.iter().enumerate().skip(tilt_line + 1) {
            for word in line.split(|c: char| c.is_whitespace() || c == ',') {
                if word.is_empty() {
                    continue;
                }
                let v: f64 = word
                    .parse()
                    .map_err(|_| fail(k + 1, format!("'{word}' is not a number")))?;
                if !v.is_finite() {
                    return Err(fail(k + 1, format!("'{word}' is not finite")));
                }
                numbers.push((v, k + 1));
            }
        }
        let last_line = lines.len();
        let mut next = {
            let mut i = 0;
            move |what: &str| -> Result<(f64, usize), PhotometryError> {
                let n = numbers.get(i).copied();
                i += 1;
                n.ok_or_else(|| PhotometryError {
                    file: path.to_path_buf(),
                    line: last_line,
                    message: format!("the file ends before {what}"),
                })
            }
        };
        let mut tilt = Vec::new();
        match tilt_value.as_str() {
            "NONE" => {}
            "INCLUDE" => {
                let (geometry, line) = next("the lamp-to-luminaire geometry")?;
                if ![1.0, 2.0, 3.0].contains(&geometry) {
                    return Err(fail(line, format!("lamp-to-luminaire geometry {geometry}: must be 1, 2 or 3")));
                }
                let (count, line) = next("the number of tilt angles")?;
                let count = whole(count, line, "number of tilt angles", &fail)?;
                let angles: Vec<(f64, usize)> =
                    (0..count).map(|_| next("a tilt angle")).collect::<Result<_, _>>()?;
                for (k, &(a, line)) in angles.iter().enumerate() {
                    let (f, _) = next("a tilt factor")?;
                    if k > 0 && a <= angles[k - 1].0 {
                        return Err(fail(line, "tilt angles must increase".into()));
                    }
                    if f < 0.0 {
                        return Err(fail(line, format!("tilt factor {f} is negative")));
                    }
                    tilt.push((a, f));
                }
            }
            other => {
                return Err(fail(
                    tilt_line + 1,
                    format!("TILT={other}: a separate tilt file is not supported (give TILT=NONE or TILT=INCLUDE)"),
                ))
            }
        }
        let (lamps, _) = next("the number of lamps")?;
        let (lumens, _) = next("the lumens per lamp")?;
        let (multiplier, line) = next("the candela multiplier")?;
        let multiplier = positive(multiplier, line, "candela multiplier", &fail)?;
        let (n_vertical, line) = next("the number of vertical angles")?;
        let n_vertical = whole(n_vertical, line, "number of vertical angles", &fail)?;
        let (n_horizontal, line) = next("the number of horizontal angles")?;
        let n_horizontal = whole(n_horizontal, line, "number of horizontal angles", &fail)?;
        let (kind, line) = next("the photometric type")?;
        match kind as i64 {
            1 => {}
            2 | 3 => {
                return Err(fail(
                    line,
                    format!(
                        "photometric type {} ({kind}) is not supported: only type C (1)",
                        if kind == 2.0 { "B" } else { "A" }
                    ),
                ))
            }
            _ => {
                return Err(fail(
                    line,
                    format!("photometric type {kind}: must be 1, 2 or 3"),
                ))
            }
        }
        let (units, line) = next("the units type")?;
        let to_metres = match units as i64 {
            1 => 0.3048,
            2 => 1.0,
            _ => {
                return Err(fail(
                    line,
                    format!("units type {units}: must be 1 (feet) or 2 (metres)"),
                ))
            }
        };
        let (width, _) = next("the luminous width")?;
        let (length, _) = next("the luminous length")?;
        let (height, _) = next("the luminous height")?;
        let (ballast, line) = next("the ballast factor")?;
        let ballast = positive(ballast, line, "ballast factor", &fail)?;
        let (lamp_factor, line) = next("the ballast-lamp photometric factor")?;
        let lamp_factor = positive(lamp_factor, line, "ballast-lamp photometric factor", &fail)?;
        // LM-63-2002 reserves the field ("future use", 1); the 1991 and 1995 revisions
        // define it as a factor on the intensities.
        let lamp_factor = if revision >= 2002 { 1.0 } else { lamp_factor };
        let (watts, _) = next("the input watts")?;
        let read_angles =
            |count: usize,
             what: &str,
             next: &mut dyn FnMut(&str) -> Result<(f64, usize), PhotometryError>| {
                let mut v: Vec<(f64, usize)> = Vec::with_capacity(count);
                for _ in 0..count {
                    let (a, line) = next(what)?;
                    if let Some(&(prev, _)) = v.last() {
                        if a <= prev {
                            return Err(fail(
                                line,
                                format!("{what}s must increase ({prev} then {a})"),
                            ));
                        }
                    }
                    v.push((a, line));
                }
                Ok(v)
            };
        let vertical = read_angles(n_vertical, "vertical angle", &mut next)?;
        let horizontal = read_angles(n_horizontal, "horizontal angle", &mut next)?;
        let (first_v, last_v) = (vertical[0], vertical[n_vertical - 1]);
        if first_v.0 < 0.0 || last_v.0 > 180.0 {
            return Err(fail(
                first_v.1,
                format!(
                    "vertical angles run from {} to {}: must lie in [0, 180] (type C)",
                    first_v.0, last_v.0
                ),
            ));
        }
        let (first_h, last_h) = (horizontal[0], horizontal[n_horizontal - 1]);
        let symmetry = match (first_h.0, last_h.0) {
            (a, _) if n_horizontal == 1 && a == 0.0 => Symmetry::Axial,
            (a, b) if a == 0.0 && b == 90.0 => Symmetry::Quadrant,
            (a, b) if a == 0.0 && b == 180.0 => Symmetry::Bilateral,
            (a, b) if a == 90.0 && b == 270.0 => Symmetry::BilateralAcross,
            (a, b) if a == 0.0 && b == 360.0 => Symmetry::Full,
            (a, b) => {
                return Err(fail(first_h.1, format!("horizontal angles from {a} to {b}: type C needs 0 (one plane), 0-90, 0-180, 90-270 or 0-360")))
            }
        };
        let factor = multiplier * ballast * lamp_factor;
        let mut table = Vec::with_capacity(n_horizontal);
        for _ in 0..n_horizontal {
            let mut row = Vec::with_capacity(n_vertical);
            for _ in 0..n_vertical {
                let (v, line) = next("a candela value")?;
                row.push(scaled(v, factor, line, "candela value", &fail)?);
            }
            table.push(row);
        }
        if let Ok((_, line)) = next("") {
            return Err(fail(
                line,
                format!("more numbers than {n_horizontal} x {n_vertical} candela values"),
            ));
        }
        let gamma: Vec<f64> = vertical.iter().map(|v| v.0).collect();
        let c: Vec<f64> = horizontal.iter().map(|h| h.0).collect();
        Ok(Photometry::assemble(
            Photometry {
                file: path.to_path_buf(),
                text: std::sync::Arc::from(text),
                gamma_deg: gamma,
                c_deg: c,
                candela: table,
                tilt,
                // LM-63-2002 5.9: the length runs along the 0-180 axis, the width along 90-270.
                opening_m: [length * to_metres, width * to_metres, height * to_metres],
                watts: (watts > 0.0).then_some(watts),
                lamp_lumens: (lumens > 0.0).then_some(lumens * lamps),
                label: label.join(" "),
                flux: 0.0,
            },
            symmetry,
        ))
    }

    /// Intensity toward `gamma_deg` from nadir in the plane `c_deg`, cd: cubic Hermite in both
    /// angles with Catmull-Rom slopes over the actual angle steps (C periodic), never
    /// negative; 0 beyond the vertical angles the file gives (LM-63: no light there).
    pub fn intensity(&self, gamma_deg: f64, c_deg: f64) -> f64 {
        let gammas = &self.gamma_deg;
        let (g0, g1) = (gammas[0], gammas[gammas.len() - 1]);
        if gamma_deg < g0 - 1e-9 || gamma_deg > g1 + 1e-9 {
            return 0.0;
        }
        let along_gamma = |row: &Vec<f64>| -> f64 {
            let n = gammas.len();
            if n == 1 {
                return row[0];
            }
            let (i, _) = locate(gammas, gamma_deg);
            let x = |k: isize| gammas[k.clamp(0, n as isize - 1) as usize];
            let y = |k: isize| row[k.clamp(0, n as isize - 1) as usize];
            let k = i as isize;
            hermite(
                [x(k - 1), x(k), x(k + 1), x(k + 2)],
                [y(k - 1), y(k), y(k + 1), y(k + 2)],
                gamma_deg,
            )
        };
        let nc = self.c_deg.len();
        let value = if nc == 1 {
            along_gamma(&self.candela[0])
        } else {
            // The last plane repeats the first at +360: neighbours wrap over the others.
            let c = c_deg.rem_euclid(360.0);
            let (i, _) = locate(&self.c_deg, c);
            let m = (nc - 1) as isize;
            let angle = |k: isize| {
                let wraps = k.div_euclid(m) as f64;
                self.c_deg[k.rem_euclid(m) as usize] + 360.0 * wraps
            };
            let plane = |k: isize| along_gamma(&self.candela[k.rem_euclid(m) as usize]);
            let k = i as isize;
            hermite(
                [angle(k - 1), angle(k), angle(k + 1), angle(k + 2)],
                [plane(k - 1), plane(k), plane(k + 1), plane(k + 2)],
                c,
            )
        };
        value.max(0.0)
    }

    /// A table as a file gives it (the planes its symmetry keeps) made whole: expanded to C
    /// 0-360 and its flux integrated. Both readers end here.
    fn assemble(mut p: Photometry, symmetry: Symmetry) -> Photometry {
        let table = std::mem::take(&mut p.candela);
        (p.c_deg, p.candela) = symmetry.expand(&p.c_deg, table);
        p.flux = p.flux_lm();
        p
    }

    /// The tilt factor of a luminaire aimed along unit `nadir`: at the angle of its nadir
    /// from straight down (world -Y).
    pub fn tilt_factor_aimed(&self, nadir: crate::math::DVec3) -> f64 {
        let tilt = nadir.dot(crate::math::DVec3::NEG_Y).clamp(-1.0, 1.0).acos();
        self.tilt_factor(tilt.to_degrees())
    }

    /// The tilt factor at the lamp's tilt angle (degrees), linear between the file's angles
    /// and held at its ends; 1 for `TILT=NONE`.
    pub fn tilt_factor(&self, tilt_deg: f64) -> f64 {
        if self.tilt.is_empty() {
            return 1.0;
        }
        let angles: Vec<f64> = self.tilt.iter().map(|t| t.0).collect();
        let (i, t) = locate(&angles, tilt_deg);
        let j = (i + 1).min(self.tilt.len() - 1);
        self.tilt[i].1 * (1.0 - t) + self.tilt[j].1 * t
    }

    /// Luminous flux, lm: the interpolated distribution integrated over the sphere,
    /// `sum I(gamma, C) sin(gamma) dgamma dC` by the midpoint rule on a 0.5 degree grid.
    pub fn flux_lm(&self) -> f64 {
        let (ng, nc) = (360, if self.c_deg.len() == 1 { 1 } else { 720 });
        let (dg, dc) = (PI / ng as f64, 2.0 * PI / nc as f64);
        let mut sum = 0.0;
        for i in 0..ng {
            let g = (i as f64 + 0.5) * dg;
            let mut ring = 0.0;
            for j in 0..nc {
                ring += self.intensity(g.to_degrees(), ((j as f64 + 0.5) * dc).to_degrees());
            }
            sum += ring / nc as f64 * g.sin() * dg;
        }
        sum * 2.0 * PI
    }

    /// The largest intensity in the table, cd.
    pub fn peak_cd(&self) -> f64 {
        self.candela.iter().flatten().fold(0.0, |a, &b| a.max(b))
    }
}

/// How the file's horizontal angles cover the circle (LM-63-2002 section 5.16).
#[derive(Debug, Clone, Copy)]
enum Symmetry {
    /// One plane for all C.
    Axial,
    /// 0 to 90, mirrored into each quadrant.
    Quadrant,
    /// 0 to 180, mirrored about the 0-180 plane.
    Bilateral,
    /// 90 to 270, mirrored about the 90-270 plane.
    BilateralAcross,
    /// 0 to 360.
    Full,
}

impl Symmetry {
    /// The table over C from 0 to 360 (the last plane a copy of the first).
    fn expand(self, c: &[f64], table: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
        let mut planes: Vec<(f64, Vec<f64>)> = c.iter().copied().zip(table).collect();
        let mirror = |planes: &mut Vec<(f64, Vec<f64>)>, about: f64| {
            let mirrored: Vec<(f64, Vec<f64>)> = planes
                .iter()
                .map(|(a, row)| ((2.0 * about - a).rem_euclid(360.0), row.clone()))
                .collect();
            planes.extend(mirrored);
        };
        match self {
            Symmetry::Axial => return (vec![0.0], vec![planes.remove(0).1]),
            Symmetry::Quadrant => {
                mirror(&mut planes, 90.0);
                mirror(&mut planes, 180.0);
            }
            Symmetry::Bilateral => mirror(&mut planes, 180.0),
            Symmetry::BilateralAcross => mirror(&mut planes, 90.0),
            Symmetry::Full => {}
        }
        // Sort, drop repeated angles (a mirror's own planes), and close the circle.
        planes.sort_by(|a, b| a.0.total_cmp(&b.0));
        planes.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-9);
        if planes.last().is_some_and(|p| (p.0 - 360.0).abs() < 1e-9) {
            planes.pop();
        }
        let first = planes[0].clone();
        if first.0 > 1e-9 {
            // Full files start at 0; mirrored halves may start past it: wrap the last plane.
            let last = planes.last().cloned().unwrap_or(first.clone());
            planes.insert(0, (last.0 - 360.0, last.1));
        }
        let first = planes[0].clone();
        planes.push((first.0 + 360.0, first.1));
        planes.into_iter().unzip()
    }
}

/// The interval of ascending `angles` holding `x` and where in it (0 to 1), held at the ends.
fn locate(angles: &[f64], x: f64) -> (usize, f64) {
    if angles.len() < 2 || x <= angles[0] {
        return (0, 0.0);
    }
    let n = angles.len();
    if x >= angles[n - 1] {
        return (n - 2, 1.0);
    }
    let i = angles.partition_point(|&a| a <= x) - 1;
    let span = angles[i + 1] - angles[i];
    (
        i,
        if span > 0.0 {
            (x - angles[i]) / span
        } else {
            0.0
        },
    )
}

/// Cubic Hermite through `(x1, y1)` and `(x2, y2)` at `x`, with Catmull-Rom slopes from the
/// neighbours (one-sided where a neighbour repeats an end: clamped tables).
fn hermite(x: [f64; 4], y: [f64; 4], at: f64) -> f64 {
    let h = x[2] - x[1];
    if h <= 0.0 {
        return y[1];
    }
    let slope = |a: usize, b: usize| {
        if x[b] > x[a] {
            (y[b] - y[a]) / (x[b] - x[a])
        } else {
            0.0
        }
    };
    let (m1, m2) = (slope(0, 2), slope(1, 3));
    let t = ((at - x[1]) / h).clamp(0.0, 1.0);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y[1]
        + (t3 - 2.0 * t2 + t) * h * m1
        + (-2.0 * t3 + 3.0 * t2) * y[2]
        + (t3 - t2) * h * m2
}

/// `v` where it is positive, else the error naming `what` at `line`.
fn positive(
    v: f64,
    line: usize,
    what: &str,
    fail: &dyn Fn(usize, String) -> PhotometryError,
) -> Result<f64, PhotometryError> {
    if v > 0.0 {
        Ok(v)
    } else {
        Err(fail(line, format!("{what} {v} must be positive")))
    }
}

/// A table value times the file's `factor`, cd: refused if negative or, scaled, over
/// `MAX_CANDELA`.
fn scaled(
    v: f64,
    factor: f64,
    line: usize,
    what: &str,
    fail: &dyn Fn(usize, String) -> PhotometryError,
) -> Result<f64, PhotometryError> {
    if v < 0.0 {
        return Err(fail(line, format!("{what} {v} is negative")));
    }
    if v * factor > MAX_CANDELA {
        return Err(fail(
            line,
            format!("{what} {v} times the file's factors {factor} is over {MAX_CANDELA:e} cd"),
        ));
    }
    Ok(v * factor)
}

fn whole(
    v: f64,
    line: usize,
    what: &str,
    fail: &dyn Fn(usize, String) -> PhotometryError,
) -> Result<usize, PhotometryError> {
    if v.fract() != 0.0 || v < 1.0 || v > MAX_ANGLES as f64 {
        return Err(fail(
            line,
            format!("{what} {v}: must be a whole number from 1 to {MAX_ANGLES}"),
        ));
    }
    Ok(v as usize)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A type C file with axial symmetry, `I(gamma) = 1000 cos(gamma)` below the horizon.
    fn cosine_ies() -> String {
        let angles: Vec<String> = (0..=18).map(|k| format!("{}", 5 * k)).collect();
        let values: Vec<String> = (0..=18)
            .map(|k| {
                format!(
                    "{:.6}",
                    1000.0 * (5.0 * k as f64).to_radians().cos().max(0.0)
                )
            })
            .collect();
        format!(
            "IESNA:LM-63-2002\n[TEST] cosine\n[MANUFAC] Lambert\nTILT=NONE\n1 -1 1 19 1 1 2 0 0 0\n1 1 40\n{}\n0\n{}\n",
            angles.join(" "),
            values.join(" ")
        )
    }

    #[test]
    fn a_cosine_distribution_reads_back_and_integrates_to_pi_i0() {
        let p = Photometry::parse_ies(&cosine_ies(), Path::new("cos.ies")).unwrap();
        for g in [0.0, 12.5, 33.0, 61.0, 89.0] {
            let want = 1000.0 * f64::to_radians(g).cos();
            for c in [0.0, 47.0, 200.0] {
                assert!((p.intensity(g, c) - want).abs() < 5e-4 * 1000.0, "{g} {c}");
            }
        }
        assert_eq!(p.intensity(120.0, 0.0), 0.0);
        // A Lambertian downlight: Phi = pi I0.
        assert!(
            (p.flux_lm() / (PI * 1000.0) - 1.0).abs() < 2e-3,
            "{}",
            p.flux_lm()
        );
        assert_eq!(p.watts, Some(40.0));
        assert_eq!(p.label, "Lambert");
    }

    #[test]
    fn quadrant_and_bilateral_tables_are_mirrored() {
        // I = 100 + C (degrees) over 0..90, quadrant symmetry: I(C) = I(180 - C) = I(180 + C).
        let text = "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 4 1 2 0 0 0\n1 1 0\n0 90\n0 30 60 90\n100 100 130 130 160 160 190 190\n";
        let p = Photometry::parse_ies(text, Path::new("q.ies")).unwrap();
        for (c, want) in [
            (30.0, 130.0),
            (150.0, 130.0),
            (210.0, 130.0),
            (330.0, 130.0),
            (90.0, 190.0),
            (270.0, 190.0),
        ] {
            assert!(
                (p.intensity(0.0, c) - want).abs() < 1e-9,
                "C {c}: {}",
                p.intensity(0.0, c)
            );
        }
    }

    #[test]
    fn factors_and_tilt_apply() {
        let text = "IESNA:LM-63-1995\nTILT=INCLUDE\n1\n3\n0 45 90\n1 0.9 0.5\n2 1000 2 2 1 1 2 0.6 0.6 0\n0.5 0.8 30\n0 90\n0\n100 50\n";
        let p = Photometry::parse_ies(text, Path::new("t.ies")).unwrap();
        // 100 x multiplier 2 x ballast 0.5 x ballast-lamp factor 0.8 (1995 revision).
        assert!((p.intensity(0.0, 0.0) - 80.0).abs() < 1e-9);
        assert!((p.tilt_factor(22.5) - 0.95).abs() < 1e-12);
        assert_eq!(p.lamp_lumens, Some(2000.0));
    }

    /// A EULUMDAT file with axial symmetry: one plane, `I = 500, 250` cd/klm at 0 and 90
    /// degrees, 2,000 lm of lamps.
    fn axial_ldt() -> Vec<String> {
        let mut l: Vec<String> = [
            "maker", "1", "1", "1", "0", "2", "90", "r", "name", "n", "f", "d",
        ]
        .map(String::from)
        .to_vec();
        l.extend(
            [
                "600", "600", "80", "500", "500", "10", "10", "10", "10", "100", "80", "1", "0",
                "1",
            ]
            .map(String::from),
        );
        l.extend(["2", "LED", "2000", "4000", "90", "30"].map(String::from));
        l.extend((0..10).map(|_| "0.5".to_string()));
        l.extend(["0", "0", "90", "500", "250"].map(String::from));
        l
    }

    #[test]
    fn a_eulumdat_file_reads_in_cd_per_klm_of_its_lamps() {
        let p = Photometry::parse_ldt(&axial_ldt().join("\n"), Path::new("a.ldt")).unwrap();
        assert!((p.intensity(0.0, 123.0) - 1000.0).abs() < 1e-9);
        assert!((p.intensity(90.0, 0.0) - 500.0).abs() < 1e-9);
        assert_eq!(p.watts, Some(30.0));
        assert_eq!(p.lamp_lumens, Some(2000.0));
        assert!((p.opening_m[0] - 0.5).abs() < 1e-12);
        let mut bad = axial_ldt();
        bad[23] = "abc".into();
        let e = Photometry::parse_ldt(&bad.join("\n"), Path::new("a.ldt")).unwrap_err();
        assert_eq!(e.line, 24, "{e}");
        assert!(
            e.to_string().starts_with("a.ldt:24: conversion factor"),
            "{e}"
        );
        let short = axial_ldt()[..40].join("\n");
        let e = Photometry::parse_ldt(&short, Path::new("a.ldt")).unwrap_err();
        assert!(e.message.contains("ends before line"), "{e}");
    }

    #[test]
    fn malformed_files_name_the_line() {
        let cases = [
            ("IESNA:LM-63-2002\n[TEST]\n", 2, "no TILT"),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 x\n0\n1 1\n",
                5,
                "'x' is not a number",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 90\n0\n1\n",
                7,
                "ends before a candela value",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 2 2 0 0 0\n1 1 0\n0 90\n0\n1 1\n",
                3,
                "type B",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n90 0\n0\n1 1\n",
                5,
                "must increase",
            ),
            (
                "IESNA:LM-63-2002\nTILT=NONE\n1 -1 1 2 1 1 2 0 0 0\n1 1 0\n0 90\n0\n1 -1\n",
                7,
                "negative",
            ),
            ("IESNA:LM-63-2002\nTILT=lamp.tlt\n", 2, "tilt file"),
        ];
        for (text, line, says) in cases {
            let e = Photometry::parse_ies(text, Path::new("bad.ies")).unwrap_err();
            assert_eq!(e.line, line, "{e}");
            assert!(e.message.contains(says), "{e}");
            assert!(
                e.to_string().starts_with(&format!("bad.ies:{line}: ")),
                "{e}"
            );
        }
    }
}
