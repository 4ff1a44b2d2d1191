//! One sensor's reading: exact direct light at the point, and a cosine-distributed gather of
//! the elements' reflected light over its hemisphere (with the final gather's correction near
//! the sensor).

use crate::math::{cosine_direction, hash_offset, r2_point, DVec3, Rgb};
use crate::radiosity::direct::DirectLight;
use crate::radiosity::mesh::{Mesh, NONE};
use crate::radiosity::visibility::Visibility;
use std::f64::consts::PI;

/// A sensor: a point and the unit direction its receiving surface faces.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sensor {
    /// Where the sensor is, metres.
    pub position: DVec3,
    /// The way it faces (unit): it reads the illuminance on a plane of this normal.
    pub direction: DVec3,
}

/// Illuminance at one sensor, lux.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Reading {
    /// Illuminance, lux: the direct and the inter-reflected parts.
    pub illuminance_lux: f64,
    /// From the light sources, sky and sun directly, lux.
    pub direct_lux: f64,
    /// Inter-reflected, lux.
    pub indirect_lux: f64,
    /// Standard error of `indirect_lux` from the spread of the gather rays' values, lux.
    #[serde(skip)]
    pub indirect_standard_error_lux: f64,
    /// How near the surroundings are: the harmonic mean of the gather rays' distances, or the
    /// least reach of the records a shared value came from (`reuse`), metres. Ward,
    /// Rubinstein and Clear 1988: the inter-reflected light may change by its own size over
    /// this distance.
    #[serde(skip)]
    pub harmonic_distance_m: f64,
}

/// The final gather's data: direct light at hit points and what the elements' means hold.
#[derive(Clone, Copy)]
pub struct FinalGather<'a> {
    /// Direct light at the hit points (the bake's, with its ray budget).
    pub direct: &'a DirectLight,
    /// Each element's mean direct illuminance, the part of `reflected` the point value replaces,
    /// lux per channel.
    pub direct_average: &'a [Rgb],
    /// Each element's mean inter-reflected illuminance, lux per channel.
    pub indirect_average: &'a [Rgb],
    /// Gather rays from a hit point for its own inter-reflected light.
    pub rays: u32,
    /// Hits nearer than this many times the square root of the hit element's area are
    /// evaluated at the point.
    pub near: f64,
    /// One gather ray in `share` evaluates the correction.
    pub share: u32,
    /// Faces whose light is not their own direct light (glazing): element means stand.
    pub skip_face: &'a [bool],
}

/// What a reading gathers from: the mesh, the scene's rays, direct light at the sensors, the
/// solution, and optionally the final gather.
#[derive(Clone, Copy)]
pub struct Lighting<'a> {
    /// The mesh the solution is over.
    pub mesh: &'a Mesh,
    /// The Embree scene.
    pub visibility: &'a Visibility,
    /// The sources, with the sensors' shadow rays.
    pub direct: &'a DirectLight,
    /// Reflected radiance per element, cd/m2 per channel.
    pub reflected: &'a [Rgb],
    /// The final gather near each reading, when on.
    pub final_gather: Option<FinalGather<'a>>,
    /// Mixed into every point's seed key (`sensor_key`): readings made for different ends
    /// (the sensors: 0; the baked vertices, `radiosity::display`) draw different random
    /// numbers at the same index.
    pub key: u64,
}

/// Illuminance in lux from the light sources (lamps, the sun, emissive surfaces) at sensor `s`,
/// with shadows, and the rays it cast; keyed by the sensor's index, so that it is the same
/// whichever rank computes it.
pub(super) fn sources_at(s: usize, sensor: &Sensor, lighting: &Lighting) -> (f64, u64) {
    let (sources, rays) = lighting.direct.source_sample(
        lighting.visibility,
        sensor.position,
        sensor.direction,
        sensor_key(s) ^ lighting.key,
        None,
    );
    (crate::math::luminance(sources.occluded), rays)
}

/// `gather_with` without sharing: every sensor its own direct light and gather, so that
/// under MPI the ranks split the sensors (`cluster::map_rows`; each sensor is keyed by its
/// index, so the readings are one process's).
pub(super) fn gather_each(
    sensors: &[Sensor],
    lighting: &Lighting,
    rays_per_sensor: u32,
    seed: u64,
) -> Readings {
    const WIDTH: usize = 6;
    let (rows, rays) = crate::cluster::map_rows(sensors.len(), WIDTH, |s, row: &mut [f64]| {
        let sensor = &sensors[s];
        let (sources_lux, direct_rays) = sources_at(s, sensor, lighting);
        let (g, gather_rays) = hemisphere(s, sensor, lighting, rays_per_sensor, seed);
        row.copy_from_slice(&[
            sources_lux,
            g.indirect_lux,
            g.standard_error_lux,
            g.sky_lux,
            g.sky_standard_error_lux,
            g.harmonic_distance_m,
        ]);
        direct_rays + gather_rays
    });
    let values = rows
        .chunks_exact(WIDTH)
        .map(|r| {
            let direct_lux = r[0] + r[3];
            Reading {
                illuminance_lux: direct_lux + r[1],
                direct_lux,
                indirect_lux: r[1],
                indirect_standard_error_lux: r[2],
                harmonic_distance_m: r[5],
            }
        })
        .collect();
    Readings {
        values,
        rays,
        gathered: sensors.len(),
    }
}

/// What a sensor shares: its inter-reflected light and the sky's (both gathered over its
/// hemisphere, smooth away from surfaces); its light from sources stays its own.
#[derive(Debug, Clone, Copy)]
pub struct Gathered {
    /// Inter-reflected illuminance, lux.
    pub indirect_lux: f64,
    /// Its standard error from the spread of the rays' values, lux.
    pub standard_error_lux: f64,
    /// Sky and ground light through openings, lux (0 without a sky).
    pub sky_lux: f64,
    /// Its standard error, lux.
    pub sky_standard_error_lux: f64,
    /// Harmonic mean of the gather rays' distances (misses infinitely far), metres.
    pub harmonic_distance_m: f64,
}

/// The readings of a set of sensors.
pub struct Readings {
    /// One per sensor, in order.
    pub values: Vec<Reading>,
    /// Rays cast.
    pub rays: u64,
    /// Sensors that cast their own gather (the others shared nearby sensors').
    pub gathered: usize,
}

/// The seed key of sensor `s`, for its direct light and its gather: keyed by the sensor's index,
/// so that a reading does not depend on which thread or MPI rank takes it.
pub fn sensor_key(s: usize) -> u64 {
    0x5E45_0000_0000_0000 ^ s as u64
}

/// Sensor `s`'s inter-reflected illuminance from its own gather rays and its sky light, and
/// the rays cast.
pub(super) fn hemisphere(
    s: usize,
    sensor: &Sensor,
    lighting: &Lighting,
    rays_per_sensor: u32,
    seed: u64,
) -> (Gathered, u64) {
    let (mesh, vis, reflected) = (lighting.mesh, lighting.visibility, lighting.reflected);
    let key = sensor_key(s) ^ lighting.key;
    let mut sum = Rgb::ZERO;
    let mut squares = 0.0;
    let mut inverse_distances = 0.0;
    let mut hit_rays = 0u64;
    let origin = vis.offset(sensor.position, sensor.direction);
    let mut rays = seen_from(
        (s, sensor),
        mesh,
        vis,
        rays_per_sensor,
        seed ^ lighting.key,
        |seen| {
            let j = seen.element;
            let mut l = reflected[j];
            if let Some(fg) = &lighting.final_gather {
                if let Some((correction, r)) = point_correction(fg, lighting, origin, &seen, key) {
                    l += correction;
                    hit_rays += r;
                }
            }
            sum += l;
            squares += crate::math::luminance(l).powi(2);
            inverse_distances += 1.0 / seen.distance.max(f64::MIN_POSITIVE);
        },
    );
    rays += hit_rays;
    let (sky, sky_rays) = lighting
        .direct
        .sky_sample(vis, sensor.position, sensor.direction, key);
    rays += sky_rays;
    let n = rays_per_sensor.max(1) as f64;
    let indirect_lux = crate::math::luminance(sum * (PI / n));
    // E = pi mean(L) over the rays (misses count 0): its standard error.
    let mean = indirect_lux / PI;
    let variance = (squares / n - mean * mean).max(0.0);
    (
        Gathered {
            indirect_lux,
            standard_error_lux: PI * (variance / n).sqrt(),
            sky_lux: crate::math::luminance(sky.sky),
            sky_standard_error_lux: sky.sky_variance.sqrt(),
            // Ward, Rubinstein and Clear 1988: the harmonic mean of the rays' distances
            // (misses are infinitely far) sets how far the value may be reused.
            harmonic_distance_m: n / inverse_distances,
        },
        rays,
    )
}

/// The final gather's correction to an element's mean radiance at a hit point, weighted by
/// `share`, and the rays it cast; `None` where the mean stands (a far hit, a ray not chosen, a
/// glazing face).
fn point_correction(
    fg: &FinalGather,
    lighting: &Lighting,
    origin: DVec3,
    seen: &Seen,
    key: u64,
) -> Option<(Rgb, u64)> {
    if !seen.ray.is_multiple_of(fg.share.max(1)) || fg.skip_face[seen.face as usize] {
        return None;
    }
    let (mesh, vis) = (lighting.mesh, lighting.visibility);
    let j = seen.element;
    let e = &mesh.elements[j];
    if seen.distance >= fg.near * e.area_m2.sqrt() {
        return None;
    }
    let y = origin + seen.direction * seen.distance;
    let key = key ^ (seen.ray as u64) << 20;
    let (direct, mut rays) = fg.direct.illuminance(vis, y, e.normal, key);
    // The second bounce at the point, from the elements' means: what the point sees, not
    // what its element sees on average (a wall element reaching out of a gap behind a
    // cupboard sees the lit room; the wall in the gap does not).
    let at_y = Sensor {
        position: y,
        direction: e.normal,
    };
    let mut sum = Rgb::ZERO;
    rays += elements_seen(&at_y, mesh, vis, fg.rays, key ^ 0xF6, |s| {
        sum += lighting.reflected[s.element];
    });
    let indirect = sum * (PI / fg.rays.max(1) as f64);
    // Weighted by `share`, one term can be negative; their sum over the rays estimates
    // rho/pi (E(y) - E_j) without bias.
    let delta = (direct + indirect - fg.direct_average[j] - fg.indirect_average[j])
        * (fg.share.max(1) as f64 / PI);
    Some((e.reflectance * delta, rays))
}

/// A gather ray's first hit on a face that takes part.
pub struct Seen {
    /// Index of the ray in the sensor's sequence.
    pub ray: u32,
    /// The ray's direction (unit).
    pub direction: DVec3,
    /// Distance to its hit, metres.
    pub distance: f64,
    /// The face it hit.
    pub face: u32,
    /// The element it hit.
    pub element: usize,
}

/// `elements_seen` from sensor number `s` at `sensor` (`at = (s, sensor)`), seeded
/// `seed ^ sensor_key(s)`: the one hemisphere sampling of the sensors, the viewer's points and
/// the annual coefficients (which pass their own `seed`, so that their rays are not the
/// sensors').
pub fn seen_from(
    at: (usize, &Sensor),
    mesh: &Mesh,
    vis: &Visibility,
    rays: u32,
    seed: u64,
    seen: impl FnMut(Seen),
) -> u64 {
    let (s, sensor) = at;
    elements_seen(sensor, mesh, vis, rays, seed ^ sensor_key(s), seen)
}

/// Cast `rays` cosine-distributed rays from `sensor` and call `seen(hit)` for the element each
/// one hits first (none for rays that leave the scene or meet a back face): the mean of a
/// quantity over the calls, times pi, is the illuminance it stands for. Returns the rays cast.
pub(super) fn elements_seen(
    sensor: &Sensor,
    mesh: &Mesh,
    vis: &Visibility,
    rays: u32,
    seed: u64,
    mut seen: impl FnMut(Seen),
) -> u64 {
    let origin = vis.offset(sensor.position, sensor.direction);
    let rotation = hash_offset(seed);
    for k in 0..rays {
        let (a, b) = r2_point(k, rotation);
        let d = cosine_direction(sensor.direction, a, b);
        if let Some(hit) = vis.intersect(origin, d) {
            let face = mesh.face_seen(hit.triangle, d);
            if face != NONE {
                seen(Seen {
                    ray: k,
                    direction: d,
                    distance: hit.distance,
                    face,
                    element: mesh.element_at_hit(face, hit.u, hit.v) as usize,
                });
            }
        }
    }
    rays as u64
}
