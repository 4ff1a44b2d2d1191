//! Sensor points: read a points file (`x y z dx dy dz` a line, as Radiance's `rtrace -I`),
//! gather illuminance at each from the solved radiosity, write the answers as CSV.
//!
//! Direct light is evaluated exactly at the sensor (`direct.rs`); inter-reflected light is
//! gathered by cosine-distributed rays around the sensor's direction, each taking the reflected
//! radiance of the element it hits: `E_ind = pi * mean(L_r)`. Nothing is interpolated from
//! vertices.

use crate::direct::DirectLight;
use crate::error::{Error, Result};
use crate::math::{cosine_direction, hash_offset, r2_point, DVec3, Rgb};
use crate::mesh::{Mesh, NONE};
use crate::visibility::Visibility;
use rayon::prelude::*;
use std::path::Path;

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
}

/// Parse a points file.
///
/// # Errors
/// The file cannot be read, a line does not hold six finite numbers, or a direction is zero.
pub fn read(path: &Path) -> Result<Vec<Sensor>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let mut sensors = Vec::new();
    for (n, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let bad = |message: String| Error::Points {
            path: path.to_path_buf(),
            line: n + 1,
            message,
        };
        let values: Vec<f64> = line
            .split(|c: char| c.is_whitespace() || c == ',')
            .filter(|s| !s.is_empty())
            .map(|s| {
                s.parse::<f64>()
                    .map_err(|_| bad(format!("'{s}' is not a number")))
            })
            .collect::<Result<_>>()?;
        if values.len() != 6 {
            return Err(bad(format!(
                "expected 6 numbers (x y z dx dy dz), found {}",
                values.len()
            )));
        }
        if values.iter().any(|v| !v.is_finite()) {
            return Err(bad("a value is not finite".into()));
        }
        let direction = DVec3::new(values[3], values[4], values[5]);
        if direction.length() == 0.0 {
            return Err(bad("the direction is zero".into()));
        }
        sensors.push(Sensor {
            position: DVec3::new(values[0], values[1], values[2]),
            direction: direction.normalize(),
        });
    }
    Ok(sensors)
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
            rays += elements_seen(sensor, mesh, vis, rays_per_sensor, seed ^ key, |j| {
                sum += reflected[j];
            });
            let e_indirect = sum * (std::f64::consts::PI / rays_per_sensor.max(1) as f64);
            let direct_lux = crate::math::luminance(e_direct);
            let indirect_lux = crate::math::luminance(e_indirect);
            (
                Reading {
                    illuminance_lux: direct_lux + indirect_lux,
                    direct_lux,
                    indirect_lux,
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
            let front = &mesh.faces[mesh.face_of_triangle[hit.triangle as usize][0] as usize];
            let face = mesh.face_hit(hit.triangle, d.dot(front.normal));
            if face != NONE {
                seen(mesh.element_at_hit(face, hit.u, hit.v) as usize);
            }
        }
    }
    rays as u64
}

/// CSV of the readings, one line per sensor in input order, `illuminance_lux` first. With a
/// sky, a last column gives the daylight factor: illuminance over the unobstructed horizontal
/// illuminance `horizontal_lux`, in percent.
pub fn to_csv(sensors: &[Sensor], readings: &[Reading], horizontal_lux: Option<f64>) -> String {
    let mut out = String::from("illuminance_lux,direct_lux,indirect_lux,x,y,z,dx,dy,dz");
    if horizontal_lux.is_some() {
        out.push_str(",daylight_factor_percent");
    }
    out.push('\n');
    for (s, r) in sensors.iter().zip(readings) {
        out.push_str(&format!(
            "{:.6},{:.6},{:.6},{},{},{},{},{},{}",
            r.illuminance_lux,
            r.direct_lux,
            r.indirect_lux,
            s.position.x,
            s.position.y,
            s.position.z,
            s.direction.x,
            s.direction.y,
            s.direction.z
        ));
        if let Some(e) = horizontal_lux {
            out.push_str(&format!(",{:.4}", 100.0 * r.illuminance_lux / e));
        }
        out.push('\n');
    }
    out
}
