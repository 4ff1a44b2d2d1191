//! The library's one error type. Every variant names the file and, where there is one, the place
//! in it (a glTF path such as `meshes[2].primitives[0]`, or a line number), so that the message
//! alone tells the user what to fix.

use std::path::PathBuf;

/// Everything that can stop a Lambert run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A file could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the system said.
        #[source]
        source: std::io::Error,
    },

    /// The file is not a glTF the importer can parse (malformed JSON, bad GLB header, failed
    /// validation).
    #[error("{}: {message}", path.display())]
    Gltf {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },

    /// The file (a glTF, a study file) parses but its content is unusable at `place`.
    #[error("{}: {place}: {message}", path.display())]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Where in it (a glTF path, a study field).
        place: String,
        /// What is wrong.
        message: String,
    },

    /// Nothing to light: no triangles survived import (`why`: the warnings that explain it,
    /// as "; after: ...", or empty).
    #[error("{}: the scene has no usable triangles (after skipping points, lines and degenerate triangles){why}", path.display())]
    EmptyScene {
        /// The file.
        path: PathBuf,
        /// The warnings that explain it, or empty.
        why: String,
    },

    /// Nothing lights the scene: no emissive material on any triangle and no punctual light.
    #[error("{}: the scene has no light source (no KHR_lights_punctual light and no emissive material on any triangle){why}", path.display())]
    NoLight {
        /// The file.
        path: PathBuf,
        /// The warnings that explain it, or empty.
        why: String,
    },

    /// A path that cannot be used as asked: an output that would overwrite an input or has the
    /// wrong extension, a camera the file does not have.
    #[error("{}: {message}", path.display())]
    Unusable {
        /// The path.
        path: PathBuf,
        /// Why it cannot be used.
        message: String,
    },

    /// A sensor points file has a bad line.
    #[error("{}:{line}: {message}", path.display())]
    Points {
        /// The file.
        path: PathBuf,
        /// The line, 1-based.
        line: usize,
        /// What is wrong.
        message: String,
    },

    /// A setting is out of its range.
    #[error("invalid setting {name}: {message}")]
    Setting {
        /// The setting (its flag).
        name: &'static str,
        /// Its range, and what it was.
        message: String,
    },

    /// The bake would pass its memory budget (`--max-memory`), found before allocating.
    #[error("{stage}: the bake would need about {} MB ({what}), more than its memory budget of {} MB (--max-memory; by default 90% of the memory available): bake at a lower quality, or raise the budget", need_bytes / 1_000_000, limit_bytes / 1_000_000)]
    Memory {
        /// The stage that would pass the budget.
        stage: String,
        /// What it would need, bytes.
        need_bytes: u64,
        /// The budget, bytes.
        limit_bytes: u64,
        /// What the need is made of.
        what: String,
    },

    /// The bake produced a value that is not a number or infinite: nothing is written.
    #[error("the bake produced a non-finite value at {place}; nothing was written (please report the input)")]
    NotFinite {
        /// The first value that is not finite.
        place: String,
    },

    /// Embree reported an error (device creation, scene build).
    #[error("embree: {0}")]
    Embree(String),

    /// Another rank of an MPI run failed (`crate::cluster::agree_with`): its error, as it said it.
    #[error("{0}")]
    OtherRank(String),
}

impl Error {
    /// This error as raised during `what` (a study's case, the year's own bake): a bake's
    /// errors name their stage or place, not which of a study's bakes it was.
    pub fn during(self, what: &str) -> Error {
        match self {
            Error::Memory {
                stage,
                need_bytes,
                limit_bytes,
                what: needs,
            } => Error::Memory {
                stage: format!("{what}, {stage}"),
                need_bytes,
                limit_bytes,
                what: needs,
            },
            Error::NotFinite { place } => Error::NotFinite {
                place: format!("{place} ({what})"),
            },
            other => other,
        }
    }
}

/// Result with the library's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

/// Something in the input that Lambert handled but the user should know about: a skipped
/// primitive, a clamped reflectance, an ignored extension.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Warning {
    /// Where in the input (glTF path), or the stage that raised it.
    pub place: String,
    /// What happened and what Lambert did about it.
    pub message: String,
}

impl Warning {
    /// A warning about `place`.
    pub fn new(place: impl Into<String>, message: impl Into<String>) -> Self {
        Warning {
            place: place.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for Warning {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.place, self.message)
    }
}

thread_local! {
    /// Set while `quiet_panics` runs its closure on this thread.
    static QUIET: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Run `f`; a panic inside it becomes `None`, without the panic's message on stderr (the
/// caller turns it into an error of its own that names the input). For third-party code
/// reached with untrusted input; Lambert's own code does not panic on input.
pub fn quiet_panics<T>(f: impl FnOnce() -> T) -> Option<T> {
    static HOOK: std::sync::Once = std::sync::Once::new();
    HOOK.call_once(|| {
        let default = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            if !QUIET.with(|q| q.get()) {
                default(info);
            }
        }));
    });
    let was = QUIET.with(|q| q.replace(true));
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(f));
    QUIET.with(|q| q.set(was));
    result.ok()
}
