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
//! failed run never leaves a half-written file; a run's outputs are one set (`Outputs`): checked
//! against its inputs and their folders before the work starts, renamed together at the end.

pub mod baked;
pub mod epw;
pub mod gltf;
pub mod image;
pub mod luminaires;
pub mod photometry;
pub mod points;
pub mod radiance;
pub mod relight;
pub mod viewer;

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Read an input file whole: under MPI rank 0 reads it and every rank gets its bytes
/// (`cluster::read_at_root`; every rank calls this at the same point).
///
/// # Errors
/// The file cannot be read.
pub fn read_input(path: &Path) -> Result<Vec<u8>> {
    crate::cluster::read_at_root(|| std::fs::read(path).map_err(|e| e.to_string())).map_err(
        |text| Error::Io {
            path: path.to_path_buf(),
            source: std::io::Error::other(text),
        },
    )
}

/// Read a text input whole (`read_input`).
///
/// # Errors
/// The file cannot be read, or is not UTF-8.
pub fn read_text(path: &Path) -> Result<String> {
    String::from_utf8(read_input(path)?).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("stream did not contain valid UTF-8 ({e})"),
        ),
    })
}

/// Write `bytes` to a temporary file beside `path`, then rename it into place (one file on its
/// own, such as a preview; a run's outputs go through [`Outputs`] as one set).
///
/// # Errors
/// Creating, writing or renaming failed; the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    if !crate::cluster::is_root() {
        // Rank 0 of an MPI run writes every output (`crate::cluster`).
        return Ok(());
    }
    let tmp = write_temporary(path, bytes)?;
    std::fs::rename(&tmp, path).map_err(|source| {
        forget_temporary(&tmp, true);
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    })?;
    forget_temporary(&tmp, false);
    Ok(())
}

/// Temporary files this process has written and not yet renamed or removed: what a signal
/// handler removes before the process exits (`remove_temporaries`).
static TEMPORARIES: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn temporaries() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    TEMPORARIES.lock().unwrap_or_else(|p| p.into_inner())
}

/// Write `bytes` to a fresh temporary name beside `path` (listed for `remove_temporaries`).
fn write_temporary(path: &Path, bytes: &[u8]) -> Result<PathBuf> {
    let tmp = temporary_name(path);
    temporaries().push(tmp.clone());
    std::fs::write(&tmp, bytes).map_err(|source| {
        forget_temporary(&tmp, true);
        Error::Io {
            path: path.to_path_buf(),
            source,
        }
    })?;
    Ok(tmp)
}

/// Take `tmp` off the list of temporaries, removing the file when `remove`.
fn forget_temporary(tmp: &Path, remove: bool) {
    if remove {
        let _ = std::fs::remove_file(tmp);
    }
    temporaries().retain(|t| t != tmp);
}

/// Remove every temporary file this process has not renamed into place: for a signal
/// handler (SIGINT, SIGTERM) before it exits, so that an interrupted run leaves every
/// previous output as it was and nothing of its own.
pub fn remove_temporaries() {
    for t in temporaries().drain(..) {
        let _ = std::fs::remove_file(t);
    }
}

fn temporary_name(path: &Path) -> PathBuf {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let k = COUNTER.fetch_add(1, Ordering::Relaxed);
    path.with_file_name(format!(".{name}.{}.{k}.partial", std::process::id()))
}

/// The files one run writes, as one set: each output is checked before the work starts (it is
/// none of the run's inputs, by file identity, and its folder takes a new file), written to a
/// temporary name when it is ready, and all are renamed into place together at the end
/// (`commit`), in the order they were staged. A run that fails or is dropped before `commit`
/// removes its temporaries and leaves every previous output as it was.
pub struct Outputs {
    /// The inputs' paths and file identities (device, inode).
    inputs: Vec<(PathBuf, (u64, u64))>,
    /// Staged outputs: temporary name and final place.
    staged: Vec<(PathBuf, PathBuf)>,
    /// Under MPI, the first output that could not be staged (`stage`).
    deferred: Option<Error>,
}

/// A file's identity: the same file whatever the path that names it (`./a`, an absolute path,
/// a symbolic or hard link).
fn identity(path: &Path) -> Option<(u64, u64)> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| (m.dev(), m.ino()))
}

impl Outputs {
    /// The outputs `targets` of a run that reads `inputs`, each checked before any work
    /// (`check`), and no two at one place (`--report` naming the baked file: the later would
    /// replace the earlier; compared as absolute paths, before any of them exists). Missing
    /// inputs are skipped: they cannot be overwritten.
    ///
    /// # Errors
    /// `Error::Unusable` naming the first output that cannot be used, and why.
    pub fn plan<P: AsRef<Path>, Q: AsRef<Path>>(inputs: &[P], targets: &[Q]) -> Result<Outputs> {
        let outputs = Outputs {
            inputs: inputs
                .iter()
                .filter_map(|p| identity(p.as_ref()).map(|id| (p.as_ref().to_path_buf(), id)))
                .collect(),
            staged: Vec::new(),
            deferred: None,
        };
        let absolute: Vec<PathBuf> = targets
            .iter()
            .map(|p| std::path::absolute(p).unwrap_or_else(|_| p.as_ref().to_path_buf()))
            .collect();
        for (k, target) in targets.iter().enumerate() {
            let target = target.as_ref();
            if let Some(j) = absolute[..k].iter().position(|b| *b == absolute[k]) {
                return Err(Error::Unusable {
                    path: target.to_path_buf(),
                    message: format!(
                        "two outputs at one place ({} too)",
                        targets[j].as_ref().display()
                    ),
                });
            }
            outputs.check(target)?;
        }
        Ok(outputs)
    }

    /// Refuse `path` as an output before any work: it is one of the inputs (the same file by
    /// any name), or its folder is missing or takes no new file.
    ///
    /// # Errors
    /// `Error::Unusable` naming the output and why.
    pub fn check(&self, path: &Path) -> Result<()> {
        if !crate::cluster::is_root() {
            // Rank 0 of an MPI run checks and writes every output (`crate::cluster`).
            return Ok(());
        }
        if let Some(id) = identity(path) {
            if let Some((input, _)) = self.inputs.iter().find(|(_, i)| *i == id) {
                return Err(Error::Unusable {
                    path: path.to_path_buf(),
                    message: format!(
                        "the output would overwrite the input {} (the same file)",
                        input.display()
                    ),
                });
            }
            if std::fs::metadata(path).is_ok_and(|m| m.is_dir()) {
                return Err(Error::Unusable {
                    path: path.to_path_buf(),
                    message: "the output is a folder".into(),
                });
            }
        }
        let folder = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        if !folder.is_dir() {
            return Err(Error::Unusable {
                path: path.to_path_buf(),
                message: format!("its folder {} does not exist", folder.display()),
            });
        }
        let probe = temporary_name(path);
        temporaries().push(probe.clone());
        let made = std::fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&probe);
        forget_temporary(&probe, made.is_ok());
        made.map(|_| ()).map_err(|e| Error::Unusable {
            path: path.to_path_buf(),
            message: format!("cannot write in its folder {}: {e}", folder.display()),
        })
    }

    /// Check `path` (`check`) and write `bytes` to a temporary name beside it, to be renamed
    /// into place by `commit`.
    ///
    /// Under MPI (rank 0 alone stages) a failure here is kept and returned by `commit`, and
    /// nothing more is staged: rank 0 must keep step with the other ranks through the
    /// collectives still to come, or they would wait for it for ever.
    ///
    /// # Errors
    /// As `check`, or the temporary cannot be written.
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        if !crate::cluster::is_root() || self.deferred.is_some() {
            return Ok(());
        }
        match self.check(path).and_then(|()| write_temporary(path, bytes)) {
            Ok(tmp) => self.staged.push((tmp, path.to_path_buf())),
            Err(e) if crate::cluster::run_size() > 1 => self.deferred = Some(e),
            Err(e) => return Err(e),
        }
        Ok(())
    }

    /// Rename every staged output into place, in the order staged.
    ///
    /// # Errors
    /// A rename failed; the outputs not yet renamed are removed (those before stay written).
    pub fn commit(mut self) -> Result<()> {
        if let Some(e) = self.deferred.take() {
            // Dropping `self` removes what was staged.
            return Err(e);
        }
        let staged = std::mem::take(&mut self.staged);
        // The list of temporaries stays locked while the set is renamed, so that a signal
        // (`remove_temporaries`) waits for the whole set rather than cutting it in two.
        let mut list = temporaries();
        let mut failed = None;
        for (tmp, path) in staged {
            list.retain(|t| *t != tmp);
            if failed.is_some() {
                let _ = std::fs::remove_file(&tmp);
                continue;
            }
            if let Err(source) = std::fs::rename(&tmp, &path) {
                let _ = std::fs::remove_file(&tmp);
                failed = Some(Error::Io { path, source });
            }
        }
        failed.map_or(Ok(()), Err)
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for (tmp, _) in self.staged.drain(..) {
            forget_temporary(&tmp, true);
        }
    }
}

/// Create a directory and its parents (for outputs).
///
/// # Errors
/// It cannot be created.
pub fn create_dir(path: &Path) -> Result<()> {
    if !crate::cluster::is_root() {
        return Ok(());
    }
    std::fs::create_dir_all(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })
}

/// An output directory and what a run writes into it, as one set (`Outputs`): nothing is in
/// place until `commit`.
pub struct OutputDir {
    /// The study's folder.
    pub directory: PathBuf,
    /// The files written, relative to it.
    pub files: Vec<PathBuf>,
    outputs: Outputs,
    /// Files staged with `bytes_kept`, by their path: what a report embeds.
    kept: Vec<(PathBuf, Vec<u8>)>,
    /// A capture's files (`capture`): what is staged stays in memory, on every rank.
    captured: Option<Vec<Captured>>,
}

/// A file a capture holds, to be staged later (`OutputDir::stage_captured`).
#[derive(Debug, Clone, PartialEq)]
pub struct Captured {
    /// Where it goes.
    pub path: PathBuf,
    /// What it holds.
    pub bytes: Vec<u8>,
    /// Staged with `bytes_kept`: a report embeds it.
    pub kept: bool,
}

impl OutputDir {
    /// The directory, created if missing, for a run that reads `inputs` (none of which an
    /// output may replace).
    ///
    /// # Errors
    /// It cannot be created, or takes no new file.
    pub fn create<P: AsRef<Path>>(directory: PathBuf, inputs: &[P]) -> Result<OutputDir> {
        create_dir(&directory)?;
        let outputs = Outputs::plan(inputs, &[directory.join("report.json")])?;
        Ok(OutputDir {
            directory,
            files: Vec::new(),
            outputs,
            kept: Vec::new(),
            captured: None,
        })
    }

    /// A directory like this one whose staged files stay in memory, on any rank, instead of
    /// going to disk on rank 0 (`into_captured`): a case made on another rank of an MPI run
    /// is sent to rank 0 as its files (`study::parts`), and staged there.
    pub fn capture(&self) -> OutputDir {
        OutputDir {
            directory: self.directory.clone(),
            files: Vec::new(),
            outputs: Outputs {
                inputs: Vec::new(),
                staged: Vec::new(),
                deferred: None,
            },
            kept: Vec::new(),
            captured: Some(Vec::new()),
        }
    }

    /// A capture's files, in the order staged (none for a directory that is not a capture).
    pub fn into_captured(mut self) -> Vec<Captured> {
        self.captured.take().unwrap_or_default()
    }

    /// Stage captured files here, in their order, as `bytes_kept` or `stage_at` would have.
    ///
    /// # Errors
    /// As `stage_at`.
    pub fn stage_captured(&mut self, files: Vec<Captured>) -> Result<()> {
        for f in files {
            self.stage_at(&f.path, &f.bytes)?;
            if f.kept {
                self.kept.push((f.path, f.bytes));
            }
        }
        Ok(())
    }

    /// Stage `bytes` as `name` in the directory; the path it will have.
    ///
    /// # Errors
    /// The file is an input, or cannot be written.
    pub fn bytes(&mut self, name: String, bytes: &[u8]) -> Result<PathBuf> {
        let p = self.directory.join(name);
        self.stage_at(&p, bytes)?;
        Ok(p)
    }

    /// `bytes`, keeping a copy for `kept` (pictures a report embeds).
    ///
    /// # Errors
    /// As `bytes`.
    pub fn bytes_kept(&mut self, name: String, bytes: &[u8]) -> Result<PathBuf> {
        let p = self.bytes(name, bytes)?;
        match self.captured.as_mut().and_then(|c| c.last_mut()) {
            Some(last) => last.kept = true,
            None => self.kept.push((p.clone(), bytes.to_vec())),
        }
        Ok(p)
    }

    /// The bytes staged at `path` by `bytes_kept`.
    pub fn kept(&self, path: &Path) -> Option<&[u8]> {
        self.kept
            .iter()
            .find(|(p, _)| p == path)
            .map(|(_, b)| b.as_slice())
    }

    /// Stage `bytes` at `path`, in or outside the directory.
    ///
    /// # Errors
    /// The file is an input, or cannot be written.
    pub fn stage_at(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        match &mut self.captured {
            Some(c) => c.push(Captured {
                path: path.to_path_buf(),
                bytes: bytes.to_vec(),
                kept: false,
            }),
            None => self.outputs.stage(path, bytes)?,
        }
        self.files.push(path.to_path_buf());
        Ok(())
    }

    /// Put every staged file in place; the directory and the files written.
    ///
    /// # Errors
    /// A rename failed.
    pub fn commit(self) -> Result<(PathBuf, Vec<PathBuf>)> {
        self.outputs.commit()?;
        Ok((self.directory, self.files))
    }
}

/// Standard base64 (RFC 4648, with padding): how a self-contained page embeds its pictures.
pub fn base64(bytes: &[u8]) -> String {
    const ABC: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = (b[0] as u32) << 16 | (b[1] as u32) << 8 | b[2] as u32;
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ABC[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}
