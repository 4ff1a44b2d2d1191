//! Sensor points: illuminance at each from the solved radiosity (`io::points` reads points
//! files and writes the answers as CSV).
//!
//! Direct light is evaluated exactly at the sensor (`radiosity::direct`); inter-reflected light is
//! gathered by cosine-distributed rays around the sensor's direction, each taking the reflected
//! radiance of the element it hits: `E_ind = pi * mean(L_r)`. Nothing is interpolated from
//! vertices.
//!
//! With a final gather (`FinalGather`), a ray that hits close to the sensor (within a few
//! element sizes, where one element fills much of the hemisphere) takes the radiance at its hit
//! point `y` rather than the element's mean: `L_r(y) = rho/pi (E_dir(y) + E_ind,j)`, the direct
//! light evaluated at `y` and the element's inter-reflected part kept, that is
//! `L_r,j + rho/pi (E_dir(y) - E_dir,j)` (the first bounce of the gather made exact; Reichert
//! 1992, Lischinski, Tampieri and Greenberg 1993, section 5). Only one ray in `share` evaluates
//! the correction (the first of the ray sequence, well spread), weighted by `share`, so the cost
//! stays a fraction of the gather.
//!
//! `gather` holds one sensor's reading; `reuse` shares the inter-reflected light between nearby
//! sensors (irradiance caching). Sensors, the viewer's points (`radiosity::viewer`) and the
//! annual coefficients (`annual::coefficients`) all sample the hemisphere through
//! `gather::seen_from`.

mod gather;
pub mod reuse;

pub use gather::{
    seen_from, sensor_key, FinalGather, Gathered, Lighting, Reading, Readings, Seen, Sensor,
};

use gather::{gather_each, hemisphere, sources_at};

/// Illuminance at every sensor, and the rays cast. With `reuse` > 0, sensors near one another
/// share their inter-reflected light within that accuracy (`radiosity::sensors::reuse`); direct light is
/// always each sensor's own.
pub fn gather_with(
    sensors: &[Sensor],
    lighting: &Lighting,
    rays_per_sensor: u32,
    seed: u64,
    reuse: f64,
) -> Readings {
    if reuse <= 0.0 {
        return gather_each(sensors, lighting, rays_per_sensor, seed);
    }
    // Light from sources (lamps, the sun, emissive surfaces) is each sensor's own (split over
    // MPI ranks by sensor); the sky's and the inter-reflected light are gathered over the
    // hemisphere and shared.
    let (direct, direct_rays) = crate::cluster::map_rows(sensors.len(), 1, |s, e: &mut [f64]| {
        let (sources_lux, rays) = sources_at(s, &sensors[s], lighting);
        e[0] = sources_lux;
        rays
    });
    let gather = |s: usize| hemisphere(s, &sensors[s], lighting, rays_per_sensor, seed);
    let shared = reuse::share(sensors, reuse, lighting.visibility, gather);
    let rays = direct_rays + shared.rays;
    let values = direct
        .iter()
        .zip(&shared.indirect)
        .map(|(&sources_lux, g)| {
            let direct_lux = sources_lux + g.sky_lux;
            Reading {
                illuminance_lux: direct_lux + g.indirect_lux,
                direct_lux,
                indirect_lux: g.indirect_lux,
                indirect_standard_error_lux: g.standard_error_lux,
                harmonic_distance_m: g.harmonic_distance_m,
            }
        })
        .collect();
    Readings {
        values,
        rays,
        gathered: shared.gathered,
    }
}
