//! The run report (`--report FILE.json`): what was computed, how long each stage took, how much
//! was traced, where the energy went, and everything that was warned about or skipped.

use crate::error::Warning;
use crate::radiosity::bake::IlluminanceSummary;
use crate::radiosity::conform::ConformStats;
use crate::radiosity::energy::EnergyBalance;
use crate::radiosity::refine::Refinement;
use crate::radiosity::solve::Solution;
use crate::radiosity::viewer::ViewerError;
use serde::Serialize;

/// One timed stage.
#[derive(Debug, Clone, Serialize, serde::Deserialize)]
pub struct Stage {
    /// What the stage did (`direct light and adaptive refinement`, `form factors`, ...).
    pub name: String,
    /// Wall seconds.
    pub seconds: f64,
    /// Rays the stage cast.
    pub rays: u64,
    /// Resident memory when the stage ended (`VmRSS`), bytes; 0 where unknown.
    pub memory_bytes: u64,
    /// The process's peak resident memory when the stage ended (`VmHWM`), bytes: the first
    /// stage that reaches the bake's peak is the one that set it.
    pub peak_bytes: u64,
    /// CPU seconds inside Embree's ray queries during the stage, summed over threads
    /// (estimated from one query in 64, `radiosity::visibility::embree_seconds`).
    pub embree_seconds: f64,
}

/// What the memory went to, measured (the model `pipeline::memory` predicts from).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Memory {
    /// The budget the bake ran under, bytes.
    pub budget_bytes: u64,
    /// Peak resident memory before the form factors less the resident memory after the
    /// conforming split, per element.
    pub per_element_bytes: f64,
    /// Peak resident memory during the form factors over the resident memory before them,
    /// per link (0 when the form factors did not set the peak).
    pub per_link_bytes: f64,
    /// Bytes the finished operator holds per link (`Transport::held_bytes`: the links, their
    /// rows, the cluster tree), what the solve keeps whoever set the peak.
    pub held_bytes_per_link: f64,
    /// Links per hemisphere ray.
    pub links_per_ray: f64,
}

/// Sizes of the problem.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Counts {
    /// Triangles of the scene as given.
    pub triangles: usize,
    /// Triangles after the split along contacts (what the mesh is built on).
    pub meshed_triangles: usize,
    /// Lit sides of triangles (one, or two when double-sided).
    pub patches: usize,
    /// Elements: the leaves of the faces' quadtrees, the unknowns of the solve.
    pub elements: usize,
    /// Links stored, between elements or clusters, each pair once per direction.
    pub links: u64,
    /// Links with a cluster at one end or both (hierarchical radiosity's coarse links).
    pub cluster_links: u64,
    /// Clusters above the elements, and those that receive as one.
    pub clusters: u64,
    /// Clusters that receive light as one (their elements see alike).
    pub receiving_clusters: u64,
    /// Element pairs the rays found (before they were gathered into cluster links).
    pub sampled_links: u64,
    /// Regions light is interpolated within (ended by creases, materials, contacts).
    pub smoothing_regions: u32,
    /// Point, spot, directional and goniometric lights.
    pub punctual_lights: usize,
    /// Patches that emit light.
    pub emissive_patches: usize,
    /// Vertices of the baked file.
    pub baked_vertices: usize,
    /// Triangles of the baked file.
    pub baked_triangles: usize,
}

/// Illuminance on the baked mesh of one material.
#[derive(Debug, Clone, Serialize)]
pub struct MaterialIlluminance {
    /// The material's name.
    pub material: String,
    /// Its area-weighted illuminance, lux.
    #[serde(flatten)]
    pub summary: IlluminanceSummary,
}

/// One luminaire with measured photometry, as the bake used it.
#[derive(Debug, Clone, Serialize)]
pub struct LuminaireReport {
    /// The photometry file.
    pub file: String,
    /// Its `[MANUFAC]`, `[LUMCAT]` and `[LUMINAIRE]` keywords.
    pub label: String,
    /// Where it sits, metres.
    pub position_m: [f64; 3],
    /// The photometric nadir (unit).
    pub nadir: [f64; 3],
    /// Luminous flux emitted, lm: the table's flux times the luminaire's factors.
    pub flux_lm: f64,
    /// The table's peak times the luminaire's factors, cd.
    pub peak_cd: f64,
    /// What multiplies the table (colour's luminance times dimming, maintenance and tilt).
    pub factor: f64,
    /// The light group it belongs to, if named.
    pub group: Option<String>,
    /// Input watts, if the file gives them.
    pub watts: Option<f64>,
    /// Rated lamp lumens (`None`: absolute photometry).
    pub lamp_lumens: Option<f64>,
}

impl LuminaireReport {
    /// The report of each goniometric light of `lights`.
    pub fn of(lights: &[crate::scene::light::Light]) -> Vec<LuminaireReport> {
        lights
            .iter()
            .filter_map(|l| match l {
                crate::scene::light::Light::Goniometric {
                    position,
                    nadir,
                    photometry,
                    scale,
                    group,
                    ..
                } => {
                    let factor = crate::math::luminance(*scale);
                    Some(LuminaireReport {
                        file: photometry.file.display().to_string(),
                        label: photometry.label.clone(),
                        position_m: position.to_array(),
                        nadir: nadir.to_array(),
                        flux_lm: photometry.flux * factor,
                        peak_cd: photometry.peak_cd() * factor,
                        factor,
                        group: group.as_deref().map(String::from),
                        watts: photometry.watts,
                        lamp_lumens: photometry.lamp_lumens,
                    })
                }
                _ => None,
            })
            .collect()
    }
}

/// One light group: what switches and dims together.
#[derive(Debug, Clone, Serialize)]
pub struct LightGroupReport {
    /// The group's name, as `lambert relight --group` takes it.
    pub name: String,
    /// Its lights, by name.
    pub lights: Vec<String>,
    /// Its emissive materials.
    pub materials: Vec<String>,
    /// It holds the sky and ground (and the sun among its lights).
    pub daylight: bool,
    /// Its area-weighted mean illuminance over the scene's surfaces, lux (when solved apart).
    pub mean_illuminance_lux: Option<f64>,
}

/// The whole report.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Report {
    /// The version that made the bake.
    pub lambert_version: String,
    /// The scene file baked.
    pub input: String,
    /// The baked file written.
    pub output: String,
    /// Every setting of the bake (`BakeSettings::recorded`, with the scene's sky).
    pub settings: serde_json::Value,
    /// Sizes of the problem.
    pub counts: Counts,
    /// Each stage in order, timed.
    pub stages: Vec<Stage>,
    /// Wall seconds of the whole run.
    pub total_seconds: f64,
    /// Rays cast by every stage.
    pub rays_total: u64,
    /// Rays over the stages' wall time, per second.
    pub rays_per_second: f64,
    /// Share of the bake's thread time (its stages' wall time times the threads) spent inside
    /// Embree's ray queries.
    pub embree_share: f64,
    /// Peak resident memory of the process (`VmHWM`), bytes; 0 where unknown.
    pub peak_memory_bytes: u64,
    /// What the memory went to, measured.
    pub memory: Memory,
    /// How the solve converged (`None` before it ran).
    pub solver: Option<Solution>,
    /// Where the light went, lm.
    pub energy: EnergyBalance,
    /// The adaptive refinement's passes and why it stopped.
    pub refinement: Refinement,
    /// The split along contacts and the sides left out.
    pub conform: ConformStats,
    /// The lengths the sides were meshed against (`radiosity::scale`).
    pub scale: crate::radiosity::scale::ScaleStats,
    /// Area-weighted illuminance over all baked surfaces, lux.
    pub illuminance: IlluminanceSummary,
    /// Illuminance per material, area-weighted, lux.
    pub illuminance_by_material: Vec<MaterialIlluminance>,
    /// The display mesh: vertices read, edges split, and why its refinement stopped
    /// (`radiosity::display`).
    pub display: Option<crate::radiosity::display::DisplayReport>,
    /// The baked illuminance a viewer interpolates against exact point readings.
    pub viewer_error: Option<ViewerError>,
    /// Sensors read.
    pub sensors: usize,
    /// Sensors that cast their own gather; the others shared nearby sensors'
    /// (`radiosity::sensors::reuse`).
    pub sensors_gathered: usize,
    /// Luminaires with measured photometry; the total of their input watts where every file
    /// gives them.
    pub luminaires: Vec<LuminaireReport>,
    /// The luminaires' input watts in all, when every file gives them.
    pub luminaire_watts: Option<f64>,
    /// The light groups (`radiosity::groups`), solved apart for `lambert relight` when there
    /// are two or more.
    pub light_groups: Vec<LightGroupReport>,
    /// What the scene did not need, and was not done (each with why).
    pub skipped: Vec<String>,
    /// Warnings, counted.
    pub warning_count: usize,
    /// Everything import and the bake warned about, each naming its place.
    pub warnings: Vec<Warning>,
}
