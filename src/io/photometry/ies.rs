//! IES LM-63 (the 1986, 1991, 1995, 2002 and 2019 revisions; photometric type C).

use super::fields::{positive, scaled, whole};
use crate::scene::photometry::{Photometry, PhotometryError, Symmetry};
use std::path::Path;

/// A malformed file's error at a line (1-based), naming the file.
type Fail<'a> = dyn Fn(usize, String) -> PhotometryError + 'a;

/// Parse the text of an IES LM-63 file read from `path`.
///
/// # Errors
/// A malformed file, naming the line.
// Long: the LM-63 header fields in the file's order, each read and checked with its own error.
pub fn parse_ies(text: &str, path: &Path) -> Result<Photometry, PhotometryError> {
    let fail = |line: usize, message: String| PhotometryError {
        file: path.to_path_buf(),
        line,
        message,
    };
    let lines: Vec<&str> = text.lines().collect();
    let revision = revision(lines.first().copied());
    let (tilt_line, label) = keywords(&lines, usize::from(revision != 1986), &fail)?;
    let tilt_value = lines[tilt_line]
        .split_once('=')
        .map(|(_, v)| v.trim().to_ascii_uppercase())
        .ok_or_else(|| fail(tilt_line + 1, "TILT line without '='".into()))?;
    let mut next = Numbers::after(&lines, tilt_line, path, &fail)?;
    let tilt = tilt(&tilt_value, tilt_line, &mut next, &fail)?;
    let (lamps, _) = next.next("the number of lamps")?;
    let (lumens, _) = next.next("the lumens per lamp")?;
    let (multiplier, line) = next.next("the candela multiplier")?;
    let multiplier = positive(multiplier, line, "candela multiplier", &fail)?;
    let (n_vertical, line) = next.next("the number of vertical angles")?;
    let n_vertical = whole(n_vertical, line, "number of vertical angles", &fail)?;
    let (n_horizontal, line) = next.next("the number of horizontal angles")?;
    let n_horizontal = whole(n_horizontal, line, "number of horizontal angles", &fail)?;
    let (kind, line) = next.next("the photometric type")?;
    photometric_type(kind, line, &fail)?;
    let (units, line) = next.next("the units type")?;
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
    let (width, _) = next.next("the luminous width")?;
    let (length, _) = next.next("the luminous length")?;
    let (height, _) = next.next("the luminous height")?;
    let (ballast, line) = next.next("the ballast factor")?;
    let ballast = positive(ballast, line, "ballast factor", &fail)?;
    let (lamp_factor, line) = next.next("the ballast-lamp photometric factor")?;
    let lamp_factor = positive(lamp_factor, line, "ballast-lamp photometric factor", &fail)?;
    // LM-63-2002 reserves the field ("future use", 1); the 1991 and 1995 revisions
    // define it as a factor on the intensities.
    let lamp_factor = if revision >= 2002 { 1.0 } else { lamp_factor };
    let (watts, _) = next.next("the input watts")?;
    let vertical = next.angles(n_vertical, "vertical angle", &fail)?;
    let horizontal = next.angles(n_horizontal, "horizontal angle", &fail)?;
    let symmetry = symmetry(&vertical, &horizontal, &fail)?;
    let table = next.table(
        n_horizontal,
        n_vertical,
        multiplier * ballast * lamp_factor,
        &fail,
    )?;
    Ok(Photometry::assemble(
        Photometry {
            file: path.to_path_buf(),
            text: std::sync::Arc::from(text),
            gamma_deg: vertical.iter().map(|v| v.0).collect(),
            c_deg: horizontal.iter().map(|h| h.0).collect(),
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

/// The LM-63 revision the first line names (1986 when it names none).
fn revision(first: Option<&str>) -> u32 {
    let Some(first) = first else {
        return 1986;
    };
    let f = first.trim().to_ascii_uppercase();
    if f.starts_with("IESNA:LM-63-2019") || f.starts_with("IES:LM-63-2019") {
        2019
    } else if f.starts_with("IESNA:LM-63-2002") {
        2002
    } else if f.starts_with("IESNA:LM-63-1995") {
        1995
    } else if f.starts_with("IESNA91") {
        1991
    } else {
        1986
    }
}

/// The keyword lines from `at` up to `TILT=`: the index of the `TILT` line, and the
/// `[MANUFAC]`, `[LUMCAT]` and `[LUMINAIRE]` values that label the luminaire.
fn keywords(
    lines: &[&str],
    mut at: usize,
    fail: &Fail,
) -> Result<(usize, Vec<String>), PhotometryError> {
    let mut label = Vec::new();
    loop {
        let Some(line) = lines.get(at) else {
            return Err(fail(at, "no TILT= line: not an IES LM-63 file".into()));
        };
        let t = line.trim();
        if t.to_ascii_uppercase().starts_with("TILT") {
            return Ok((at, label));
        }
        for key in ["[MANUFAC]", "[LUMCAT]", "[LUMINAIRE]"] {
            if let Some(rest) = t.strip_prefix(key) {
                label.push(rest.trim().to_string());
            }
        }
        at += 1;
    }
}

/// The tilt factors of `TILT=INCLUDE` (none for `TILT=NONE`), against the lamp's tilt angle.
fn tilt(
    value: &str,
    tilt_line: usize,
    next: &mut Numbers,
    fail: &Fail,
) -> Result<Vec<(f64, f64)>, PhotometryError> {
    let mut tilt = Vec::new();
    match value {
        "NONE" => {}
        "INCLUDE" => {
            let (geometry, line) = next.next("the lamp-to-luminaire geometry")?;
            if ![1.0, 2.0, 3.0].contains(&geometry) {
                return Err(fail(line, format!("lamp-to-luminaire geometry {geometry}: must be 1, 2 or 3")));
            }
            let (count, line) = next.next("the number of tilt angles")?;
            let count = whole(count, line, "number of tilt angles", fail)?;
            let angles: Vec<(f64, usize)> =
                (0..count).map(|_| next.next("a tilt angle")).collect::<Result<_, _>>()?;
            for (k, &(a, line)) in angles.iter().enumerate() {
                let (f, _) = next.next("a tilt factor")?;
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
    Ok(tilt)
}

/// Only type C photometry (1) is read.
fn photometric_type(kind: f64, line: usize, fail: &Fail) -> Result<(), PhotometryError> {
    match kind as i64 {
        1 => Ok(()),
        2 | 3 => Err(fail(
            line,
            format!(
                "photometric type {} ({kind}) is not supported: only type C (1)",
                if kind == 2.0 { "B" } else { "A" }
            ),
        )),
        _ => Err(fail(
            line,
            format!("photometric type {kind}: must be 1, 2 or 3"),
        )),
    }
}

/// The symmetry the horizontal angles' range declares (LM-63-2002 5.11), once the vertical
/// angles are found within [0, 180].
fn symmetry(
    vertical: &[(f64, usize)],
    horizontal: &[(f64, usize)],
    fail: &Fail,
) -> Result<Symmetry, PhotometryError> {
    let (first_v, last_v) = (vertical[0], vertical[vertical.len() - 1]);
    if first_v.0 < 0.0 || last_v.0 > 180.0 {
        return Err(fail(
            first_v.1,
            format!(
                "vertical angles run from {} to {}: must lie in [0, 180] (type C)",
                first_v.0, last_v.0
            ),
        ));
    }
    let (first_h, last_h) = (horizontal[0], horizontal[horizontal.len() - 1]);
    Ok(match (first_h.0, last_h.0) {
        (a, _) if horizontal.len() == 1 && a == 0.0 => Symmetry::Axial,
        (a, b) if a == 0.0 && b == 90.0 => Symmetry::Quadrant,
        (a, b) if a == 0.0 && b == 180.0 => Symmetry::Bilateral,
        (a, b) if a == 90.0 && b == 270.0 => Symmetry::BilateralAcross,
        (a, b) if a == 0.0 && b == 360.0 => Symmetry::Full,
        (a, b) => {
            return Err(fail(first_h.1, format!("horizontal angles from {a} to {b}: type C needs 0 (one plane), 0-90, 0-180, 90-270 or 0-360")))
        }
    })
}

/// The numbers after `TILT=`, each with the (1-based) line it came from, taken in order.
struct Numbers<'a> {
    path: &'a Path,
    numbers: Vec<(f64, usize)>,
    taken: usize,
    last_line: usize,
}

impl<'a> Numbers<'a> {
    /// Every number on the lines after `tilt_line`, each refused unless finite.
    fn after(
        lines: &[&str],
        tilt_line: usize,
        path: &'a Path,
        fail: &Fail,
    ) -> Result<Numbers<'a>, PhotometryError> {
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
        Ok(Numbers {
            path,
            numbers,
            taken: 0,
            last_line: lines.len(),
        })
    }

    /// The next number and its line, or the error that the file ends before `what`.
    fn next(&mut self, what: &str) -> Result<(f64, usize), PhotometryError> {
        let n = self.numbers.get(self.taken).copied();
        self.taken += 1;
        n.ok_or_else(|| PhotometryError {
            file: self.path.to_path_buf(),
            line: self.last_line,
            message: format!("the file ends before {what}"),
        })
    }

    /// `count` angles, each with its line; they must increase.
    fn angles(
        &mut self,
        count: usize,
        what: &str,
        fail: &Fail,
    ) -> Result<Vec<(f64, usize)>, PhotometryError> {
        let mut v: Vec<(f64, usize)> = Vec::with_capacity(count);
        for _ in 0..count {
            let (a, line) = self.next(what)?;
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
    }

    /// The candela table, `n_horizontal` rows of `n_vertical` values times `factor`; the file
    /// must end with it.
    fn table(
        &mut self,
        n_horizontal: usize,
        n_vertical: usize,
        factor: f64,
        fail: &Fail,
    ) -> Result<Vec<Vec<f64>>, PhotometryError> {
        let mut table = Vec::with_capacity(n_horizontal);
        for _ in 0..n_horizontal {
            let mut row = Vec::with_capacity(n_vertical);
            for _ in 0..n_vertical {
                let (v, line) = self.next("a candela value")?;
                row.push(scaled(v, factor, line, "candela value", fail)?);
            }
            table.push(row);
        }
        if let Ok((_, line)) = self.next("") {
            return Err(fail(
                line,
                format!("more numbers than {n_horizontal} x {n_vertical} candela values"),
            ));
        }
        Ok(table)
    }
}
