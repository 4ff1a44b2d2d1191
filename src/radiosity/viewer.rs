//! The bake measures itself: what a viewer of the baked file sees against what is there.
//!
//! A viewer shows the per-vertex `_ILLUMINANCE` (and the display colour made from it)
//! interpolated linearly across each baked triangle. At `points` seeded random points, spread
//! over the baked surfaces by area, that interpolated value is compared with Lambert's own exact
//! reading at the same point and facing (`sensors::gather`: exact direct light plus the
//! inter-reflected light gathered by the sensors' rays). Points no viewer can see, where most
//! rays from the surface meet the backs of one-sided surfaces (the floor under a closed box),
//! are left out and counted.
//!
//! The error of a point is `|baked - exact| / max(exact, 1% of the mean exact reading)`: relative,
//! with a floor so that deep shadow, where a few lux either way is invisible, does not dominate.
//! The exact reading has Monte Carlo noise of its own (the sensors' ray count); the report gives
//! its mean relative standard error beside the error, so that a small error can be read against
//! it.

use crate::math::{cosine_direction, hash_offset, r2_point, triangle_sample, DVec3};
use crate::radiosity::bake::Baked;
use crate::radiosity::mesh::NONE;
use crate::radiosity::sensors::{self, Sensor};

/// How the baked illuminance a viewer interpolates compares with exact point readings, as
/// relative errors (see the module's documentation).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ViewerError {
    /// Points compared.
    pub points: usize,
    /// Points left out because no viewer sees them (most rays from them meet back faces).
    pub hidden_points: usize,
    /// RMS of the relative differences.
    pub rms: f64,
    /// Their 95th percentile.
    pub p95: f64,
    /// Their largest.
    pub max: f64,
    /// Below this the error is taken relative to it, lux (1% of the mean exact reading).
    pub floor_lux: f64,
    /// Mean relative standard error of the exact readings (their gathered part, from the
    /// spread of the rays' values): the measurement's own noise.
    pub reading_noise: f64,
    /// Where the largest error is, and the two values there (lux).
    pub worst_position_m: [f64; 3],
    /// The baked illuminance there, lux.
    pub worst_baked_lux: f64,
    /// The exact reading there, lux.
    pub worst_exact_lux: f64,
}

/// What the measurement needs of the bake.
pub struct Solved<'a> {
    /// What exact readings gather from (direct light with the sensors' ray budget).
    pub lighting: sensors::Lighting<'a>,
    /// The baked vertices.
    pub baked: &'a Baked,
    /// Gather rays per point (the sensors').
    pub rays: u32,
    /// Seed of the points.
    pub seed: u64,
}

/// A point on a baked triangle: the sensor there and the baked illuminance interpolated at it.
struct Sample {
    sensor: Sensor,
    baked_lux: f64,
}

/// One compared point.
#[derive(Debug, Clone, Copy)]
pub struct PointError {
    /// The point, facing out of its surface.
    pub sensor: Sensor,
    /// What a viewer interpolates there, lux.
    pub baked_lux: f64,
    /// Lambert's exact reading there, lux, and its standard error.
    pub exact_lux: f64,
    /// The exact reading's standard error, lux.
    pub exact_standard_error_lux: f64,
}

/// Measure the viewer error of `solved.baked` at `points` points; the measurement and the rays
/// it cast.
pub fn measure(solved: &Solved, points: u32) -> (ViewerError, u64) {
    let (compared, hidden, rays) = compare(solved, points);
    (summarise(&compared, hidden), rays)
}

/// The compared points (the visible ones of `points`), how many were hidden, and the rays cast.
pub fn compare(solved: &Solved, points: u32) -> (Vec<PointError>, usize, u64) {
    let samples = sample_points(solved.baked, points, solved.seed);
    // Split over MPI ranks by point (each keyed by its index), as the readings below are.
    let (probes, mut rays) = crate::cluster::map_rows(samples.len(), 1, |k, seen: &mut [u32]| {
        let (v, rays) = visible(solved, &samples[k].sensor, k as u64);
        seen[0] = u32::from(v);
        rays
    });
    let seen: Vec<&Sample> = samples
        .iter()
        .zip(&probes)
        .filter(|(_, &p)| p == 1)
        .map(|(s, _)| s)
        .collect();
    let sensors: Vec<Sensor> = seen.iter().map(|s| s.sensor).collect();
    // Exact readings: each point its own gather, none shared.
    let readings = sensors::gather_with(
        &sensors,
        &solved.lighting,
        solved.rays,
        solved.seed ^ 0x7E3,
        0.0,
    );
    rays += readings.rays;
    let compared = seen
        .iter()
        .zip(&readings.values)
        .map(|(s, r)| PointError {
            sensor: s.sensor,
            baked_lux: s.baked_lux,
            exact_lux: r.illuminance_lux,
            exact_standard_error_lux: r.indirect_standard_error_lux,
        })
        .collect();
    (compared, samples.len() - seen.len(), rays)
}

/// The statistics of compared points (see the module's documentation).
pub fn summarise(compared: &[PointError], hidden: usize) -> ViewerError {
    let n = compared.len();
    let mut report = ViewerError {
        points: n,
        hidden_points: hidden,
        ..Default::default()
    };
    if n == 0 {
        return report;
    }
    let mean = compared.iter().map(|p| p.exact_lux).sum::<f64>() / n as f64;
    report.floor_lux = 0.01 * mean;
    let scale = |p: &PointError| p.exact_lux.max(report.floor_lux).max(1e-30);
    let mut errors: Vec<(f64, usize)> = compared
        .iter()
        .enumerate()
        .map(|(k, p)| ((p.baked_lux - p.exact_lux).abs() / scale(p), k))
        .collect();
    report.rms = (errors.iter().map(|e| e.0 * e.0).sum::<f64>() / n as f64).sqrt();
    errors.sort_by(|a, b| a.0.total_cmp(&b.0));
    report.p95 = errors[((0.95 * n as f64).ceil() as usize).clamp(1, n) - 1].0;
    let (max, worst) = errors[n - 1];
    report.max = max;
    report.worst_position_m = compared[worst].sensor.position.to_array();
    report.worst_baked_lux = compared[worst].baked_lux;
    report.worst_exact_lux = compared[worst].exact_lux;
    report.reading_noise = compared
        .iter()
        .map(|p| p.exact_standard_error_lux / scale(p))
        .sum::<f64>()
        / n as f64;
    report
}

/// `points` points spread over the baked triangles by area (seeded), with the interpolated
/// baked illuminance at each and the sensor facing the triangle's front.
fn sample_points(baked: &Baked, points: u32, seed: u64) -> Vec<Sample> {
    // Every baked triangle with its cumulative area.
    let mut triangles: Vec<(usize, usize, f64)> = Vec::new();
    let mut total = 0.0;
    for (g, group) in baked.groups.iter().enumerate() {
        for t in 0..group.indices.len() / 3 {
            let p = corners(group, t);
            total += crate::math::triangle_area(p[0], p[1], p[2]);
            triangles.push((g, t, total));
        }
    }
    if triangles.is_empty() || total <= 0.0 {
        return Vec::new();
    }
    (0..points)
        .filter_map(|k| {
            let (a, _) = hash_offset(seed ^ 0x5EE_0000 ^ (k as u64).wrapping_mul(0x9E37_79B9));
            let pick = a * total;
            let i = triangles
                .partition_point(|&(_, _, c)| c < pick)
                .min(triangles.len() - 1);
            let (g, t, _) = triangles[i];
            let group = &baked.groups[g];
            let p = corners(group, t);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            if n == DVec3::ZERO {
                return None;
            }
            let (h1, h2) = hash_offset(seed ^ 0xBA4 ^ (k as u64).wrapping_mul(0x2545_F491));
            let (u, v) = triangle_sample(h1, h2);
            let e = [0, 1, 2].map(|c| group.illuminance[group.indices[3 * t + c] as usize] as f64);
            Some(Sample {
                sensor: Sensor {
                    position: p[0] * (1.0 - u - v) + p[1] * u + p[2] * v,
                    direction: n,
                },
                baked_lux: e[0] * (1.0 - u - v) + e[1] * u + e[2] * v,
            })
        })
        .collect()
}

fn corners(group: &crate::radiosity::bake::BakedGroup, t: usize) -> [DVec3; 3] {
    [0, 1, 2]
        .map(|c| DVec3::from(group.positions[group.indices[3 * t + c] as usize].map(|x| x as f64)))
}

/// Whether a viewer can see the point: fewer than half of 32 cosine rays from it meet the back
/// of a one-sided surface. Returns the verdict and the rays cast.
fn visible(solved: &Solved, sensor: &Sensor, key: u64) -> (bool, u64) {
    const PROBES: u32 = 32;
    let (mesh, vis) = (solved.lighting.mesh, solved.lighting.visibility);
    let origin = vis.offset(sensor.position, sensor.direction);
    let rotation = hash_offset(solved.seed ^ 0xB0B ^ key);
    let mut backs = 0;
    for k in 0..PROBES {
        let (a, b) = r2_point(k, rotation);
        let d = cosine_direction(sensor.direction, a, b);
        if let Some(hit) = vis.intersect(origin, d) {
            if mesh.face_seen(hit.triangle, d) == NONE {
                backs += 1;
            }
        }
    }
    (2 * backs < PROBES, PROBES as u64)
}
