//! The length each surface is meshed against: the extent of what it sees.
//!
//! Element sizes, the contact tolerance and the smallest element were shares of the scene's
//! bounding-box diagonal. That made a room in a building coarser than the same room alone
//! (issue 12: one, two and four closed copies of the Radiance office side by side gave 125k,
//! 100k and 79k elements per room), and one stray vertex far away (common in CAD exports)
//! coarsened the whole mesh (issue 13: the simple room fell from 1,276 elements to 22).
//!
//! What sets the error of a form factor, and so the element size a surface needs, is the size
//! of an element against its distance to what it exchanges light with (the point-source error
//! of `F_ij` grows as `(r / d)^2`: Baum, Rushmeier and Winget 1989). So each lit side of a
//! triangle is given the diagonal of the box around what it sees: a few rays from points of
//! the side over its hemisphere, their hit points and the triangle's own corners. A floor sees
//! its room, whatever stands in the next room or a kilometre away.
//!
//! Two guards keep the measure robust:
//! - a side whose rays mostly leave the scene (a facade or a ground under the sky, the outside
//!   of a closed room) does not count in the typical scale below: what it sees is not a room.
//!   It is meshed against the box of what it does meet and its own corners, so a ground of one
//!   large triangle stays coarse and a stray triangle far away takes the typical scale;
//! - no side is given less than the scene's typical scale (the area-weighted median of the
//!   sides' scales, `MIN_SHARE`), so that a closed cavity (a drawer, the gap under a panel) or
//!   a piece of furniture is meshed as its room is, not as a room of its own size would be.
//!
//! In the Radiance office this is the old rule within 5% (typical scale 6.7 m, diagonal 7.0 m).
//! In the shared conference room, whose chairs and tables see less than the room, the typical
//! scale is 6.6 m against a 9.8 m diagonal: 34% more elements than the old rule at medium, 60%
//! more time, 42% more memory, for sensors of 1.81% against 2.34% RMS (docs/benchmarks.md).
//! What changes everywhere is that copies of the room, or a stray vertex, change nothing.

use crate::math::{
    barycentric_point, hash_offset, r2_point, tangent_frame, triangle_sample, DVec3,
};
use crate::radiosity::visibility::Visibility;
use crate::scene::Scene;
use rayon::prelude::*;

/// Rays per side. The box is set by the furthest hits, which a few dozen rays already find:
/// uniform (not cosine) directions, so that a quarter of them leave within 30 degrees of the
/// surface, where the far walls are.
pub const RAYS: u32 = 32;

/// A side with fewer hits than this share of its rays faces the open.
const OPEN_SHARE: f64 = 0.25;

/// No side's scale falls below this share of the typical scale. Measured on the Radiance
/// office (`--emissive-scale 179`, its 200 surface sensors against Mitsuba): letting sides that
/// see less (blinds, shelves, luminaire housings: most of its triangles) go down to a half of
/// it gave 10% more elements at draft and 34% more at medium (187k, 46 s against 139k, 33 s)
/// for sensors of 1.15% RMS against 1.19% and the same viewer error; a quarter, 50% more at
/// draft. So a cavity or a piece of furniture is meshed as its room is, and only sides that
/// see further than the typical one (a hall, the open) are meshed coarser.
pub const MIN_SHARE: f64 = 1.0;

/// Per triangle and side (front, back), the length it is meshed against, metres.
#[derive(Debug, Clone)]
pub struct Scales {
    /// Each triangle's front and back length, metres.
    pub sides: Vec<[f64; 2]>,
    /// What the measure found.
    pub stats: ScaleStats,
}

/// What the report says of the scales.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ScaleStats {
    /// The area-weighted median of the sides' scales: the scene's rooms, not its extent. The
    /// conforming split's tolerances are shares of it.
    pub typical_m: f64,
    /// The diagonal of the scene's bounds, outliers and all (no side's scale is larger).
    pub diagonal_m: f64,
    /// Sides that face the open (fewer than a quarter of their rays meet the scene); they do
    /// not count in the typical scale.
    pub open_sides: usize,
    /// Sides raised to `MIN_SHARE` of the typical scale.
    pub raised_sides: usize,
    /// Rays cast.
    pub rays: u64,
}

impl Scales {
    /// Every side at the scene's diagonal (no rays): the old rule, for callers without an
    /// Embree scene.
    pub fn uniform(scene: &Scene) -> Scales {
        let d = scene.diagonal();
        Scales {
            sides: vec![[d, d]; scene.triangles.len()],
            stats: ScaleStats {
                typical_m: d,
                diagonal_m: d,
                ..Default::default()
            },
        }
    }

    /// The scales of a scene derived from this one, triangle `t` lying inside triangle
    /// `origin[t]` of this one and facing the same way (the conforming split's pieces).
    pub fn inherited(&self, origin: &[u32]) -> Scales {
        Scales {
            sides: origin.iter().map(|&o| self.sides[o as usize]).collect(),
            ..self.clone()
        }
    }
}

/// Measure every side that can take part (the back only of double-sided materials).
// Long: one parallel pass over the sides whose rays, boxes and medians share each side's frame.
pub fn measure(scene: &Scene, vis: &Visibility, seed: u64) -> Scales {
    // What a side sees is capped by the whole extent, stray vertices and all: a triangle
    // stretched to a stray vertex a kilometre off sees that far, and is meshed at that scale.
    let diagonal = scene.extent().max(f64::MIN_POSITIVE);
    // Per side: (scale, open), `None` where the side cannot take part.
    let measured: Vec<[Option<(f64, bool)>; 2]> = scene
        .triangles
        .par_iter()
        .enumerate()
        .map(|(t, tri)| {
            let double = scene.materials[tri.material.0 as usize].double_sided;
            let p = tri.positions;
            let n = (p[1] - p[0]).cross(p[2] - p[0]);
            // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
            #[allow(clippy::neg_cmp_op_on_partial_ord)]
            if !(n.length() > 0.0) {
                return [None, None];
            }
            let n = n.normalize();
            let side = |s: usize, normal: DVec3| {
                let key = seed ^ ((t as u64) << 1 | s as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                Some(side_scale(vis, &p, normal, key, diagonal))
            };
            [side(0, n), if double { side(1, -n) } else { None }]
        })
        .collect();
    let areas: Vec<f64> = scene
        .triangles
        .iter()
        .map(|t| crate::math::triangle_area(t.positions[0], t.positions[1], t.positions[2]))
        .collect();
    let mut weighted: Vec<(f64, f64)> = measured
        .iter()
        .zip(&areas)
        .flat_map(|(m, &a)| m.iter().flatten().filter(|s| !s.1).map(move |s| (s.0, a)))
        .collect();
    let typical = weighted_median(&mut weighted).unwrap_or(diagonal);
    let floor = MIN_SHARE * typical;
    let (mut open_sides, mut raised_sides) = (0, 0);
    let sides = measured
        .iter()
        .map(|m| {
            m.map(|s| match s {
                None => typical,
                Some((scale, open)) => {
                    open_sides += open as usize;
                    if scale < floor {
                        raised_sides += 1;
                        floor
                    } else {
                        scale
                    }
                }
            })
        })
        .collect();
    let rays = measured.iter().flatten().flatten().count() as u64 * RAYS as u64;
    Scales {
        sides,
        stats: ScaleStats {
            typical_m: typical,
            diagonal_m: diagonal,
            open_sides,
            raised_sides,
            rays,
        },
    }
}

/// The diagonal of the box around a side's corners and what its rays meet, and whether it
/// faces the open.
fn side_scale(
    vis: &Visibility,
    p: &[DVec3; 3],
    normal: DVec3,
    key: u64,
    diagonal: f64,
) -> (f64, bool) {
    let (t, b) = tangent_frame(normal);
    let rotation = hash_offset(key);
    let (mut lo, mut hi) = (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]));
    let mut hits = 0u32;
    for k in 0..RAYS {
        let (a, c) = hash_offset(key.wrapping_add(k as u64 + 1));
        let (u, v) = triangle_sample(a, c);
        let origin = barycentric_point(p, u, v);
        // Uniform on the hemisphere: cos(theta) uniform in (0, 1].
        let (u1, u2) = r2_point(k, rotation);
        let cos = 1.0 - u1;
        let sin = (1.0 - cos * cos).max(0.0).sqrt();
        let phi = std::f64::consts::TAU * u2;
        let direction = t * (sin * phi.cos()) + b * (sin * phi.sin()) + normal * cos;
        if let Some(hit) = vis.intersect(vis.offset(origin, normal), direction) {
            let q = origin + direction * hit.distance;
            lo = lo.min(q);
            hi = hi.max(q);
            hits += 1;
        }
    }
    let open = (hits as f64) < OPEN_SHARE * RAYS as f64;
    ((hi - lo).length().min(diagonal), open)
}

/// The value below which half the weight lies; `None` without weight.
fn weighted_median(values: &mut [(f64, f64)]) -> Option<f64> {
    values.sort_unstable_by(|a, b| a.0.total_cmp(&b.0));
    let total: f64 = values.iter().map(|v| v.1).sum();
    // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
    if !(total > 0.0) {
        return None;
    }
    let mut acc = 0.0;
    for &(value, weight) in values.iter() {
        acc += weight;
        if acc >= 0.5 * total {
            return Some(value);
        }
    }
    values.last().map(|v| v.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_weighted_median_follows_the_weight() {
        let mut v = vec![(1.0, 1.0), (10.0, 5.0), (100.0, 1.0)];
        assert_eq!(weighted_median(&mut v), Some(10.0));
        let mut v = vec![(3.0, 1.0), (1.0, 0.1)];
        assert_eq!(weighted_median(&mut v), Some(3.0));
        assert_eq!(weighted_median(&mut []), None);
    }
}
