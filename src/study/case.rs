//! One lighting case of a study, worked out from its spec before any bake: where the sun is
//! (from the site and the local time, or as stated), the sky it makes (CIE overcast, uniform,
//! a CIE general sky or the Perez all-weather sky), the sun's beam as a directional light, and
//! whether the model's own lamps are on.
//!
//! Orientation: +Y is up; true north points `north_deg` degrees from model -Z toward +X.

use super::file::{CaseSpec, SkySpec, StudyFile};
use crate::daylight::sky::{PerezSky, Sky, SkyModel};
use crate::daylight::sun::{self, Atmosphere, LocalTime, Site};
use crate::error::{Error, Result};
use crate::math::Rgb;
use crate::scene::light::Light;
use crate::scene::Scene;
use std::path::Path;

/// The sun of a case: where it is and its beam.
#[derive(Debug, Clone, Copy, serde::Serialize, serde::Deserialize)]
pub struct SunState {
    /// Altitude, degrees.
    pub altitude_deg: f64,
    /// Azimuth, degrees clockwise from true north.
    pub azimuth_deg: f64,
    /// Model azimuth (from -Z toward +X), degrees.
    pub model_azimuth_deg: f64,
    /// Direct normal illuminance, lux.
    pub direct_normal_lux: f64,
}

/// Everything a case's bake needs, worked out from its spec.
pub struct CaseSetup {
    /// The case's sky.
    pub sky: Option<Sky>,
    /// The sun, when it is up.
    pub sun: Option<SunState>,
    /// The sun as a directional light.
    pub sun_light: Option<Light>,
    /// The Perez sky's indices.
    pub perez: Option<PerezSky>,
    /// Whether the model's lamps are on.
    pub electric: bool,
    /// Light groups dimmed for the case (name to factor; 0: off).
    pub groups: std::collections::BTreeMap<String, f64>,
}

/// The sun's altitude and true azimuth (degrees) and the day of the year: at the case's time
/// at the study's site, else as the sky states them. NaN where the case needs no sun.
fn sun_position(
    study: &StudyFile,
    case: &CaseSpec,
    invalid: &dyn Fn(String) -> Error,
) -> Result<(f64, f64, u32)> {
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
    let needs_sun = needs_sun(&case.sky);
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
    Ok((altitude, azimuth, day))
}

/// Skies that carry the sun.
fn needs_sun(sky: &SkySpec) -> bool {
    matches!(sky, SkySpec::CieGeneral { .. } | SkySpec::Perez { .. })
}

/// The sky of a case with the sun at `altitude` and model azimuth `model_azimuth` (degrees):
/// the sky, the sun's direct normal illuminance (lux) and, for Perez, its indices.
// Long: one match over the study's sky models, each with its sun and normalisation.
fn sky_of(
    spec: &SkySpec,
    (altitude, model_azimuth, day): (f64, f64, u32),
    ground: f64,
    invalid: &dyn Fn(String) -> Error,
) -> Result<(Option<Sky>, f64, Option<PerezSky>)> {
    let sky =
        |model: SkyModel, horizontal: f64| Sky::new(model, horizontal, ground).map_err(invalid);
    Ok(match spec {
        SkySpec::None => (None, 0.0, None),
        SkySpec::Uniform {
            horizontal_illuminance,
        } => (
            Some(sky(SkyModel::Uniform, *horizontal_illuminance)?),
            0.0,
            None,
        ),
        SkySpec::CieOvercast {
            horizontal_illuminance,
        } => (
            Some(sky(SkyModel::CieOvercast, *horizontal_illuminance)?),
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
            let model = SkyModel::CieGeneral {
                sky_type: *sky_type,
                sun_altitude_deg: altitude,
                sun_azimuth_deg: model_azimuth,
            };
            (
                Some(sky(model, *diffuse_horizontal_illuminance)?),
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
            let model = SkyModel::Perez {
                epsilon: p.epsilon,
                delta: p.delta,
                sun_altitude_deg: altitude,
                sun_azimuth_deg: model_azimuth,
            };
            (
                Some(sky(model, p.diffuse_horizontal_lux)?),
                p.direct_normal_lux,
                Some(p),
            )
        }
    })
}

/// Work out a case.
///
/// # Errors
/// A time without a site, a sky that needs the sun without one, the sun below the horizon, or
/// a bad sky value; the message names the study file and the case.
pub fn setup(study: &StudyFile, case: &CaseSpec, path: &Path) -> Result<CaseSetup> {
    let invalid = |message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: format!("case '{}'", case.name),
        message,
    };
    let (altitude, azimuth, day) = sun_position(study, case, &invalid)?;
    let model_azimuth = azimuth + study.north_deg;
    let (sky, direct_normal, perez) = sky_of(
        &case.sky,
        (altitude, model_azimuth, day),
        study.ground_reflectance,
        &invalid,
    )?;
    let needs_sun = needs_sun(&case.sky);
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
        groups: case.groups.clone(),
    })
}

/// The daylight factor's reference of a case: the unobstructed horizontal illuminance of a sky
/// without a sun (CIE overcast, uniform) when the model's lamps are off; else none.
pub fn daylight_factor_base(case: &CaseSpec, setup: &CaseSetup) -> Option<f64> {
    match (&case.sky, setup.electric) {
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
    }
}

/// The scene a case lights: without the model's lamps unless asked, plus the sun.
pub fn case_scene(scene: &Scene, setup: &CaseSetup) -> Scene {
    let mut s = if setup.electric {
        scene.clone()
    } else {
        scene.daylight_only()
    };
    // The case's dimming of light groups (`radiosity::groups`): a factor on each light and
    // emissive material of the group, 0 off.
    let light_groups: Vec<String> = (0..s.lights.len()).map(|i| s.light_group(i)).collect();
    let mut k = 0;
    s.retain_lights(|l| {
        let factor = setup.groups.get(&light_groups[k]).copied();
        k += 1;
        match factor {
            Some(f) if f <= 0.0 => false,
            Some(f) => {
                l.scale_by(f);
                true
            }
            None => true,
        }
    });
    let material_groups: Vec<String> = (0..s.materials.len())
        .map(|m| s.material_group(m))
        .collect();
    for (m, material) in s.materials.iter_mut().enumerate() {
        if let Some(&f) = setup.groups.get(&material_groups[m]) {
            material.emission *= f.max(0.0);
            if f <= 0.0 {
                material.emission_texture = None;
            }
        }
    }
    if let Some(sun) = &setup.sun_light {
        s.push_light(sun.clone(), crate::scene::DAYLIGHT.into());
    }
    s.sky = setup.sky;
    s
}
