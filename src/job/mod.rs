//! The `bake`, `relight` and `render` commands as library calls: typed settings in, files written through
//! `io`, typed results back for the caller to print. (A study is `study::run`.)

pub mod bake;
pub mod relight;
pub mod render;

use crate::error::{Error, Result};
use std::path::Path;

/// Refuse an output whose extension is none of `allowed`.
fn require_extension(output: &Path, allowed: &[&str], what: &str) -> Result<()> {
    let ok = output
        .extension()
        .map(|e| allowed.iter().any(|a| e.eq_ignore_ascii_case(a)))
        .unwrap_or(false);
    if ok {
        return Ok(());
    }
    Err(Error::Unusable {
        path: output.to_path_buf(),
        message: format!("the output must end in {what}"),
    })
}
