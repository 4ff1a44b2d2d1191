//! The baked glTF's schema: the vertex attributes it adds, the asset's extras, and each
//! material's source parameters.

use crate::daylight::sky::Sky;
use crate::math::DVec3;
use crate::pipeline::{Bake, BakeSettings, Preview, Quality};
use crate::radiosity::solve::SolverKind;
use crate::render::Surface;
use crate::scene::Material;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};

/// Linear RGB exitant luminance per vertex, cd/m2 (float VEC3).
pub const LUMINANCE: &str = "_LUMINANCE";

/// Incident illuminance per vertex, lux (float SCALAR).
pub const ILLUMINANCE: &str = "_ILLUMINANCE";

/// Daylight factor per vertex, percent (float SCALAR), with a sky.
pub const DAYLIGHT_FACTOR: &str = "_DAYLIGHT_FACTOR";

/// Prefix of a light group's part of `_LUMINANCE` and `_ILLUMINANCE` (`_LUMINANCE_G0`, ...),
/// named in the asset's `extras.lambert.light_groups`.
pub const GROUP_SUFFIX: &str = "_G";

/// Key of a light node's light group in its `extras`.
pub const LIGHT_GROUP: &str = "lambert_group";

/// The year's metrics per vertex (studies with a year, `annual::surfaces`), each described in
/// the asset's `extras.lambert.channels` with its unit and threshold: daylight autonomy,
/// percent of occupied hours (float SCALAR); the four UDI bands, percent (float VEC4); exposure,
/// lux hours (float SCALAR); occupied hours of direct sun over the ASE threshold (float SCALAR).
pub const DAYLIGHT_AUTONOMY: &str = "_DAYLIGHT_AUTONOMY";

/// The four useful daylight illuminance bands, percent of occupied hours (float VEC4).
pub const UDI: &str = "_UDI";

/// Annual exposure, lux hours (float SCALAR).
pub const LUX_HOURS: &str = "_LUX_HOURS";

/// Occupied hours of direct sun over the ASE threshold (float SCALAR).
pub const DIRECT_SUN_HOURS: &str = "_DIRECT_SUN_HOURS";

/// Tone-mapped display colour in [0, 1] (float VEC3).
pub const DISPLAY_COLOR: &str = "COLOR_0";

/// Key of a material's source parameters in its `extras`.
pub const SOURCE_MATERIAL: &str = "lambert_source_material";

/// Key of the bake's description in the asset's `extras`.
pub const ASSET_EXTRAS: &str = "lambert";

/// The asset extras of a baked file: units, the settings and the solve's state, so that a
/// reader knows what the numbers mean and how they were made (`write` adds the display
/// colours' exposure, `exposure_per_cd_m2`).
#[derive(Debug, Clone, Serialize)]
pub struct Extras {
    /// The unit of each attribute.
    pub units: Value,
    /// The scene the bake was made from.
    pub source: String,
    /// The quality preset.
    pub quality: Quality,
    /// The solver.
    pub solver: SolverKind,
    /// The relative residual asked for.
    pub tolerance: f64,
    /// The relative residual reached.
    pub residual: f64,
    /// Whether it reached the tolerance.
    pub converged: bool,
    /// Sweeps or shots.
    pub iterations: u64,
    /// Every setting (`BakeSettings::recorded`, with the sky the scene was given).
    pub settings: Value,
    /// Area-weighted mean illuminance over the baked surfaces, lux.
    pub mean_illuminance_lux: f64,
    /// The study case this bake is (studies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub study_case: Option<String>,
    /// `_DAYLIGHT_FACTOR` per lux of `_ILLUMINANCE` (studies only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub daylight_factor_percent_per_lux: Option<f64>,
    /// A preview written while the bake runs (`--preview-every`): what its light is so far.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preview: Option<String>,
    /// The year the per-vertex annual channels were computed over: weather, thresholds,
    /// method (studies with a year only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub annual: Option<Value>,
}

impl Extras {
    /// The extras of `bake`, made with `settings` from the scene at `source`.
    pub fn new(source: &str, settings: &BakeSettings, bake: &Bake) -> Extras {
        Extras {
            residual: bake.solution.residual,
            converged: bake.solution.converged,
            iterations: bake.solution.iterations,
            mean_illuminance_lux: bake.report.illuminance.mean_lux,
            ..Extras::new_unsolved(source, settings, bake.scene.sky.as_ref())
        }
    }

    /// The extras of a preview of a bake still running.
    pub fn preview(source: &str, settings: &BakeSettings, preview: &Preview) -> Extras {
        Extras {
            residual: preview.residual,
            converged: false,
            iterations: preview.iterations,
            mean_illuminance_lux: preview.baked.summary().mean_lux,
            preview: Some(preview.state.clone()),
            ..Extras::new_unsolved(source, settings, preview.scene.sky.as_ref())
        }
    }

    /// The units and settings (with the scene's `sky`), before any solve.
    pub(super) fn new_unsolved(source: &str, settings: &BakeSettings, sky: Option<&Sky>) -> Extras {
        Extras {
            units: json!({
                "POSITION": "m",
                LUMINANCE: "cd/m2 (linear Rec. 709 RGB, exitant)",
                ILLUMINANCE: "lx (incident, photometric)",
                DISPLAY_COLOR: "display colour in [0, 1]: Reinhard c/(1+c) of luminance x exposure",
            }),
            source: source.into(),
            quality: settings.quality,
            solver: settings.solver,
            tolerance: settings.solve.tolerance,
            residual: 1.0,
            converged: false,
            iterations: 0,
            settings: settings.recorded(sky),
            mean_illuminance_lux: 0.0,
            study_case: None,
            daylight_factor_percent_per_lux: None,
            preview: None,
            annual: None,
        }
    }
}

/// A material's source parameters, kept in its `extras` for the specular pass of a render.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(default)]
pub struct SourceMaterial {
    /// glTF `baseColorFactor`.
    #[serde(rename = "baseColorFactor")]
    pub base_color_factor: [f64; 4],
    /// glTF `metallicFactor`.
    #[serde(rename = "metallicFactor")]
    pub metallic: f64,
    /// glTF `roughnessFactor`.
    #[serde(rename = "roughnessFactor")]
    pub roughness: f64,
    /// The diffuse reflectance the bake used.
    pub diffuse_reflectance: [f64; 3],
    /// The emitted luminance the bake used, cd/m2.
    pub emitted_luminance_cd_m2: [f64; 3],
    /// glTF `doubleSided`.
    #[serde(rename = "doubleSided")]
    pub double_sided: bool,
    /// `KHR_materials_transmission` factor.
    pub transmission: f64,
    /// Index of refraction.
    pub ior: f64,
    /// `KHR_materials_specular` factor.
    pub specular: f64,
}

impl Default for SourceMaterial {
    /// glTF's defaults, but for metallic, which is 0 (a diffuse surface).
    fn default() -> SourceMaterial {
        SourceMaterial {
            base_color_factor: [1.0; 4],
            metallic: 0.0,
            roughness: 1.0,
            diffuse_reflectance: [0.0; 3],
            emitted_luminance_cd_m2: [0.0; 3],
            double_sided: false,
            transmission: 0.0,
            ior: 1.5,
            specular: 1.0,
        }
    }
}

impl SourceMaterial {
    pub(super) fn of(m: &Material) -> SourceMaterial {
        SourceMaterial {
            base_color_factor: m.base_color_factor,
            metallic: m.metallic,
            roughness: m.roughness,
            diffuse_reflectance: m.reflectance.to_array(),
            emitted_luminance_cd_m2: m.emission.to_array(),
            double_sided: m.double_sided,
            transmission: m.transmission,
            ior: m.ior,
            specular: m.specular,
        }
    }

    pub(super) fn surface(&self, name: &str) -> Surface {
        let c = self.base_color_factor;
        Surface {
            name: name.into(),
            base_color: DVec3::new(c[0], c[1], c[2]),
            metallic: self.metallic,
            roughness: self.roughness,
            transmission: self.transmission,
            ior: self.ior,
            specular: self.specular,
            double_sided: self.double_sided,
        }
    }
}
