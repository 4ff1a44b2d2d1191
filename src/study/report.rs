//! The study's report as types: what `report.json` holds (serialised only when it is written)
//! and what the command prints. Every number carries its unit in its name or its `unit` field.

use super::case::SunState;
use super::file::{SiteSpec, SkySpec};
use super::grid::{Grid, GridKind};
use super::metrics::{Exceedance, Stats};
use crate::annual::{AnnualStats, DaylightSaving, GridMetrics, Thresholds};
use crate::daylight::sky::PerezSky;
use crate::error::Warning;
use crate::pipeline::report::Stage;
use crate::pipeline::{Bake, Quality};
use crate::radiosity::energy::EnergyBalance;
use serde::{Deserialize, Serialize};

/// The whole report of a study.
#[derive(Debug, Clone, Serialize)]
pub struct StudyReport {
    pub lambert_version: String,
    pub study: String,
    pub scene: String,
    pub quality: Quality,
    pub site: Option<SiteSpec>,
    pub north_deg: f64,
    pub ground_reflectance: f64,
    pub units: Units,
    pub grids: Vec<Grid>,
    pub cases: Vec<CaseReport>,
    pub annual: Option<AnnualReport>,
    pub warnings: Vec<Warning>,
    pub total_seconds: f64,
}

/// The units of the report's bare numbers.
#[derive(Debug, Clone, Serialize)]
pub struct Units {
    pub illuminance: &'static str,
    pub daylight_factor: &'static str,
    pub angles: &'static str,
    pub lengths: &'static str,
}

impl Default for Units {
    fn default() -> Units {
        Units {
            illuminance: "lx",
            daylight_factor: "% of the unobstructed horizontal illuminance of the sky",
            angles: "degrees",
            lengths: "m",
        }
    }
}

/// One lighting case: its sky and sun, and what its grids, points, art walls and surfaces read.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseReport {
    pub name: String,
    pub sky: SkySpec,
    pub time: Option<String>,
    pub sun: Option<SunState>,
    pub perez: Option<PerezSky>,
    pub electric_light: bool,
    pub unobstructed_sky_horizontal_lux: Option<f64>,
    pub daylight_factor_reference_lux: Option<f64>,
    pub grids: Vec<GridReport>,
    pub points: Vec<PointsReport>,
    pub museum: Vec<MuseumReport>,
    /// The study's glare observers, for a case with electric light.
    pub glare: Vec<GlareReport>,
    pub surfaces: Vec<SurfaceReport>,
    pub bake: CaseBake,
}

/// One observer's Unified Glare Rating in one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GlareReport {
    pub name: String,
    pub observer: [f64; 3],
    pub view: [f64; 3],
    /// `None`: no luminaire adds glare there.
    pub ugr: Option<f64>,
    pub background_cd_m2: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub limit: Option<f64>,
    /// The rating is at most the limit (no glare passes it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub within_limit: Option<bool>,
    pub terms: Vec<crate::render::glare::GlareTerm>,
}

/// A grid's readings in one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GridReport {
    pub name: String,
    pub kind: GridKind,
    pub points: usize,
    pub columns: usize,
    pub rows: usize,
    pub spacing_m: [f64; 2],
    /// The floor under a horizontal grid, seen from above, border included, m2.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub floor_area_m2: Option<f64>,
    /// Installed lighting power density: the input watts of the case's luminaires over the
    /// grid's floor, W/m2 (where every luminaire's file gives its watts).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lighting_power_density_w_m2: Option<f64>,
    pub illuminance: Stats,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daylight_factor: Option<Stats>,
    /// The grid's targets (EN 12464-1, EN 17037) against what it reached.
    pub targets: Vec<super::metrics::TargetCheck>,
    /// The false-colour picture's path.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub picture: Option<String>,
}

/// A points file's readings in one case.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PointsReport {
    pub name: String,
    pub points: usize,
    pub illuminance: Stats,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daylight_factor: Option<Stats>,
}

/// A conservation limit checked against the illuminance of its grids.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct MuseumReport {
    pub category: String,
    pub limit_lux: f64,
    pub grids: Vec<String>,
    pub points_checked: usize,
    pub points_over: usize,
    pub share_over: f64,
    pub maximum_lux: f64,
    pub passes: bool,
    /// Every point over the limit, worst first.
    pub exceedances: Vec<Exceedance>,
}

/// Area-weighted illuminance of one material on one side (inside or outside faces).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SurfaceReport {
    pub material: String,
    pub side: String,
    pub area_m2: f64,
    pub mean_lux: f64,
    pub min_lux: f64,
    pub max_lux: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mean_daylight_factor_percent: Option<f64>,
}

/// What a case's bake computed and cost.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseBake {
    pub elements: usize,
    pub links: u64,
    pub total_seconds: f64,
    pub rays: u64,
    pub rays_per_second: f64,
    pub peak_memory_bytes: u64,
    pub residual: f64,
    pub converged: bool,
    pub energy_relative_error: f64,
    pub energy: EnergyBalance,
    pub stages: Vec<Stage>,
    pub skipped: Vec<String>,
}

impl CaseBake {
    pub fn of(bake: &Bake) -> CaseBake {
        let r = &bake.report;
        CaseBake {
            elements: r.counts.elements,
            links: r.counts.links,
            total_seconds: r.total_seconds,
            rays: r.rays_total,
            rays_per_second: r.rays_per_second,
            peak_memory_bytes: r.peak_memory_bytes,
            residual: bake.solution.residual,
            converged: bake.solution.converged,
            energy_relative_error: r.energy.relative_error,
            energy: r.energy.clone(),
            stages: r.stages.clone(),
            skipped: r.skipped.clone(),
        }
    }
}

/// The year of a weather file at the study's grids and points.
#[derive(Debug, Clone, Serialize)]
pub struct AnnualReport {
    pub weather: WeatherReport,
    pub method: &'static str,
    pub thresholds: Thresholds,
    pub daylight_saving: DaylightSaving,
    pub stats: AnnualStats,
    pub grids: Vec<AnnualGridReport>,
    pub museum_exposure: Vec<ExposureReport>,
    pub bake: AnnualBake,
    /// The metrics at every vertex of the model (`annual.surfaces`); `None` when not asked.
    pub surfaces: Option<AnnualSurfacesReport>,
}

/// The year on every surface: where it was written and each material's summary.
#[derive(Debug, Clone, Serialize)]
pub struct AnnualSurfacesReport {
    pub vertices: usize,
    /// The baked file with the per-vertex metrics (`outputs.baked_gltf`).
    pub file: Option<String>,
    /// Its per-vertex attributes.
    pub attributes: Vec<String>,
    pub by_material: Vec<SurfaceAnnual>,
}

/// One material's surfaces over the year: area-weighted means (the corners' mean a
/// triangle, as a viewer interpolates them) and the extremes at its vertices.
#[derive(Debug, Clone, Serialize)]
pub struct SurfaceAnnual {
    pub material: String,
    pub area_m2: f64,
    pub mean_daylight_autonomy_percent: f64,
    pub mean_udi_percent: [f64; 4],
    pub mean_exposure_lux_hours: f64,
    pub max_exposure_lux_hours: f64,
    pub max_direct_sun_hours: f64,
}

/// The weather file and its site.
#[derive(Debug, Clone, Serialize)]
pub struct WeatherReport {
    /// As the study file names it.
    pub file: String,
    pub place: String,
    pub latitude: f64,
    pub longitude: f64,
    pub time_zone: f64,
    pub records: usize,
}

/// A grid's or points file's annual metrics.
#[derive(Debug, Clone, Serialize)]
pub struct AnnualGridReport {
    pub name: String,
    pub points: usize,
    pub summary: GridMetrics,
    pub daylight_factor: Stats,
    /// The daylight-autonomy picture's path (grids only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub picture: Option<String>,
}

/// An annual exposure limit checked against its grids.
#[derive(Debug, Clone, Serialize)]
pub struct ExposureReport {
    pub category: String,
    pub limit_lux_hours_per_year: f64,
    pub grids: Vec<String>,
    pub points_checked: usize,
    pub points_over: usize,
    pub maximum_lux_hours: f64,
    pub passes: bool,
    /// Every point over the limit, worst first.
    pub exceedances: Vec<ExposureExceedance>,
}

/// One point over an annual exposure limit.
#[derive(Debug, Clone, Serialize)]
pub struct ExposureExceedance {
    pub grid: String,
    pub position_m: [f64; 3],
    pub exposure_lux_hours: f64,
    pub limit_lux_hours: f64,
    /// `exposure / limit`.
    pub ratio: f64,
}

/// The daylight bake the year was built on.
#[derive(Debug, Clone, Serialize)]
pub struct AnnualBake {
    pub sky: &'static str,
    /// The study case whose bake it is, if it was shared.
    pub shared_with_case: Option<String>,
    pub elements: usize,
    pub links: u64,
    pub total_seconds: f64,
    pub rays: u64,
    pub peak_memory_bytes: u64,
}
