//! Luminaire photometry: the candela table of an IES LM-63 file (the 1986, 1991, 1995, 2002 and
//! 2019 revisions; photometric type C) or a EULUMDAT file (symmetry indicators 0 to 4), read by
//! `io::photometry` into one full table over `gamma` (0 at nadir to 180 at zenith) and `C` (0
//! to 360, counter-clockwise seen from above), and interpolated smoothly in both angles.
//!
//! The file's intensities are multiplied as LM-63-2002 section 5 defines: by the candela
//! multiplier, the ballast factor and (1991 and 1995 files) the ballast-lamp photometric factor;
//! with `TILT=INCLUDE`, by the tilt factor at the luminaire's tilt. The lamp lumens only name
//! what the table was measured with (-1: absolute photometry); they scale nothing.

use std::f64::consts::PI;
use std::path::PathBuf;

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
    /// The file.
    pub file: PathBuf,
    /// The line, 1-based (0: the file as a whole).
    pub line: usize,
    /// What is wrong.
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

impl Photometry {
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
    pub(crate) fn assemble(mut p: Photometry, symmetry: Symmetry) -> Photometry {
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
pub(crate) enum Symmetry {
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
