//! What both photometric readers check a number against: the limits of a table, and the error
//! naming the line.

use crate::scene::photometry::PhotometryError;

/// More angles than this in either direction are refused: no goniophotometer measures them,
/// and the table would be the memory.
pub(super) const MAX_ANGLES: usize = 10_000;
/// Intensities above this are refused, cd (a lighthouse is about 2e7).
pub(super) const MAX_CANDELA: f64 = 1e9;

/// `v` where it is positive, else the error naming `what` at `line`.
pub(super) fn positive(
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
pub(super) fn scaled(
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

/// `v` as a count of angles, else the error naming `what` at `line`.
pub(super) fn whole(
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
