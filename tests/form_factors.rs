//! Configuration factors against closed forms from Howell's catalogue ("A Catalog of Radiation
//! Heat Transfer Configuration Factors", J. R. Howell, entries cited per test), both for the
//! analytic kernels and for the form-factor matrix the bake builds.

mod common;
use common::*;
use lambert::math::DVec3;
use lambert::pipeline::{run, BakeSettings, Quality, Silent};
use lambert::radiosity::kernel::{area_to_polygon, point_to_polygon};
use std::f64::consts::PI;

fn square_tris(corners: [DVec3; 4]) -> [[DVec3; 3]; 2] {
    [
        [corners[0], corners[1], corners[2]],
        [corners[0], corners[2], corners[3]],
    ]
}

/// F from a receiver polygon (as two triangles, area-weighted) to a source polygon.
fn polygon_to_polygon(
    receiver: [DVec3; 4],
    n: DVec3,
    source: &[DVec3],
    ns: DVec3,
    level: u32,
) -> f64 {
    let tris = square_tris(receiver);
    let areas: Vec<f64> = tris
        .iter()
        .map(|t| lambert::math::triangle_area(t[0], t[1], t[2]))
        .collect();
    let total: f64 = areas.iter().sum();
    tris.iter()
        .zip(&areas)
        .map(|(t, a)| a / total * area_to_polygon(t, n, source, ns, level))
        .sum()
}

/// Howell C-11: parallel, directly opposed rectangles a x b at distance c.
fn parallel_rectangles(a: f64, b: f64, c: f64) -> f64 {
    let (x, y) = (a / c, b / c);
    let (x1, y1) = ((1.0 + x * x).sqrt(), (1.0 + y * y).sqrt());
    2.0 / (PI * x * y)
        * ((((1.0 + x * x) * (1.0 + y * y)) / (1.0 + x * x + y * y))
            .sqrt()
            .ln()
            + x * y1 * (x / y1).atan()
            + y * x1 * (y / x1).atan()
            - x * x.atan()
            - y * y.atan())
}

#[test]
fn parallel_unit_squares_at_distance_one() {
    // Howell C-11 with a = b = c = 1: F = 0.199825.
    assert!(rel(parallel_rectangles(1.0, 1.0, 1.0), 0.199825) < 1e-5);
    let lower = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    let upper = [
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(0.0, 1.0, 1.0),
    ];
    let mut v = Validation::new(
        "Parallel opposed squares, 1 x 1 and 2 x 2 at 1 m (area_to_polygon)",
        "Howell C-11: 0.199825, 0.415253",
        "",
        0.01,
    );
    let f = v.time(|| polygon_to_polygon(lower, DVec3::Y, &upper, -DVec3::Y, 3));
    v.check("1 x 1", f, 0.199825);
    // 2 x 2 squares at distance 1: F = 0.415253.
    let big = |y: f64| {
        [
            DVec3::new(0.0, y, 0.0),
            DVec3::new(0.0, y, 2.0),
            DVec3::new(2.0, y, 2.0),
            DVec3::new(2.0, y, 0.0),
        ]
    };
    let mut top = big(1.0);
    top.reverse();
    let f = v.time(|| polygon_to_polygon(big(0.0), DVec3::Y, &top, -DVec3::Y, 3));
    v.check("2 x 2", f, 0.415253);
    v.finish();
}

#[test]
fn perpendicular_unit_squares_with_a_common_edge() {
    // Howell C-14 with h = w = l = 1: F = 0.200044.
    let floor = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.0),
    ];
    let wall = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(1.0, 0.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
    ];
    let mut v = Validation::new(
        "Perpendicular unit squares, common edge (area_to_polygon)",
        "Howell C-14: 0.200044",
        "",
        0.01,
    );
    let f = v.time(|| polygon_to_polygon(floor, DVec3::Y, &wall, DVec3::Z, 4));
    v.check("F", f, 0.200044);
    v.finish();
}

/// Howell C-14: from a w x l rectangle to an h x l rectangle perpendicular to it along their
/// common edge of length l; H = h / l, W = w / l.
fn perpendicular_rectangles(h: f64, w: f64, l: f64) -> f64 {
    let (hh, ww) = (h / l, w / l);
    let (h2, w2) = (hh * hh, ww * ww);
    let s = (h2 + w2).sqrt();
    let log = ((1.0 + w2) * (1.0 + h2) / (1.0 + w2 + h2)).ln()
        + w2 * (w2 * (1.0 + w2 + h2) / ((1.0 + w2) * (w2 + h2))).ln()
        + h2 * (h2 * (1.0 + h2 + w2) / ((1.0 + h2) * (h2 + w2))).ln();
    (ww * (1.0 / ww).atan() + hh * (1.0 / hh).atan() - s * (1.0 / s).atan() + 0.25 * log)
        / (PI * ww)
}

#[test]
fn perpendicular_rectangles_of_different_sizes() {
    // Howell C-14 with h = 3, w = 4, l = 4: F = 0.179317 (and 0.200044 for unit squares).
    assert!(rel(perpendicular_rectangles(3.0, 4.0, 4.0), 0.179317) < 1e-5);
    assert!(rel(perpendicular_rectangles(1.0, 1.0, 1.0), 0.200044) < 1e-5);
    // The floor w x l (x in [0, l], z in [0, w]) to the wall h x l standing on its edge z = 0.
    let (h, w, l) = (3.0, 4.0, 4.0);
    let floor = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, w),
        DVec3::new(l, 0.0, w),
        DVec3::new(l, 0.0, 0.0),
    ];
    let wall = [
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(l, 0.0, 0.0),
        DVec3::new(l, h, 0.0),
        DVec3::new(0.0, h, 0.0),
    ];
    let mut v = Validation::new(
        "Perpendicular rectangles h 3, w 4, l 4 (area_to_polygon)",
        "Howell C-14: 0.179317",
        "",
        0.01,
    );
    let f = v.time(|| polygon_to_polygon(floor, DVec3::Y, &wall, DVec3::Z, 4));
    v.check("F", f, 0.179317);
    v.finish();
}

#[test]
fn coaxial_parallel_disks() {
    // Howell C-41: disks of radii r1 = r2 at distance h = r: F = (X - sqrt(X^2 - 4)) / 2 with
    // X = 1 + (1 + R2^2) / R1^2 = 3, so F = (3 - sqrt 5) / 2 = 0.381966. The disks as 720-gons
    // (to 1e-5), the receiver as a fan of triangles, each integrated by `area_to_polygon`.
    let n = 720;
    let ring = |z: f64, reverse: bool| {
        let mut v: Vec<DVec3> = (0..n)
            .map(|k| {
                let phi = 2.0 * PI * k as f64 / n as f64;
                DVec3::new(phi.cos(), phi.sin(), z)
            })
            .collect();
        if reverse {
            v.reverse();
        }
        v
    };
    let (receiver, source) = (ring(0.0, false), ring(1.0, true));
    let mut v = Validation::new(
        "Coaxial disks r1 = r2 = h as 720-gons (area_to_polygon)",
        "Howell C-41: (3 - sqrt 5) / 2 = 0.381966",
        "",
        0.01,
    );
    let f = v.time(|| {
        let mut total_area = 0.0;
        let mut sum = 0.0;
        for k in 0..n {
            let t = [DVec3::ZERO, receiver[k], receiver[(k + 1) % n]];
            let a = lambert::math::triangle_area(t[0], t[1], t[2]);
            total_area += a;
            sum += a * area_to_polygon(&t, DVec3::Z, &source, -DVec3::Z, 2);
        }
        sum / total_area
    });
    v.check("F", f, (3.0 - 5f64.sqrt()) / 2.0);
    v.finish();
}

#[test]
fn differential_area_under_a_parallel_rectangle() {
    // Howell B-3: dA at the normal through a corner of an a x b rectangle at height c:
    // F = 1/(2 pi) [A/sqrt(1+A^2) atan(B/sqrt(1+A^2)) + B/sqrt(1+B^2) atan(A/sqrt(1+B^2))].
    let corner = |a: f64, b: f64, c: f64| {
        let (x, y) = (a / c, b / c);
        (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
            + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan())
            / (2.0 * PI)
    };
    let (a, b, c) = (3.0, 2.0, 1.5);
    let rect = [
        DVec3::new(0.0, 0.0, c),
        DVec3::new(a, 0.0, c),
        DVec3::new(a, b, c),
        DVec3::new(0.0, b, c),
    ];
    let mut v = Validation::new(
        "Differential area to a parallel 3 x 2 rectangle at 1.5 m (point_to_polygon)",
        "Howell B-3, at a corner and by superposition inside",
        "",
        // The contour integral's edge angles come from a polynomial good to 3e-8 rad
        // (`kernel::edge_angle`): 1e-8 relative here (it was 1e-9 with libm's atan2).
        1e-8,
    );
    let f = v.time(|| point_to_polygon(DVec3::ZERO, DVec3::Z, &rect));
    v.check("corner", f, corner(a, b, c));
    // An interior point by superposition of four corner rectangles.
    let (px, py) = (1.0, 0.5);
    let expected = corner(px, py, c)
        + corner(a - px, py, c)
        + corner(px, b - py, c)
        + corner(a - px, b - py, c);
    let f = v.time(|| point_to_polygon(DVec3::new(px, py, 0.0), DVec3::Z, &rect));
    v.check("interior", f, expected);
    v.finish();
}

#[test]
fn differential_area_to_a_coaxial_disk() {
    // Howell B-13: F = r^2 / (h^2 + r^2); a 720-gon is the disk to 1e-5.
    let (r, h) = (0.8, 1.3);
    let n = 720;
    let disk: Vec<DVec3> = (0..n)
        .map(|k| {
            let phi = 2.0 * PI * k as f64 / n as f64;
            DVec3::new(r * phi.cos(), r * phi.sin(), h)
        })
        .collect();
    let mut v = Validation::new(
        "Differential area to a coaxial disk r 0.8, h 1.3 as a 720-gon (point_to_polygon)",
        "Howell B-13: r^2 / (h^2 + r^2)",
        "",
        1e-4,
    );
    let f = v.time(|| point_to_polygon(DVec3::ZERO, DVec3::Z, &disk));
    v.check("F", f, r * r / (h * h + r * r));
    v.finish();
}

#[test]
fn bake_matrix_between_two_facing_plates() {
    // The matrix the bake builds (sampled and exact links, reciprocity-balanced) summed over
    // the elements of the two plates must give Howell C-11's F = 0.199825.
    let mut b = Builder::default();
    let black = b.material(material("receiver", 0.0, 0.0, false));
    let lamp = b.material(material("emitter", 0.0, 1.0, false));
    b.quad(
        DVec3::new(0.0, 0.0, 0.0),
        DVec3::new(0.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 1.0),
        DVec3::new(1.0, 0.0, 0.0),
        black,
    );
    b.quad(
        DVec3::new(0.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 0.0),
        DVec3::new(1.0, 1.0, 1.0),
        DVec3::new(0.0, 1.0, 1.0),
        lamp,
    );
    let scene = b.build();
    let mut v = Validation::new(
        "Facing unit plates at 1 m, the bake's matrix and direct light (medium)",
        "Howell C-11: F = 0.199825, mean E = pi L F",
        "",
        0.01,
    );
    let bake = v.time(|| {
        run(
            &scene,
            &BakeSettings::preset(Quality::Medium),
            &[],
            1,
            &Silent,
        )
        .unwrap()
    });
    let is_lower = |e: usize| bake.mesh.elements[e].centroid.y < 0.5;
    let (mut af, mut area) = (0.0, 0.0);
    let f = bake.form_factors.transport.expand();
    for (i, row) in f.outer_iterator().enumerate() {
        if !is_lower(i) {
            continue;
        }
        let a = bake.mesh.elements[i].area_m2;
        area += a;
        af += a * row
            .iter()
            .filter(|(j, _)| !is_lower(*j))
            .map(|(_, &f)| f as f64)
            .sum::<f64>();
    }
    v.check("matrix F", af / area, 0.199825);
    // The direct stage agrees: mean illuminance on the receiver is pi L F.
    let mean_e: f64 = bake
        .mesh
        .elements
        .iter()
        .enumerate()
        .filter(|(i, _)| is_lower(*i))
        .map(|(i, e)| e.area_m2 * bake.direct_illuminance[i].x)
        .sum::<f64>()
        / area;
    assert!(rel(mean_e, PI * 0.199825) < 0.005, "E = {mean_e}");
    v.check("mean E / L", mean_e, PI * 0.199825);
    v.finish();
}
