//! Formats and I/O: every file Lambert reads or writes goes through this module (the command
//! line in `main.rs` and `cli/` aside), so that the rest of the library is deterministic and
//! testable without a file system.
//!
//! - `gltf`: glTF 2.0 import into a `Scene`.
//! - `baked`: the baked glTF's schema, written and read back (for rendering).
//! - `image`: PNG (tone-mapped, false colour with a legend) and OpenEXR images.
//! - `points`: sensor points files and the CSV of their readings.
//! - `epw`: EnergyPlus weather files.
//!
//! Every output is written to a temporary name beside its place and renamed when complete, so a
//! failed run never leaves a half-written file.

pub mod baked;
pub mod epw;
pub mod gltf;
pub mod image;
pub mod points;

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// Read a text file whole.
///
/// # Errors
/// The file cannot be read, or is not UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// Write `bytes` to a temporary file beside `path`, then rename it into place.
///
/// # Errors
/// Creating, writing or renaming failed; the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = temporary_name(path);
    let result = std::fs::write(&tmp, bytes).and_then(|_| std::fs::rename(&tmp, path));
    result.map_err(|source| {
        let _ = std::fs::remove_file(&tmp);
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    })
}

fn temporary_name(path: &Path) -> PathBuf {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    path.with_file_name(format!(".{name}.{}.partial", std::process::id()))
}

/// Create a directory and its parents (for outputs).
///
/// # Errors
/// It cannot be created.
pub fn create_dir(path: &Path) -> Result<()> {
    std::fs::create_dir_all(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// An output directory and what has been written into it.
pub struct OutputDir {
    pub directory: PathBuf,
    pub files: Vec<PathBuf>,
}

impl OutputDir {
    /// The directory, created if missing.
    ///
    /// # Errors
    /// It cannot be created.
    pub fn create(directory: PathBuf) -> Result<OutputDir> {
        create_dir(&directory)?;
        Ok(OutputDir {
            directory,
            files: Vec::new(),
        })
    }

    /// A path in the directory, listed as written (its writer writes it atomically).
    pub fn path(&mut self, name: String) -> PathBuf {
        let p = self.directory.join(name);
        self.files.push(p.clone());
        p
    }

    /// Write `bytes` as `name` in the directory.
    ///
    /// # Errors
    /// The file cannot be written.
    pub fn bytes(&mut self, name: String, bytes: &[u8]) -> Result<()> {
        let p = self.path(name);
        write_atomic(&p, bytes)
    }
}
