//! What a front end sees of a bake while it runs: progress of the long stages, warnings as
//! they come, and previews of the light so far.

use super::vertices::bake_vertices;
use crate::math::Rgb;
use crate::radiosity::bake::Baked;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::refine;
use crate::scene::Scene;

/// Progress of long stages, for a front end to show. All methods have empty defaults.
pub trait Observer: Sync {
    /// A stage starts; `total` units of work (0 when unknown).
    fn begin(&self, _stage: &str, _total: u64) {}
    /// `done` units of the current stage are finished.
    fn advance(&self, _done: u64) {}
    /// The current stage is finished.
    fn end(&self) {}
    /// A line worth keeping on screen (which of several runs this is).
    fn note(&self, _text: &str) {}
    /// A warning, as soon as it is known: a run that then fails has said why it might.
    fn warn(&self, _warning: &crate::error::Warning) {}
    /// Whether a preview of the current state is wanted now (`--preview-every`); asked
    /// after the direct light and after each step of the solve.
    fn preview_due(&self) -> bool {
        false
    }
    /// The current state, baked per vertex, when `preview_due` said so.
    fn preview(&self, _preview: &Preview) {}
}

/// A bake's state before it is done, for a front end to write or show: the meshed scene and
/// its per-vertex light so far.
pub struct Preview<'a> {
    /// The meshed scene.
    pub scene: &'a Scene,
    /// The state so far, per vertex.
    pub baked: &'a Baked,
    /// What the light so far is: "direct light only", "solve: sweep 3, residual 2.1e-2".
    pub state: String,
    /// The solve's relative residual so far (1 before it starts).
    pub residual: f64,
    /// Sweeps or shots so far.
    pub iterations: u64,
}

/// An observer that shows nothing.
pub struct Silent;

impl Observer for Silent {}

/// Where a bake is when it shows a preview (`Preview`'s fields of the same names).
pub(super) struct Progress {
    pub(super) state: String,
    pub(super) residual: f64,
    pub(super) iterations: u64,
}

/// Bake the state so far per vertex and hand it to `observer`.
pub(super) fn preview(
    observer: &dyn Observer,
    scene: &Scene,
    mesh: &Mesh,
    direct_samples: &refine::SampleTotals,
    indirect: &[Rgb],
    progress: Progress,
) {
    let baked = bake_vertices(scene, mesh, direct_samples, indirect, None);
    observer.preview(&Preview {
        scene,
        baked: &baked,
        state: progress.state,
        residual: progress.residual,
        iterations: progress.iterations,
    });
}
