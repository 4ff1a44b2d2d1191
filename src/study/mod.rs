//! Daylight and museum studies: a study file (JSON; `//` and `/* */` comments allowed) names
//! a scene, a site, the sky conditions to compute ("cases"), the sensor grids and points, the
//! metrics and the outputs. Each case is one bake (`pipeline::run`) with its sky and sun; the
//! study then reads the grids off it and writes a JSON report, a CSV and a false-colour picture
//! per grid, and the baked glTF of each case. `docs/study.md` documents the format; its example
//! `docs/study_example.json` is parsed by the tests.
//!
//! Orientation: +Y is up; true north points `north_deg` degrees from model -Z toward +X
//! (0: north is -Z, east +X).

pub mod annual;
pub mod grid;
pub mod metrics;
pub mod plan;

use crate::error::{Error, Result, Warning};
use crate::light::Light;
use crate::math::{DVec3, Rgb};
use crate::pipeline::{BakeSettings, Observer, Quality};
use crate::render::image::Scale;
use crate::scene::Scene;
use crate::sensors::Sensor;
use crate::sky::{PerezSky, Radiometry, Sky, SkyModel};
use crate::sun::{self, Atmosphere, LocalTime, Site};
use grid::{Area, Grid};
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The study file, as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudyFile {
    /// The glTF scene, relative to the study file.
    pub scene: String,
    #[serde(default = "default_quality")]
    pub quality: Quality,
    pub site: Option<SiteSpec>,
    /// Where true north points: degrees from model -Z toward +X.
    #[serde(default)]
    pub north_deg: f64,
    #[serde(default = "default_ground")]
    pub ground_reflectance: f64,
    /// Materials to treat as glazing, with their normal transmittance: for models whose glass
    /// came without `KHR_materials_transmission`, or to use a datasheet value.
    #[serde(default)]
    pub glazing: Vec<GlazingSpec>,
    #[serde(default = "one")]
    pub emissive_scale: f64,
    #[serde(default)]
    pub two_sided: bool,
    #[serde(default)]
    pub cases: Vec<CaseSpec>,
    /// A year of a weather file at the grids and points (climate-based metrics).
    pub annual: Option<annual::AnnualSpec>,
    #[serde(default)]
    pub grids: Vec<GridSpec>,
    #[serde(default)]
    pub points: Vec<PointsSpec>,
    #[serde(default)]
    pub metrics: MetricsSpec,
    #[serde(default)]
    pub outputs: OutputsSpec,
}

fn default_quality() -> Quality {
    Quality::Medium
}
fn default_ground() -> f64 {
    0.2
}
fn one() -> f64 {
    1.0
}
fn default_height() -> f64 {
    0.8
}
fn default_border() -> f64 {
    0.5
}
fn default_horizontal() -> f64 {
    10_000.0
}
fn default_true() -> bool {
    true
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GlazingSpec {
    /// Material name.
    pub material: String,
    /// Normal transmittance in (0, 1); default: clear glass, the Fresnel pane (0.92 at ior 1.5).
    pub normal_transmittance: Option<f64>,
    /// Refractive index (default 1.5).
    pub ior: Option<f64>,
}

#[derive(Debug, Clone, Copy, Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct SiteSpec {
    pub latitude: f64,
    pub longitude: f64,
    /// Hours ahead of UTC of the clock times given.
    pub time_zone: f64,
}

/// One lighting condition.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSpec {
    pub name: String,
    pub sky: SkySpec,
    /// Local clock time `YYYY-MM-DDTHH:MM` at the site: places the sun.
    pub time: Option<String>,
    /// Include the model's own lamps and emissive surfaces (default: only when there is no
    /// sky).
    pub electric_light: Option<bool>,
}

#[derive(Debug, Clone, Deserialize, serde::Serialize)]
#[serde(tag = "model", rename_all = "kebab-case", deny_unknown_fields)]
pub enum SkySpec {
    /// No daylight: the model's own light only.
    None,
    /// The same luminance everywhere.
    Uniform {
        #[serde(default = "default_horizontal")]
        horizontal_illuminance: f64,
    },
    /// The traditional CIE overcast sky: the daylight factor sky.
    CieOvercast {
        #[serde(default = "default_horizontal")]
        horizontal_illuminance: f64,
    },
    /// A CIE standard general sky, with the sun's beam if `direct_normal_illuminance` > 0.
    CieGeneral {
        #[serde(rename = "type")]
        sky_type: u8,
        diffuse_horizontal_illuminance: f64,
        #[serde(default)]
        direct_normal_illuminance: f64,
        /// Sun position when the case has no time: altitude and true azimuth, degrees.
        sun_altitude: Option<f64>,
        sun_azimuth: Option<f64>,
    },
    /// The Perez all-weather sky and the sun, from weather data.
    Perez {
        direct_normal: f64,
        diffuse_horizontal: f64,
        unit: Radiometry,
        #[serde(default = "default_dew_point")]
        dew_point_c: f64,
    },
}

fn default_dew_point() -> f64 {
    // Radiance gendaylit's default, giving 2 cm of precipitable water.
    10.97
}

#[derive(Debug, Clone, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum GridSpec {
    /// A work plane: over the floor called `surface`, or over `region`.
    Horizontal {
        name: String,
        surface: Option<String>,
        region: Option<RegionSpec>,
        #[serde(default = "default_height")]
        height: f64,
        #[serde(default = "default_border")]
        border: f64,
        spacing: Option<f64>,
    },
    /// A vertical grid on the wall called `surface`, over the art zone.
    Wall {
        name: String,
        surface: String,
        zone: Option<[f64; 2]>,
        floor: Option<f64>,
        #[serde(default)]
        offset: f64,
        facing: Option<[f64; 3]>,
        spacing: Option<f64>,
    },
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RegionSpec {
    /// Corners in model x and z, metres.
    pub min: [f64; 2],
    pub max: [f64; 2],
    /// Floor level, metres (default: the bottom of the model).
    pub floor: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointsSpec {
    pub name: String,
    /// Points file (`x y z dx dy dz` a line), relative to the study file.
    pub file: String,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    #[serde(default = "default_df_thresholds")]
    pub daylight_factor_thresholds_percent: Vec<f64>,
    #[serde(default = "default_lux_thresholds")]
    pub illuminance_thresholds_lux: Vec<f64>,
    pub museum: Option<MuseumSpec>,
}

impl Default for MetricsSpec {
    fn default() -> MetricsSpec {
        MetricsSpec {
            daylight_factor_thresholds_percent: default_df_thresholds(),
            illuminance_thresholds_lux: default_lux_thresholds(),
            museum: None,
        }
    }
}

fn default_df_thresholds() -> Vec<f64> {
    vec![1.0, 2.0, 5.0]
}
fn default_lux_thresholds() -> Vec<f64> {
    vec![100.0, 300.0, 500.0]
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MuseumSpec {
    /// Where art hangs, metres above the floor.
    #[serde(default = "default_zone")]
    pub wall_zone: [f64; 2],
    pub limits: Vec<LimitSpec>,
}

fn default_zone() -> [f64; 2] {
    [0.9, 2.4]
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitSpec {
    pub category: String,
    pub max_lux: f64,
    /// Annual exposure limit, lux hours per year (checked by the `annual` run).
    pub max_lux_hours_per_year: Option<f64>,
    /// Grids the limit applies to (default: every wall grid).
    pub grids: Option<Vec<String>>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputsSpec {
    /// Directory for the results, relative to the study file (default `<study>_results`).
    pub directory: Option<String>,
    #[serde(default = "default_true")]
    pub baked_gltf: bool,
    #[serde(default = "default_true")]
    pub csv: bool,
    #[serde(default = "default_true")]
    pub pictures: bool,
    /// False-colour scale of the pictures, `MIN:MAX[:log]`, for daylight factors (%) and for
    /// illuminance (lux); default from 0 to a round number above the largest value.
    pub daylight_factor_scale: Option<String>,
    pub illuminance_scale: Option<String>,
}

impl Default for OutputsSpec {
    fn default() -> OutputsSpec {
        OutputsSpec {
            directory: None,
            baked_gltf: true,
            csv: true,
            pictures: true,
            daylight_factor_scale: None,
            illuminance_scale: None,
        }
    }
}

/// Remove `//` and `/* */` comments outside strings, keeping line breaks (so that parse
/// errors point at the right line).
pub fn strip_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut chars = text.chars().peekable();
    let (mut in_string, mut escaped) = (false, false);
    while let Some(c) = chars.next() {
        if in_string {
            out.push(c);
            if escaped {
                escaped = false;
            } else if c == '\\' {
                escaped = true;
            } else if c == '"' {
                in_string = false;
            }
            continue;
        }
        match (c, chars.peek()) {
            ('"', _) => {
                in_string = true;
                out.push(c);
            }
            ('/', Some('/')) => {
                for d in chars.by_ref() {
                    if d == '\n' {
                        out.push('\n');
                        break;
                    }
                }
            }
            ('/', Some('*')) => {
                chars.next();
                let mut last = ' ';
                for d in chars.by_ref() {
                    if d == '\n' {
                        out.push('\n');
                    }
                    if last == '*' && d == '/' {
                        break;
                    }
                    last = d;
                }
            }
            _ => out.push(c),
        }
    }
    out
}

/// Read a study file as JSON (comments stripped), without interpreting it.
///
/// # Errors
/// Unreadable file, or malformed JSON with its line and column.
pub fn read_json(path: &Path) -> Result<Value> {
    let text = std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    serde_json::from_str(&strip_comments(&text)).map_err(|e| Error::Invalid {
        path: path.to_path_buf(),
        place: format!("line {} column {}", e.line(), e.column()),
        message: e.to_string(),
    })
}

/// Interpret a study's JSON.
///
/// # Errors
/// A missing field, an unknown one, or a wrong type, with where.
pub fn parse(value: Value, path: &Path) -> Result<StudyFile> {
    serde_json::from_value(value).map_err(|e| Error::Invalid {
        path: path.to_path_buf(),
        place: "study".into(),
        message: e.to_string(),
    })
}

/// What a study produced.
pub struct StudyOutcome {
    /// The whole report (also written as `report.json`).
    pub report: Value,
    pub directory: PathBuf,
    pub files: Vec<PathBuf>,
    pub warnings: Vec<Warning>,
}

/// Resolve a path written in the study file against the file's directory.
fn beside(study: &Path, relative: &str) -> PathBuf {
    let p = Path::new(relative);
    if p.is_absolute() {
        p.to_path_buf()
    } else {
        study.parent().unwrap_or(Path::new("")).join(p)
    }
}

/// The sun of a case: where it is and its beam.
#[derive(Debug, Clone, Copy, serde::Serialize)]
struct SunState {
    altitude_deg: f64,
    azimuth_deg: f64,
    /// Model azimuth (from -Z toward +X), degrees.
    model_azimuth_deg: f64,
    direct_normal_lux: f64,
}

/// Everything a case's bake needs, worked out from its spec.
struct CaseSetup {
    sky: Option<Sky>,
    sun: Option<SunState>,
    sun_light: Option<Light>,
    perez: Option<PerezSky>,
    electric: bool,
}

fn case_setup(study: &StudyFile, case: &CaseSpec, path: &Path) -> Result<CaseSetup> {
    let invalid = |message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: format!("case '{}'", case.name),
        message,
    };
    // The sun's position, from the time at the site or as stated.
    let position = match &case.time {
        Some(t) => {
            let site = study.site.ok_or_else(|| {
                invalid("a time needs a \"site\" (latitude, longitude, time_zone)".into())
            })?;
            let time = LocalTime::parse(t).map_err(invalid)?;
            let p = sun::position(
                &Site {
                    latitude_deg: site.latitude,
                    longitude_deg: site.longitude,
                    time_zone_hours: site.time_zone,
                },
                &time,
                &Atmosphere::default(),
            );
            Some((
                p.altitude_deg,
                p.azimuth_deg,
                sun::day_of_year(time.year, time.month, time.day),
            ))
        }
        None => None,
    };
    let needs_sun = matches!(case.sky, SkySpec::CieGeneral { .. } | SkySpec::Perez { .. });
    let (altitude, azimuth, day) = match (&case.sky, position) {
        (_, Some(p)) => p,
        (
            SkySpec::CieGeneral {
                sun_altitude: Some(a),
                sun_azimuth: Some(z),
                ..
            },
            None,
        ) => (*a, *z, 172),
        _ if needs_sun => {
            return Err(invalid(
                "this sky needs the sun: give the case a \"time\" (and the study a \"site\"), or sun_altitude and sun_azimuth".into(),
            ))
        }
        _ => (f64::NAN, f64::NAN, 172),
    };
    if needs_sun && altitude <= 0.0 {
        return Err(invalid(format!(
            "the sun is below the horizon then (altitude {altitude:.2} degrees)"
        )));
    }
    let model_azimuth = azimuth + study.north_deg;
    let ground = study.ground_reflectance;
    let (sky, direct_normal, perez) = match &case.sky {
        SkySpec::None => (None, 0.0, None),
        SkySpec::Uniform {
            horizontal_illuminance,
        } => (
            Some(Sky::new(SkyModel::Uniform, *horizontal_illuminance, ground).map_err(invalid)?),
            0.0,
            None,
        ),
        SkySpec::CieOvercast {
            horizontal_illuminance,
        } => (
            Some(
                Sky::new(SkyModel::CieOvercast, *horizontal_illuminance, ground)
                    .map_err(invalid)?,
            ),
            0.0,
            None,
        ),
        SkySpec::CieGeneral {
            sky_type,
            diffuse_horizontal_illuminance,
            direct_normal_illuminance,
            ..
        } => {
            if !(direct_normal_illuminance.is_finite()
                && *direct_normal_illuminance >= 0.0
                && *direct_normal_illuminance < 150_000.0)
            {
                return Err(invalid(format!(
                    "direct_normal_illuminance {direct_normal_illuminance} lux must be in [0, 150000) (the solar constant is 127500 lux)"
                )));
            }
            (
                Some(
                    Sky::new(
                        SkyModel::CieGeneral {
                            sky_type: *sky_type,
                            sun_altitude_deg: altitude,
                            sun_azimuth_deg: model_azimuth,
                        },
                        *diffuse_horizontal_illuminance,
                        ground,
                    )
                    .map_err(invalid)?,
                ),
                *direct_normal_illuminance,
                None,
            )
        }
        SkySpec::Perez {
            direct_normal,
            diffuse_horizontal,
            unit,
            dew_point_c,
        } => {
            let p = PerezSky::new(
                *direct_normal,
                *diffuse_horizontal,
                *unit,
                90.0 - altitude,
                day,
                *dew_point_c,
            )
            .map_err(invalid)?;
            (
                Some(
                    Sky::new(
                        SkyModel::Perez {
                            epsilon: p.epsilon,
                            delta: p.delta,
                            sun_altitude_deg: altitude,
                            sun_azimuth_deg: model_azimuth,
                        },
                        p.diffuse_horizontal_lux,
                        ground,
                    )
                    .map_err(invalid)?,
                ),
                p.direct_normal_lux,
                Some(p),
            )
        }
    };
    let sun_state = needs_sun.then_some(SunState {
        altitude_deg: altitude,
        azimuth_deg: azimuth.rem_euclid(360.0),
        model_azimuth_deg: model_azimuth.rem_euclid(360.0),
        direct_normal_lux: direct_normal,
    });
    let to_sun = sun::model_direction(altitude, azimuth, study.north_deg);
    let sun_light = (needs_sun && direct_normal > 0.0).then(|| Light::Directional {
        direction: -to_sun,
        illuminance_lux: Rgb::splat(direct_normal),
        angular_radius: sun::SUN_ANGULAR_RADIUS_DEG.to_radians(),
    });
    let sky = sky.map(|s| s.with_sun_on_ground(direct_normal * to_sun.y.max(0.0)));
    Ok(CaseSetup {
        sky,
        sun: sun_state,
        sun_light,
        perez,
        electric: case
            .electric_light
            .unwrap_or(matches!(case.sky, SkySpec::None)),
    })
}

/// The scene without the model's lamps and emissive surfaces: daylight alone.
fn daylight_scene(scene: &Scene) -> Scene {
    let mut s = scene.clone();
    s.lights.clear();
    for m in &mut s.materials {
        m.emission = Rgb::ZERO;
        m.emission_texture = None;
    }
    s
}

/// The scene a case lights: without the model's lamps unless asked, plus the sun.
fn case_scene(scene: &Scene, setup: &CaseSetup) -> Scene {
    let mut s = if setup.electric {
        scene.clone()
    } else {
        daylight_scene(scene)
    };
    if let Some(sun) = &setup.sun_light {
        s.lights.push(sun.clone());
    }
    s
}

/// Build the grids of a study.
///
/// # Errors
/// A grid that cannot be laid out, with its name.
pub fn grids(study: &StudyFile, scene: &Scene, path: &Path) -> Result<Vec<Grid>> {
    let zone = study
        .metrics
        .museum
        .as_ref()
        .map(|m| m.wall_zone)
        .unwrap_or_else(default_zone);
    let mut out: Vec<Grid> = Vec::new();
    if study.grids.is_empty() && study.points.is_empty() {
        // Nothing asked for: a work plane over the whole model's footprint.
        let (lo, hi) = (scene.bounds_min, scene.bounds_max);
        out.push(grid::horizontal(
            scene,
            "work plane",
            &Area::Region {
                min: [lo.x, lo.z],
                max: [hi.x, hi.z],
                floor: lo.y,
            },
            default_height(),
            default_border(),
            None,
            path,
        )?);
    }
    for spec in &study.grids {
        let g = match spec {
            GridSpec::Horizontal {
                name,
                surface,
                region,
                height,
                border,
                spacing,
            } => {
                let area = match (surface, region) {
                    (Some(s), None) => Area::Surface(s),
                    (None, Some(r)) => Area::Region {
                        min: r.min,
                        max: r.max,
                        floor: r.floor.unwrap_or(scene.bounds_min.y),
                    },
                    _ => {
                        return Err(Error::Invalid {
                            path: path.to_path_buf(),
                            place: format!("grid '{name}'"),
                            message: "give either \"surface\" or \"region\"".into(),
                        })
                    }
                };
                grid::horizontal(scene, name, &area, *height, *border, *spacing, path)?
            }
            GridSpec::Wall {
                name,
                surface,
                zone: z,
                floor,
                offset,
                facing,
                spacing,
            } => grid::wall(
                scene,
                name,
                surface,
                z.unwrap_or(zone),
                *floor,
                *offset,
                facing.map(DVec3::from),
                *spacing,
                path,
            )?,
        };
        if out.iter().any(|o| o.name == g.name) {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                place: format!("grid '{}'", g.name),
                message: "two grids have this name".into(),
            });
        }
        out.push(g);
    }
    Ok(out)
}

/// File-name-safe form of a name.
fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_matches('_').to_string();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}

/// Run a study read from `path` (already parsed into `study`), writing into `out_dir` (or
/// the study's own output directory). `threads` 0: all cores.
///
/// # Errors
/// Bad input anywhere (named), a failed bake, or an output that cannot be written.
pub fn run(
    study: &StudyFile,
    path: &Path,
    out_dir: Option<&Path>,
    threads: usize,
    observer: &dyn Observer,
) -> Result<StudyOutcome> {
    let start = Instant::now();
    let invalid = |place: &str, message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: place.into(),
        message,
    };
    if study.cases.is_empty() && study.annual.is_none() {
        return Err(invalid(
            "cases",
            "the study has no cases and no \"annual\" run: nothing to compute".into(),
        ));
    }
    let mut names = std::collections::HashSet::new();
    for c in &study.cases {
        if !names.insert(slug(&c.name)) {
            return Err(invalid(
                &format!("case '{}'", c.name),
                "two cases have this name (or the same file name)".into(),
            ));
        }
    }
    if !(study.north_deg.is_finite()) {
        return Err(invalid("north_deg", "must be a number of degrees".into()));
    }
    if let Some(site) = &study.site {
        if !((-90.0..=90.0).contains(&site.latitude)
            && (-180.0..=180.0).contains(&site.longitude)
            && (-14.0..=14.0).contains(&site.time_zone))
        {
            return Err(invalid(
                "site",
                format!("latitude {} must be in [-90, 90], longitude {} in [-180, 180], time_zone {} in [-14, 14] hours", site.latitude, site.longitude, site.time_zone),
            ));
        }
    }
    let scale_of = |s: &Option<String>| s.as_deref().map(Scale::parse).transpose();
    let df_scale = scale_of(&study.outputs.daylight_factor_scale)?;
    let lux_scale = scale_of(&study.outputs.illuminance_scale)?;
    // Work out every case before the first bake, so a mistake in the last costs nothing.
    let setups: Vec<CaseSetup> = study
        .cases
        .iter()
        .map(|c| case_setup(study, c, path))
        .collect::<Result<_>>()?;

    let scene_path = beside(path, &study.scene);
    let imported = crate::import(
        &scene_path,
        &crate::ImportOptions {
            emissive_scale: study.emissive_scale,
            two_sided: study.two_sided,
            require_light: false,
        },
    )?;
    let mut scene = imported.scene;
    for g in &study.glazing {
        let place = format!("glazing '{}'", g.material);
        if let Some(t) = g.normal_transmittance {
            if !(t > 0.0 && t < 1.0) {
                return Err(invalid(
                    &place,
                    format!("normal_transmittance {t} must be in (0, 1)"),
                ));
            }
        }
        let ior = g.ior.unwrap_or(1.5);
        if !(ior > 1.0 && ior < 4.0) {
            return Err(invalid(&place, format!("ior {ior} must be in (1, 4)")));
        }
        let mut found = false;
        for m in scene.materials.iter_mut().filter(|m| m.name == g.material) {
            m.transmission = 1.0;
            m.ior = ior;
            m.normal_transmittance = g.normal_transmittance;
            m.reflectance = Rgb::ZERO;
            found = true;
        }
        if !found {
            return Err(invalid(
                &place,
                format!(
                    "{} has no material called '{}'",
                    scene_path.display(),
                    g.material
                ),
            ));
        }
    }
    let scene = &scene;
    let mut warnings = imported.warnings.clone();
    let grids = grids(study, scene, path)?;
    let mut point_sets: Vec<(String, Vec<Sensor>)> = Vec::new();
    for p in &study.points {
        point_sets.push((
            p.name.clone(),
            crate::sensors::read(&beside(path, &p.file))?,
        ));
    }
    if let Some(museum) = &study.metrics.museum {
        for limit in &museum.limits {
            if !(limit.max_lux > 0.0 && limit.max_lux.is_finite()) {
                return Err(invalid(
                    &format!("museum limit '{}'", limit.category),
                    format!("max_lux {} must be > 0", limit.max_lux),
                ));
            }
            if let Some(h) = limit.max_lux_hours_per_year {
                if !(h > 0.0 && h.is_finite()) {
                    return Err(invalid(
                        &format!("museum limit '{}'", limit.category),
                        format!("max_lux_hours_per_year {h} must be > 0"),
                    ));
                }
            }
            for g in limit.grids.iter().flatten() {
                if !grids.iter().any(|x| &x.name == g) {
                    return Err(invalid(
                        &format!("museum limit '{}'", limit.category),
                        format!("no grid is called '{g}'"),
                    ));
                }
            }
        }
    }
    let sensors: Vec<Sensor> = grids
        .iter()
        .flat_map(|g| g.sensors.iter().copied())
        .chain(point_sets.iter().flat_map(|(_, s)| s.iter().copied()))
        .collect();
    let annual_input = match &study.annual {
        Some(spec) => Some(annual::AnnualInput {
            spec,
            thresholds: annual::thresholds(spec, path)?,
            weather: annual::weather(spec, study, path, &mut warnings)?,
        }),
        None => None,
    };

    let directory = match out_dir {
        Some(d) => d.to_path_buf(),
        None => match &study.outputs.directory {
            Some(d) => beside(path, d),
            None => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "study".into());
                beside(path, &format!("{stem}_results"))
            }
        },
    };
    std::fs::create_dir_all(&directory).map_err(|e| Error::Io {
        path: directory.clone(),
        source: e,
    })?;
    let mut out = Written {
        directory: directory.clone(),
        files: Vec::new(),
    };

    let mut case_reports = Vec::new();
    let mut annual_report: Option<Value> = None;
    let annual_context = annual::Context {
        study,
        path,
        scene,
        grids: &grids,
        point_sets: &point_sets,
        sensors: &sensors,
        threads,
        observer,
    };
    for (k, (case, setup)) in study.cases.iter().zip(&setups).enumerate() {
        observer.note(&format!(
            "case {}/{}: {}",
            k + 1,
            study.cases.len(),
            case.name
        ));
        let lit = case_scene(scene, setup);
        if setup.sky.is_none() && !lit.has_light() {
            return Err(invalid(
                &format!("case '{}'", case.name),
                "no sky and no light in the model: nothing lights this case".into(),
            ));
        }
        let mut settings = BakeSettings::preset(study.quality);
        settings.sky = setup.sky;
        let bake = crate::run(&lit, &settings, &sensors, threads, observer)?;
        warnings.extend(bake.report.warnings.iter().map(|w| {
            Warning::new(
                format!("case '{}': {}", case.name, w.place),
                w.message.clone(),
            )
        }));
        // A daylight factor exists for skies without a sun (CIE overcast, uniform).
        let df_base = match (&case.sky, setup.electric) {
            (
                SkySpec::CieOvercast {
                    horizontal_illuminance,
                },
                false,
            )
            | (
                SkySpec::Uniform {
                    horizontal_illuminance,
                },
                false,
            ) => Some(*horizontal_illuminance),
            _ => None,
        };
        let lux: Vec<f64> = bake.readings.iter().map(|r| r.illuminance_lux).collect();
        let mut offset = 0;
        let mut grid_reports = Vec::new();
        let mut grid_values: Vec<(&Grid, &[f64])> = Vec::new();
        let slug_case = slug(&case.name);
        for g in &grids {
            let values = &lux[offset..offset + g.sensors.len()];
            let readings = &bake.readings[offset..offset + g.sensors.len()];
            offset += g.sensors.len();
            grid_values.push((g, values));
            let mut entry = json!({
                "name": g.name,
                "kind": g.kind,
                "points": g.sensors.len(),
                "columns": g.columns,
                "rows": g.rows,
                "spacing_m": [g.spacing_u_m, g.spacing_v_m],
                "illuminance": metrics::stats(values, "lx", &study.metrics.illuminance_thresholds_lux),
            });
            let df: Option<Vec<f64>> =
                df_base.map(|e| values.iter().map(|v| 100.0 * v / e).collect());
            if let Some(df) = &df {
                entry["daylight_factor"] = json!(metrics::stats(
                    df,
                    "%",
                    &study.metrics.daylight_factor_thresholds_percent
                ));
            }
            let stem = format!("{}_{}", slug_case, slug(&g.name));
            if study.outputs.csv {
                out.bytes(
                    format!("{stem}.csv"),
                    crate::sensors::to_csv(&g.sensors, readings, df_base).as_bytes(),
                )?;
            }
            if study.outputs.pictures {
                let (values, unit, scale) = match &df {
                    Some(df) => (
                        df.clone(),
                        "DF %",
                        df_scale.unwrap_or_else(|| plan::auto_scale(df)),
                    ),
                    None => (
                        values.to_vec(),
                        "lux",
                        lux_scale.unwrap_or_else(|| plan::auto_scale(values)),
                    ),
                };
                let title = format!("{}: {} ({})", case.name, g.name, unit);
                let picture = plan::picture(g, &values, &scale, unit, &title, study.north_deg);
                let p = out.path(format!("{stem}.png"));
                picture.write_png(&p)?;
                entry["picture"] = json!(p.display().to_string());
            }
            grid_reports.push(entry);
        }
        let mut point_reports = Vec::new();
        for (name, s) in &point_sets {
            let readings = &bake.readings[offset..offset + s.len()];
            let values = &lux[offset..offset + s.len()];
            offset += s.len();
            let mut entry = json!({
                "name": name,
                "points": s.len(),
                "illuminance": metrics::stats(values, "lx", &study.metrics.illuminance_thresholds_lux),
            });
            if let Some(e) = df_base {
                let df: Vec<f64> = values.iter().map(|v| 100.0 * v / e).collect();
                entry["daylight_factor"] = json!(metrics::stats(
                    &df,
                    "%",
                    &study.metrics.daylight_factor_thresholds_percent
                ));
            }
            if study.outputs.csv {
                out.bytes(
                    format!("{}_{}.csv", slug_case, slug(name)),
                    crate::sensors::to_csv(s, readings, df_base).as_bytes(),
                )?;
            }
            point_reports.push(entry);
        }
        // Museum: vertical illuminance against conservation limits.
        let mut museum = Vec::new();
        if let Some(spec) = &study.metrics.museum {
            for limit in &spec.limits {
                let chosen: Vec<&(&Grid, &[f64])> = grid_values
                    .iter()
                    .filter(|(g, _)| match &limit.grids {
                        Some(list) => list.contains(&g.name),
                        None => g.kind == grid::GridKind::Vertical,
                    })
                    .collect();
                let mut over = Vec::new();
                let mut checked = 0;
                let mut worst: f64 = 0.0;
                for (g, values) in &chosen {
                    checked += values.len();
                    worst = values.iter().cloned().fold(worst, f64::max);
                    over.extend(metrics::exceedances(
                        &g.name,
                        &g.sensors,
                        values,
                        limit.max_lux,
                    ));
                }
                over.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
                museum.push(json!({
                    "category": limit.category,
                    "limit_lux": limit.max_lux,
                    "grids": chosen.iter().map(|(g, _)| g.name.clone()).collect::<Vec<_>>(),
                    "points_checked": checked,
                    "points_over": over.len(),
                    "share_over": if checked > 0 { over.len() as f64 / checked as f64 } else { 0.0 },
                    "maximum_lux": worst,
                    "passes": over.is_empty(),
                    "exceedances": over,
                }));
            }
        }
        // Every surface has a value: area-weighted summaries per material from the solved
        // elements, inside faces apart from outside ones (those that see the open sky over
        // more than half of their hemisphere: the outer skin of double-sided walls and roofs).
        let surfaces = surface_summaries(&lit, &bake, df_base);
        if study.outputs.baked_gltf {
            let (colors, exposure) = crate::bake::display_colors(&bake.baked);
            let mut extras = crate::export::extras(
                &scene_path.display().to_string(),
                &settings,
                &bake,
                exposure,
            );
            extras["lambert"]["study_case"] = json!(case.name);
            if let Some(e) = df_base {
                extras["lambert"]["daylight_factor_percent_per_lux"] = json!(100.0 / e);
            }
            let p = out.path(format!("{slug_case}.glb"));
            crate::export::write(&p, &lit, &bake.baked, &colors, extras, df_base)?;
        }
        let r = &bake.report;
        case_reports.push(json!({
            "name": case.name,
            "sky": case.sky,
            "time": case.time,
            "sun": setup.sun,
            "perez": setup.perez,
            "electric_light": setup.electric,
            "unobstructed_sky_horizontal_lux": setup.sky.map(|s| s.horizontal_illuminance_lux),
            "daylight_factor_reference_lux": df_base,
            "grids": grid_reports,
            "points": point_reports,
            "museum": museum,
            "surfaces": surfaces,
            "bake": {
                "elements": r.counts.elements,
                "links": r.counts.links,
                "total_seconds": r.total_seconds,
                "rays": r.rays_total,
                "rays_per_second": r.rays_per_second,
                "peak_memory_bytes": r.peak_memory_bytes,
                "residual": bake.solution.residual,
                "converged": bake.solution.converged,
                "energy_relative_error": r.energy.relative_error,
                "energy": r.energy,
                "stages": r.stages,
                "skipped": r.skipped,
            },
        }));
        // The year builds on the first daylight-factor case's bake (the same scene without
        // lamps, quality and sky) instead of baking it again.
        if let (
            Some(input),
            None,
            SkySpec::CieOvercast {
                horizontal_illuminance,
            },
            false,
        ) = (&annual_input, &annual_report, &case.sky, setup.electric)
        {
            annual_report = Some(annual::run(
                input,
                Some(annual::SharedBake {
                    bake: &bake,
                    case: &case.name,
                    horizontal_lux: *horizontal_illuminance,
                }),
                &annual_context,
                &mut out,
                &mut warnings,
            )?);
        }
    }
    let annual_report = match (&annual_input, annual_report) {
        (_, Some(done)) => Some(done),
        (Some(input), None) => Some(annual::run(
            input,
            None,
            &annual_context,
            &mut out,
            &mut warnings,
        )?),
        (None, None) => None,
    };
    let report = json!({
        "lambert_version": env!("CARGO_PKG_VERSION"),
        "study": path.display().to_string(),
        "scene": scene_path.display().to_string(),
        "quality": study.quality,
        "site": study.site,
        "north_deg": study.north_deg,
        "ground_reflectance": study.ground_reflectance,
        "units": {"illuminance": "lx", "daylight_factor": "% of the unobstructed horizontal illuminance of the sky", "angles": "degrees", "lengths": "m"},
        "grids": grids,
        "cases": case_reports,
        "annual": annual_report,
        "warnings": warnings,
        "total_seconds": start.elapsed().as_secs_f64(),
    });
    out.bytes(
        "report.json".into(),
        &serde_json::to_vec_pretty(&report).unwrap_or_default(),
    )?;
    Ok(StudyOutcome {
        report,
        directory,
        files: out.files,
        warnings,
    })
}

/// Per material and side (inside, outside), the area, mean, minimum and maximum of the
/// element-average illuminance (and the mean daylight factor against `df_base`).
fn surface_summaries(scene: &Scene, bake: &crate::Bake, df_base: Option<f64>) -> Vec<Value> {
    #[derive(Default)]
    struct Acc {
        area: f64,
        integral: f64,
        min: f64,
        max: f64,
    }
    let mut acc: std::collections::BTreeMap<(String, bool), Acc> = Default::default();
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        let t = bake.mesh.faces[e.face as usize].triangle as usize;
        let material = scene.materials[scene.triangles[t].material.0 as usize]
            .name
            .clone();
        let outside = bake.sky_view.get(i).is_some_and(|&v| v > 0.5);
        let lux = crate::math::luminance(bake.direct_illuminance[i] + bake.indirect_illuminance[i]);
        let a = acc.entry((material, outside)).or_insert(Acc {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            ..Default::default()
        });
        a.area += e.area_m2;
        a.integral += e.area_m2 * lux;
        a.min = a.min.min(lux);
        a.max = a.max.max(lux);
    }
    acc.into_iter()
        .map(|((material, outside), a)| {
            let mean = a.integral / a.area.max(f64::MIN_POSITIVE);
            let mut v = json!({
                "material": material,
                "side": if outside { "outside" } else { "inside" },
                "area_m2": a.area,
                "mean_lux": mean,
                "min_lux": a.min,
                "max_lux": a.max,
            });
            if let Some(e) = df_base {
                v["mean_daylight_factor_percent"] = json!(100.0 * mean / e);
            }
            v
        })
        .collect()
}

/// The output directory and what has been written into it.
struct Written {
    directory: PathBuf,
    files: Vec<PathBuf>,
}

impl Written {
    /// A path in the directory, listed as written (its writer writes it atomically).
    fn path(&mut self, name: String) -> PathBuf {
        let p = self.directory.join(name);
        self.files.push(p.clone());
        p
    }

    fn bytes(&mut self, name: String, bytes: &[u8]) -> Result<()> {
        let p = self.path(name);
        crate::export::write_atomic(&p, bytes)
    }
}
