//! Each record of a weather file as the annual run sees it: the sun's place at the middle of the
//! hour, clock time for occupancy, and the Perez all-weather sky (Perez 1990 efficacies and 1993
//! luminance distribution) on the Tregenza patches, normalised to the record's diffuse
//! horizontal illuminance, with the ground lit by sky and sun.

use super::tregenza::{Patch, GROUND, PATCHES, SKY_PATCHES};
use super::AnnualSettings;
use crate::daylight::sky::{PerezSky, Radiometry, Sky, SkyModel};
use crate::daylight::sun::{self, Atmosphere, LocalTime};
use crate::daylight::weather::Hour;
use crate::math::{DVec3, Rgb};
use crate::scene::light::Light;
use std::f64::consts::PI;

/// One record of the weather file as simulated.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct HourState {
    /// Sun above the horizon and diffuse light: the hour has daylight.
    pub daylit: bool,
    /// The sun's altitude, degrees.
    pub sun_altitude_deg: f64,
    /// Diffuse horizontal and direct normal illuminance (Perez et al. 1990 efficacies), lux.
    pub diffuse_horizontal_lux: f64,
    /// Direct normal illuminance, lux.
    pub direct_normal_lux: f64,
    /// Local standard time at the middle of the hour, hours after midnight.
    pub mid_hours: f64,
    /// Local clock time then (standard time plus daylight saving): what occupancy counts.
    pub clock_hours: f64,
}

/// The sun, its sky and its ground for one record, or `None` for a dark hour.
pub(super) struct HourSky {
    /// The hour's state.
    pub state: HourState,
    /// Toward the sun, model frame.
    pub to_sun: DVec3,
    /// Luminance of each patch and the ground, cd/m2.
    pub patch_luminance: [f64; PATCHES],
}

// Long: one record's sun position, Perez indices and sky in the order the model derives them, each step feeding the next.
pub(super) fn hour_sky(
    h: &Hour,
    settings: &AnnualSettings,
    patches: &[Patch],
    calendar_year: i32,
) -> (HourState, Option<HourSky>) {
    // Weather files of "typical years" mix years month by month; the sun's place is the same
    // to a small fraction of a degree in any year of the span daylight::sun covers.
    let year = if (1900..=2100).contains(&h.year) {
        h.year
    } else {
        2001
    };
    let time = LocalTime {
        year,
        month: h.month,
        day: h.day,
        hours: h.mid_hours(),
    };
    let p = sun::position(&settings.site, &time, &Atmosphere::default());
    let mut state = HourState {
        sun_altitude_deg: p.altitude_deg,
        mid_hours: h.mid_hours(),
        clock_hours: h.mid_hours()
            + settings.daylight_saving.offset(
                calendar_year,
                h.month,
                h.day,
                h.mid_hours(),
                settings.site.time_zone_hours,
            ),
        ..Default::default()
    };
    if p.altitude_deg <= 0.0 || h.diffuse_horizontal <= 0.0 {
        return (state, None);
    }
    let Ok(perez) = PerezSky::new(
        h.direct_normal,
        h.diffuse_horizontal,
        Radiometry::Irradiance,
        90.0 - p.altitude_deg,
        sun::day_of_year(year, h.month, h.day),
        h.dew_point_c,
    ) else {
        return (state, None);
    };
    let shape = Sky::shape(SkyModel::Perez {
        epsilon: perez.epsilon,
        delta: perez.delta,
        sun_altitude_deg: p.altitude_deg,
        sun_azimuth_deg: p.azimuth_deg + settings.north_deg,
    });
    // Normalised on the patches themselves, so that the discretised sky gives exactly the
    // diffuse horizontal illuminance of the record.
    let mut patch_luminance = [0.0; PATCHES];
    let mut norm = 0.0;
    for (k, patch) in patches.iter().enumerate() {
        patch_luminance[k] = shape.relative(patch.centre);
        norm += patch_luminance[k] * patch.cos_weight;
    }
    if norm <= 0.0 {
        return (state, None);
    }
    for l in &mut patch_luminance[..SKY_PATCHES] {
        *l *= perez.diffuse_horizontal_lux / norm;
    }
    let to_sun = sun::model_direction(p.altitude_deg, p.azimuth_deg, settings.north_deg);
    patch_luminance[GROUND] = settings.ground_reflectance
        * (perez.diffuse_horizontal_lux + perez.direct_normal_lux * to_sun.y.max(0.0))
        / PI;
    state.daylit = true;
    state.diffuse_horizontal_lux = perez.diffuse_horizontal_lux;
    state.direct_normal_lux = perez.direct_normal_lux;
    (
        state,
        Some(HourSky {
            state,
            to_sun,
            patch_luminance,
        }),
    )
}

pub(super) fn sun_light(to_sun: DVec3) -> Light {
    Light::Directional {
        direction: -to_sun,
        illuminance_lux: Rgb::ONE,
        angular_radius: sun::SUN_ANGULAR_RADIUS_DEG.to_radians(),
    }
}
