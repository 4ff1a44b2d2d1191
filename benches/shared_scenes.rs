//! The shared scenes: real models made by others (`../shared/models/`, with their licences in
//! their folders and `../shared/models/README.md`), used by the benchmarks in place and never
//! copied into this repository. A checkout without them skips those scenes and says so.

use std::path::Path;

/// `path` when the shared scene is there; otherwise a line on stderr saying it is skipped.
pub fn shared(path: &'static str) -> Option<&'static str> {
    if Path::new(path).exists() {
        return Some(path);
    }
    eprintln!(
        "skipping {path}: the shared scenes (../shared/models, made by others) are not beside this checkout"
    );
    None
}
