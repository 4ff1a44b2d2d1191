//! Sensor points: illuminance at each from the solved radiosity (`io::points` reads points
//! files and writes the answers as CSV).
//!
//! Direct light is evaluated exactly at the sensor (`radiosity::direct`); inter-reflected light is
//! gathered by cosine-distributed rays around the sensor's direction, each taking the reflected
//! radiance of the element it hits: `E_ind = pi * mean(L_r)`. Nothing is interpolated from
//! vertices.

use crate::math::{cosine_direction, hash_offset, r2_point, DVec3, Rgb};
use crate::radiosity::direct::DirectLight;
use crate::radiosity::mesh::{Mesh, NONE};
use crate::radiosity::visibility::Visibility;
use rayon::prelude::*;

/// A sensor: a point and the unit direction its receiving surface faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    pub position: DVec3,
    pub direction: DVec3,
}

/// Illuminance at one sensor, lux.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Reading {
    pub illuminance_lux: f64,
    pub direct_lux: f64,
    pub indirect_lux: f64,
    /// Standard error of `indirect_lux` from the spread of the gather rays' values, lux.
    #[serde(skip)]
    pub indirect_standard_error_lux: f64,
}

/// Illuminance at every sensor, and the rays cast.
pub fn gather(
    sensors: &[Sensor],
    mesh: &Mesh,
    vis: &Visibility,
    direct: &DirectLight,
    reflected: &[Rgb],
    rays_per_sensor: u32,
    seed: u64,
) -> (Vec<Reading>, u64) {
    let results: Vec<(Reading, u64)> = sensors
        .par_iter()
        .enumerate()
        .map(|(s, sensor)| {
            let key = 0x5E45_0000_0000_0000 ^ s as u64;
            let (e_direct, mut rays) =
                direct.illuminance(vis, sensor.position, sensor.direction, key);
            let mut sum = Rgb::ZERO;
            let mut squares = 0.0;
            rays += elements_seen(sensor, mesh, vis, rays_per_sensor, seed ^ key, |j| {
                sum += reflected[j];
                squares += crate::math::luminance(reflected[j]).powi(2);
            });
            let n = rays_per_sensor.max(1) as f64;
            let e_indirect = sum * (std::f64::consts::PI / n);
            let direct_lux = crate::math::luminance(e_direct);
            let indirect_lux = crate::math::luminance(e_indirect);
            // E = pi mean(L) over the rays (misses count 0): its standard error.
            let mean = indirect_lux / std::f64::consts::PI;
            let variance = (squares / n - mean * mean).max(0.0);
            (
                Reading {
                    illuminance_lux: direct_lux + indirect_lux,
                    direct_lux,
                    indirect_lux,
                    indirect_standard_error_lux: std::f64::consts::PI * (variance / n).sqrt(),
                },
                rays,
            )
        })
        .collect();
    let rays = results.iter().map(|r| r.1).sum();
    (results.into_iter().map(|r| r.0).collect(), rays)
}

/// Cast `rays` cosine-distributed rays from `sensor` and call `seen(element)` for the element
/// each one hits first (none for rays that leave the scene or meet a back face): the mean of a
/// quantity over the calls, times pi, is the illuminance it stands for. Returns the rays cast.
pub fn elements_seen(
    sensor: &Sensor,
    mesh: &Mesh,
    vis: &Visibility,
    rays: u32,
    seed: u64,
    mut seen: impl FnMut(usize),
) -> u64 {
    let origin = vis.offset(sensor.position, sensor.direction);
    let rotation = hash_offset(seed);
    for k in 0..rays {
        let (a, b) = r2_point(k, rotation);
        let d = cosine_direction(sensor.direction, a, b);
        if let Some(hit) = vis.intersect(origin, d) {
            let face = mesh.face_seen(hit.triangle, d);
            if face != NONE {
                seen(mesh.element_at_hit(face, hit.u, hit.v) as usize);
            }
        }
    }
    rays as u64
}
