//! A bake in progress: each stage timed (seconds, rays, memory, Embree's share), what was
//! skipped and what was warned about.

use super::observer::Observer;
use super::report::Stage;
use super::{memory, report};
use crate::error::Warning;
use crate::radiosity::bake::Baked;
use crate::radiosity::conform::ConformStats;
use crate::radiosity::direct::DirectLight;
use crate::radiosity::energy::EnergyBalance;
use crate::radiosity::form_factor::FormFactors;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::refine::Refinement;
use crate::radiosity::scale::ScaleStats;
use crate::radiosity::solve::Solution;
use crate::radiosity::viewer::ViewerError;
use std::time::Instant;

/// A bake in progress: the stages done so far with their times and rays, and what was skipped
/// or warned about on the way.
pub(super) struct Run<'a> {
    pub(super) observer: &'a dyn Observer,
    pub(super) stages: Vec<Stage>,
    pub(super) start: Instant,
    pub(super) skipped: Vec<String>,
    pub(super) warnings: Vec<Warning>,
}

/// What the report sums up, besides the settings and the scene.
pub(super) struct Summary<'a> {
    pub(super) mesh: &'a Mesh,
    pub(super) direct: &'a DirectLight,
    pub(super) form_factors: &'a FormFactors,
    pub(super) solution: &'a Solution,
    pub(super) baked: &'a Baked,
    pub(super) energy: EnergyBalance,
    pub(super) refinement: Refinement,
    pub(super) sensors: usize,
    pub(super) sensors_gathered: usize,
    pub(super) viewer_error: Option<ViewerError>,
    pub(super) conform: ConformStats,
    pub(super) scale: ScaleStats,
    pub(super) memory: report::Memory,
    pub(super) input_triangles: usize,
}

impl<'a> Run<'a> {
    /// A bake about to start, its stages to be told to `observer`.
    pub(super) fn new(observer: &'a dyn Observer) -> Run<'a> {
        Run {
            observer,
            stages: Vec::new(),
            start: Instant::now(),
            skipped: Vec::new(),
            warnings: Vec::new(),
        }
    }

    /// Time one stage (`f` returns its value and the rays it cast).
    pub(super) fn stage<T>(&mut self, name: &str, total: u64, f: impl FnOnce() -> (T, u64)) -> T {
        self.observer.begin(name, total);
        let t0 = Instant::now();
        let embree0 = crate::radiosity::visibility::embree_seconds();
        let (value, rays) = f();
        self.observer.end();
        self.stages.push(Stage {
            name: name.into(),
            seconds: t0.elapsed().as_secs_f64(),
            rays,
            memory_bytes: memory::resident_bytes(),
            peak_bytes: memory::peak_bytes(),
            embree_seconds: crate::radiosity::visibility::embree_seconds() - embree0,
        });
        value
    }
}
