//! The run report (`--report FILE.json`): what was computed, how long each stage took, how much
//! was traced, where the energy went, and everything that was warned about or skipped.

use crate::bake::IlluminanceSummary;
use crate::error::Warning;
use crate::solve::Solution;
use serde::Serialize;

/// One timed stage.
#[derive(Debug, Clone, Serialize)]
pub struct Stage {
    pub name: String,
    pub seconds: f64,
    /// Rays the stage cast.
    pub rays: u64,
}

/// Sizes of the problem.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Counts {
    pub triangles: usize,
    /// Lit sides of triangles (one, or two when double-sided).
    pub patches: usize,
    pub elements: usize,
    /// Non-zero form factors.
    pub links: u64,
    pub exact_links: u64,
    pub sampled_links: u64,
    pub smoothing_regions: u32,
    pub punctual_lights: usize,
    pub emissive_patches: usize,
    pub baked_vertices: usize,
    pub baked_triangles: usize,
}

/// Where the light went, in lumen (photometric `Y` of each RGB flux).
#[derive(Debug, Clone, Default, Serialize)]
pub struct EnergyBalance {
    /// Emissive patches and point/spot lights, plus what the scene takes in of outside light
    /// (sky, ground, sun and glTF directional lights) where it lands.
    pub emitted_lm: f64,
    /// Direct light that arrived on lit faces.
    pub direct_received_lm: f64,
    pub absorbed_lm: f64,
    pub reflected_lm: f64,
    /// Light that left the scene.
    pub escaped_lm: f64,
    /// Light that reached the back of one-sided surfaces (absorbed there, black).
    pub back_faces_lm: f64,
    /// `|emitted - (absorbed + escaped + back)| / emitted`.
    pub relative_error: f64,
    /// `|emitted - (direct received + direct escaped + direct on backs)| / emitted`: the
    /// consistency of the direct stage alone.
    pub direct_relative_error: f64,
    /// Share of the emitted flux that reached the back of one-sided surfaces.
    pub back_face_share: f64,
}

/// Illuminance on the baked mesh of one material.
#[derive(Debug, Clone, Serialize)]
pub struct MaterialIlluminance {
    pub material: String,
    #[serde(flatten)]
    pub summary: IlluminanceSummary,
}

/// Adaptive refinement, pass by pass.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Refinement {
    /// Elements split in each pass.
    pub split_per_pass: Vec<usize>,
    pub stopped_because: String,
}

/// The whole report.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Report {
    pub lambert_version: String,
    pub input: String,
    pub output: String,
    pub settings: serde_json::Value,
    pub counts: Counts,
    pub stages: Vec<Stage>,
    pub total_seconds: f64,
    pub rays_total: u64,
    pub rays_per_second: f64,
    /// Peak resident memory of the process (`VmHWM`), bytes; 0 where unknown.
    pub peak_memory_bytes: u64,
    pub solver: Option<Solution>,
    pub energy: EnergyBalance,
    pub refinement: Refinement,
    /// Area-weighted illuminance over all baked surfaces, lux.
    pub illuminance: IlluminanceSummary,
    pub illuminance_by_material: Vec<MaterialIlluminance>,
    pub sensors: usize,
    pub skipped: Vec<String>,
    pub warning_count: usize,
    pub warnings: Vec<Warning>,
}

/// Peak resident set size of this process, bytes (Linux `/proc/self/status` `VmHWM`).
pub fn peak_memory_bytes() -> u64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<u64>().ok())
        })
        .map(|kb| kb * 1024)
        .unwrap_or(0)
}
