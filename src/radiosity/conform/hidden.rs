//! Sides no light reaches: covered by a coplanar surface on top, or seeing only the backs of
//! one-sided surfaces at each of their 7 sample points.

use super::contact::Cover;
use super::frame::Frame;
use crate::math::{cosine_direction, hash_offset, r2_point, DVec3};
use crate::radiosity::visibility::Visibility;
use crate::scene::{Scene, Triangle};
use rayon::prelude::*;

/// Which sides of `piece` (of the receiver of `frame`) lie under a cover: its centroid inside
/// the cover's triangle, by more than `tol`; and whether a cover in its plane is among them.
pub(super) fn covered_sides(
    frame: &Frame,
    piece: &Triangle,
    covers: &[Cover],
    tol: f64,
) -> ([bool; 2], bool) {
    let (mut sides, mut coincident) = ([false; 2], false);
    let [a, b, c] = piece.positions;
    let centre = frame.local((a + b + c) / 3.0);
    for cover in covers {
        let [p, q, r] = cover.corners;
        let inside = [(p, q), (q, r), (r, p)].iter().all(|&(u, v)| {
            let edge = v - u;
            let d = (centre - u).perp_dot(edge) / edge.length().max(f64::MIN_POSITIVE);
            d.abs() > tol && d.signum() == (r - p).perp_dot(q - p).signum()
        });
        if inside {
            sides[0] |= cover.sides[0];
            sides[1] |= cover.sides[1];
            coincident |= cover.coincident && (cover.sides[0] || cover.sides[1]);
        }
    }
    (sides, coincident)
}

/// Per triangle, its front and back side: hidden from all light (see the module's
/// documentation). A back side counts only for double-sided materials.
pub fn hidden_sides(
    scene: &Scene,
    vis: &Visibility,
    covered: &[[bool; 2]],
    seed: u64,
) -> Vec<[bool; 2]> {
    let normals: Vec<DVec3> = scene
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.positions;
            (b - a).cross(c - a).normalize_or_zero()
        })
        .collect();
    // A ray meets a lit side: double-sided, or against the front normal.
    let lit = |t: u32, d: DVec3| {
        scene.material_of(t as usize).double_sided || d.dot(normals[t as usize]) < 0.0
    };
    (0..scene.triangles.len())
        .into_par_iter()
        .map(|i| {
            let double = scene.material_of(i).double_sided;
            let n = normals[i];
            let mut sides = [false; 2];
            for (side, normal) in [(0, n), (1, -n)] {
                if side == 1 && !double {
                    continue;
                }
                if normal == DVec3::ZERO {
                    continue;
                }
                if covered.get(i).is_some_and(|c| c[side]) {
                    sides[side] = true;
                    continue;
                }
                let key =
                    seed ^ ((i as u64) << 1 | side as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                sides[side] = seven_points(&scene.triangles[i].positions)
                    .iter()
                    .all(|&p| point_hidden(vis, p, normal, key, &lit));
            }
            sides
        })
        .collect()
}

/// The 7 sample points of a triangle (`math::seven_points`), pulled a hundredth of the way
/// toward the centroid so that none lies on an edge.
pub(super) fn seven_points(p: &[DVec3; 3]) -> [DVec3; 7] {
    let c = (p[0] + p[1] + p[2]) / 3.0;
    crate::math::seven_points(p).map(|q| q + (c - q) * 0.01)
}

/// Whether no light reaches point `p` facing `n`: at least 15 of 16 cosine rays meet unlit
/// sides. (Covers are found exactly, by geometry, in `conform`: a ray dropped onto the point
/// could meet either of two coplanar layers.)
pub(super) fn point_hidden(
    vis: &Visibility,
    p: DVec3,
    n: DVec3,
    key: u64,
    lit: &(dyn Fn(u32, DVec3) -> bool + Sync),
) -> bool {
    const RAYS: u32 = 16;
    let origin = vis.offset(p, n);
    let rotation = hash_offset(key);
    let mut unlit = 0;
    for k in 0..RAYS {
        let (a, b) = r2_point(k, rotation);
        let d = cosine_direction(n, a, b);
        match vis.intersect(origin, d) {
            Some(hit) if !lit(hit.triangle, d) => unlit += 1,
            _ => {}
        }
        if k + 1 - unlit > 1 {
            return false;
        }
    }
    unlit >= RAYS - 1
}
