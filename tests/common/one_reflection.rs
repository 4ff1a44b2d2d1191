//! CIE 171:2006 5.6 and 5.7 in form: one diffuse reflection, without and with an internal
//! obstruction.
//!
//! The published geometry and tables of CIE 171 5.6 / 5.7 are not at hand here (and the
//! printed Table 19 of 5.7 is known to be wrong), so these cases keep the physics of those
//! tests in a room of our own: the 5.3 room (black 4 x 4 x 3 m, 1 x 1 m source of 1000 cd/m2
//! in the middle of the ceiling) with a grey floor (rho 0.5), so that every point receives the
//! source directly plus exactly one diffuse reflection from the floor; 5.7 adds a black
//! free-standing screen (x = 2.8 m, 2 m tall, z from 1 to 3 m) that shades the floor and a wall
//! and hides parts of the floor from walls and ceiling. The reference is computed here:
//!   direct, exact: E = pi L F(x -> visible part of the source), where the part the screen
//!   hides is the source clipped by the planes through x and the screen's edges (central
//!   projection keeps polygons convex), so F_visible = F(source) - F(hidden polygon) by the
//!   contour integral;
//!   reflected: E = int_floor (rho E_floor / pi) V cos th_x cos th_floor / r^2 dA by the
//!   midpoint rule with an exact segment-rectangle visibility test, converged by comparing an
//!   n = 200 and an n = 400 grid.

use super::{contour_factor, material, Builder};
use lambert::math::DVec3;
use std::f64::consts::PI;

pub const FLOOR_RHO: f64 = 0.5;
pub const SOURCE_L: f64 = 1000.0;

/// The source in the ceiling plane, counter-clockwise seen from below.
pub fn source_square() -> [DVec3; 4] {
    [
        DVec3::new(1.5, 3.0, 1.5),
        DVec3::new(2.5, 3.0, 1.5),
        DVec3::new(2.5, 3.0, 2.5),
        DVec3::new(1.5, 3.0, 2.5),
    ]
}

/// The 5.7 screen: the rectangle x = 2.8, 0 <= y <= 2, 1 <= z <= 3.
pub fn screen() -> [DVec3; 4] {
    [
        DVec3::new(2.8, 0.0, 1.0),
        DVec3::new(2.8, 2.0, 1.0),
        DVec3::new(2.8, 2.0, 3.0),
        DVec3::new(2.8, 0.0, 3.0),
    ]
}

pub fn one_reflection_room(with_screen: bool) -> lambert::scene::Scene {
    let mut b = Builder::default();
    let black = b.material(material("black", 0.0, 0.0, false));
    let grey = b.material(material("floor", FLOOR_RHO, 0.0, false));
    let lamp = b.material(material("source", 0.0, SOURCE_L, false));
    b.closed_box(
        DVec3::ZERO,
        DVec3::new(4.0, 3.0, 4.0),
        [grey, black, black, black, black, black],
    );
    let s = source_square().map(|p| p - DVec3::new(0.0, 1e-6, 0.0));
    b.quad(s[0], s[1], s[2], s[3], lamp);
    if with_screen {
        let screen_black = b.material(material("screen", 0.0, 0.0, true));
        let q = screen();
        b.quad(q[0], q[1], q[2], q[3], screen_black);
    }
    b.build()
}

/// Sutherland-Hodgman: the part of the convex polygon `poly` where (p - o) . n >= 0.
pub fn clip(poly: &[DVec3], o: DVec3, n: DVec3) -> Vec<DVec3> {
    let mut out = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (da, db) = ((a - o).dot(n), (b - o).dot(n));
        if da >= 0.0 {
            out.push(a);
        }
        if (da >= 0.0) != (db >= 0.0) {
            out.push(a + (b - a) * (da / (da - db)));
        }
    }
    out
}

/// The part of the source that the convex planar `occluder` hides from `x`: source points s
/// with s - x inside the cone from x over the occluder and s beyond the occluder's plane.
pub fn hidden_part(x: DVec3, source: &[DVec3], occluder: &[DVec3; 4]) -> Vec<DVec3> {
    let centre = occluder.iter().copied().sum::<DVec3>() / 4.0;
    let plane_n = (occluder[1] - occluder[0]).cross(occluder[2] - occluder[0]);
    let side = (x - centre).dot(plane_n);
    if side.abs() < 1e-12 {
        return Vec::new();
    }
    // Beyond the plane: the side away from x.
    let mut poly = clip(source, centre, -plane_n * side.signum());
    for k in 0..4 {
        if poly.len() < 3 {
            return Vec::new();
        }
        let (a, b) = (occluder[k], occluder[(k + 1) % 4]);
        let mut n = (a - x).cross(b - x);
        if n.dot(centre - x) < 0.0 {
            n = -n;
        }
        poly = clip(&poly, x, n);
    }
    if poly.len() < 3 {
        Vec::new()
    } else {
        poly
    }
}

/// Exact direct illuminance at `x` (normal `n`) from the source, less what the occluders hide
/// (their hidden parts must not overlap: one screen here).
pub fn direct_reference(x: DVec3, n: DVec3, occluders: &[[DVec3; 4]]) -> f64 {
    let source = source_square();
    let mut f = contour_factor(x, n, &source);
    for o in occluders {
        let hidden = hidden_part(x, &source, o);
        if !hidden.is_empty() {
            f -= contour_factor(x, n, &hidden);
        }
    }
    PI * SOURCE_L * f
}

/// Whether the open segment a-b crosses the rectangle `r` (corners in order).
pub fn segment_hits(a: DVec3, b: DVec3, r: &[DVec3; 4]) -> bool {
    let n = (r[1] - r[0]).cross(r[3] - r[0]);
    let (da, db) = ((a - r[0]).dot(n), (b - r[0]).dot(n));
    if da * db >= 0.0 {
        return false;
    }
    let p = a + (b - a) * (da / (da - db));
    let (u, v) = (r[1] - r[0], r[3] - r[0]);
    let (s, t) = (
        (p - r[0]).dot(u) / u.length_squared(),
        (p - r[0]).dot(v) / v.length_squared(),
    );
    (0.0..=1.0).contains(&s) && (0.0..=1.0).contains(&t)
}

/// Reference illuminance at each point, (direct, one reflection from the floor), on an n x n
/// midpoint grid over the floor.
pub fn one_reflection_reference(
    points: &[(DVec3, DVec3)],
    occluders: &[[DVec3; 4]],
    n: usize,
) -> Vec<(f64, f64)> {
    let h = 4.0 / n as f64;
    let floor: Vec<(DVec3, f64)> = (0..n * n)
        .map(|k| {
            let y = DVec3::new(
                (k % n) as f64 * h + h / 2.0,
                0.0,
                (k / n) as f64 * h + h / 2.0,
            );
            (y, FLOOR_RHO * direct_reference(y, DVec3::Y, occluders) / PI)
        })
        .collect();
    points
        .iter()
        .map(|&(x, nx)| {
            let mut reflected = 0.0;
            if nx.y < 0.999 {
                for &(y, lum) in &floor {
                    let d = y - x;
                    let r2 = d.length_squared();
                    let (cx, cy) = (nx.dot(d), -d.y);
                    if cx <= 0.0 || cy <= 0.0 || occluders.iter().any(|o| segment_hits(x, y, o)) {
                        continue;
                    }
                    reflected += lum * cx * cy / (r2 * r2) * h * h;
                }
            }
            (direct_reference(x, nx, occluders), reflected)
        })
        .collect()
}

pub fn one_reflection_points() -> Vec<(DVec3, DVec3)> {
    let p = DVec3::new;
    vec![
        // Floor: direct light only (nothing else reflects), in the open, under the source,
        // in the screen's umbra and penumbra, beside the screen.
        (p(1.0, 0.0, 2.0), DVec3::Y),
        (p(2.0, 0.0, 2.0), DVec3::Y),
        (p(3.3, 0.0, 2.0), DVec3::Y),
        (p(3.8, 0.0, 2.0), DVec3::Y),
        (p(3.5, 0.0, 0.5), DVec3::Y),
        // Walls: direct plus the floor's reflection.
        (p(4.0, 0.5, 2.0), -DVec3::X),
        (p(4.0, 1.5, 2.0), -DVec3::X),
        (p(4.0, 2.5, 1.0), -DVec3::X),
        (p(0.0, 0.5, 2.0), DVec3::X),
        (p(0.0, 1.5, 3.5), DVec3::X),
        (p(3.5, 1.0, 0.0), DVec3::Z),
        (p(1.0, 2.0, 0.0), DVec3::Z),
        // Ceiling: the floor's reflection only.
        (p(0.5, 3.0, 0.5), -DVec3::Y),
        (p(3.5, 3.0, 2.0), -DVec3::Y),
        (p(3.5, 3.0, 3.5), -DVec3::Y),
    ]
}
