//! `relight` as a library call: a baked file with light groups in, the same file with the
//! groups dimmed out (`io::relight`), written as one set, never over its input.

use super::require_extension;
use crate::error::Result;
use crate::io::relight::{relight, Relit};
use crate::io::Outputs;
use std::collections::BTreeMap;
use std::path::Path;

/// Relight the baked file `input` by `factors` (group name to factor; groups not named keep
/// 1) into `output` (`.glb`, or `.gltf` with a `.bin` beside it).
///
/// # Errors
/// As `io::relight::relight`; or the output cannot be written, or would replace the input.
pub fn run(input: &Path, output: &Path, factors: &BTreeMap<String, f64>) -> Result<Relit> {
    require_extension(output, &["glb", "gltf"], ".glb or .gltf")?;
    let inputs = crate::io::gltf::files_of(input);
    let mut outputs = Outputs::plan(&inputs, &[output])?;
    let (files, relit) = relight(input, output, factors)?;
    files.stage(&mut outputs)?;
    outputs.commit()?;
    files.remove_replaced();
    Ok(relit)
}
