//! Where surfaces meet: the mesh conforms to contacts (radiosity::conform). A box on a floor
//! splits the floor along its footprint and the floor under it takes no part; walls in a T meet
//! on an edge; a picture on a wall splits the wall along its outline and covers it; light does
//! not leak into a closed box through the floor it stands on; and a shelf board's underside reads
//! the exact one-reflection value of the wall below it.

mod common;

use common::*;
use lambert::math::{DVec3, Rgb};
use lambert::pipeline::{run, Bake, BakeSettings, Quality, Silent};
use lambert::radiosity::sensors::Sensor;
use lambert::scene::light::Light;
use lambert::scene::Scene;

/// Baked vertex positions of material `m`.
fn baked_vertices(b: &Bake, m: u32) -> Vec<DVec3> {
    b.baked
        .groups
        .iter()
        .filter(|g| g.material == m)
        .flat_map(|g| g.positions.iter().map(|p| DVec3::from(p.map(|c| c as f64))))
        .collect()
}

fn has_vertex(vs: &[DVec3], p: DVec3) -> bool {
    vs.iter().any(|v| v.distance(p) < 1e-5)
}

/// What a viewer sees against exact readings at `count` seeded points of a draft bake
/// (`radiosity::viewer::compare`, with the sensors' rays and no final gather).
fn viewer_points(b: &Bake, seed: u64, count: u32) -> Vec<lambert::radiosity::viewer::PointError> {
    let settings = BakeSettings::preset(Quality::Draft);
    let direct = b.direct.with_emitter_rays(settings.sensor_emitter_rays);
    let solved = lambert::radiosity::viewer::Solved {
        lighting: lighting(b, &direct),
        baked: &b.baked,
        rays: settings.sensor_rays,
        seed,
    };
    lambert::radiosity::viewer::compare(&solved, count).0
}

#[test]
fn a_box_on_a_floor_splits_the_floor_along_its_footprint() {
    for bottom in [false, true] {
        let b = bake_draft(&box_on_floor(bottom, &[DVec3::new(1.0, 3.0, 1.0)]), &[]);
        let floor = baked_vertices(&b, 0);
        // An edge along the footprint: its corners are floor vertices.
        for (x, z) in [(1.5, 1.5), (2.5, 1.5), (2.5, 2.5), (1.5, 2.5)] {
            assert!(
                has_vertex(&floor, DVec3::new(x, 0.0, z)),
                "bottom {bottom}: no floor vertex at the footprint corner ({x}, {z})"
            );
        }
        // No floor vertex under the box: that part takes no part.
        let under: Vec<&DVec3> = floor
            .iter()
            .filter(|v| {
                v.x > 1.5 + 1e-4 && v.x < 2.5 - 1e-4 && v.z > 1.5 + 1e-4 && v.z < 2.5 - 1e-4
            })
            .collect();
        assert!(
            under.is_empty(),
            "bottom {bottom}: floor vertices under the box: {under:?}"
        );
        assert!(b.report.conform.hidden_sides >= 2, "{:?}", b.report.conform);
        assert!(
            b.report.energy.relative_error < 0.005,
            "{:?}",
            b.report.energy
        );
    }
}

#[test]
fn walls_in_a_t_meet_on_an_edge() {
    // Wall A in the plane x = 0 facing +x; wall B (x from 0 to 2 at z = 1.3) ends on A's face.
    let mut b = Builder::default();
    let a = b.material(material("a", 0.6, 0.0, false));
    let m = b.material(material("b", 0.6, 0.0, true));
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    b.quad(
        p(0.0, 0.0, 0.0),
        p(0.0, 2.5, 0.0),
        p(0.0, 2.5, 3.0),
        p(0.0, 0.0, 3.0),
        a,
    );
    b.quad(
        p(0.0, 0.0, 1.3),
        p(2.0, 0.0, 1.3),
        p(2.0, 2.5, 1.3),
        p(0.0, 2.5, 1.3),
        m,
    );
    b.light(Light::Point {
        position: p(1.0, 2.0, 0.5),
        intensity_cd: Rgb::splat(100.0),
    });
    let bake = bake_draft(&b.build(), &[]);
    let wall = baked_vertices(&bake, 0);
    for y in [0.0, 2.5] {
        assert!(
            has_vertex(&wall, DVec3::new(0.0, y, 1.3)),
            "no vertex at y {y}"
        );
    }
    // Every baked triangle of A lies on one side of the contact line z = 1.3.
    for g in bake.baked.groups.iter().filter(|g| g.material == 0) {
        for t in g.indices.chunks(3) {
            let z: Vec<f64> = t
                .iter()
                .map(|&i| g.positions[i as usize][2] as f64)
                .collect();
            let (lo, hi) = z
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
            assert!(
                !(lo < 1.3 - 1e-4 && hi > 1.3 + 1e-4),
                "a triangle straddles the T: {z:?}"
            );
        }
    }
}

#[test]
fn a_picture_on_a_wall_splits_and_covers_it() {
    // A 1 x 0.6 m picture lying in the wall's plane, facing the same way.
    let mut b = Builder::default();
    let wall = b.material(material("wall", 0.6, 0.0, false));
    let picture = b.material(material("picture", 0.3, 0.0, false));
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    b.quad(
        p(0.0, 0.0, 0.0),
        p(0.0, 2.5, 0.0),
        p(0.0, 2.5, 4.0),
        p(0.0, 0.0, 4.0),
        wall,
    );
    b.quad(
        p(0.0, 1.2, 1.5),
        p(0.0, 1.8, 1.5),
        p(0.0, 1.8, 2.5),
        p(0.0, 1.2, 2.5),
        picture,
    );
    b.light(Light::Point {
        position: p(2.0, 2.0, 2.0),
        intensity_cd: Rgb::splat(100.0),
    });
    let bake = bake_draft(&b.build(), &[]);
    let vs = baked_vertices(&bake, 0);
    for (y, z) in [(1.2, 1.5), (1.8, 1.5), (1.8, 2.5), (1.2, 2.5)] {
        assert!(
            has_vertex(&vs, DVec3::new(0.0, y, z)),
            "no wall vertex at ({y}, {z})"
        );
    }
    let behind = vs
        .iter()
        .filter(|v| v.y > 1.2 + 1e-4 && v.y < 1.8 - 1e-4 && v.z > 1.5 + 1e-4 && v.z < 2.5 - 1e-4)
        .count();
    assert_eq!(behind, 0, "the wall behind the picture is covered");
}

/// A closed 4 x 2.5 x 4 m room lit by a 0.8 x 0.8 m emissive panel facing down, `gap` below the
/// ceiling's centre (materials: 0 room, 1 panel).
fn panel_under_ceiling(gap: f64) -> Scene {
    let mut b = Builder::default();
    let room = b.material(material("room", 0.6, 0.0, false));
    let panel = b.material(material("panel", 0.0, 2000.0, false));
    b.closed_box(DVec3::ZERO, DVec3::new(4.0, 2.5, 4.0), [room; 6]);
    let (y, lo, hi) = (2.5 - gap, 1.6, 2.4);
    let p = |x: f64, z: f64| DVec3::new(x, y, z);
    b.quad(p(lo, lo), p(hi, lo), p(hi, hi), p(lo, hi), panel);
    b.build()
}

#[test]
fn a_panel_just_under_a_ceiling_covers_it() {
    // A luminaire panel 1 cm under the ceiling (the shared Cornell box's light) is a cover, as a
    // picture on a wall is, although the gap is beyond the contact tolerance: it is under 5% of
    // the panel's width (conform::COVER_GAP_SHARE). The ceiling is split along the outline and
    // the part above the panel, dark but for a 1 cm slit, takes no part; meshed across the
    // outline it put its dark into the lit vertices beside it. 30 cm under the ceiling the same
    // panel covers nothing: the ceiling above it is solved.
    let on_ceiling = |v: &&DVec3| (v.y - 2.5).abs() < 1e-4;
    let inside =
        |v: &&DVec3| v.x > 1.6 + 1e-3 && v.x < 2.4 - 1e-3 && v.z > 1.6 + 1e-3 && v.z < 2.4 - 1e-3;
    let near = bake_draft(&panel_under_ceiling(0.01), &[]);
    let ceiling: Vec<DVec3> = baked_vertices(&near, 0)
        .into_iter()
        .filter(|v| on_ceiling(&v))
        .collect();
    for (x, z) in [(1.6, 1.6), (2.4, 1.6), (2.4, 2.4), (1.6, 2.4)] {
        assert!(
            has_vertex(&ceiling, DVec3::new(x, 2.5, z)),
            "no ceiling vertex at the panel's corner ({x}, {z})"
        );
    }
    let above = ceiling.iter().filter(inside).count();
    assert_eq!(
        above, 0,
        "{above} ceiling vertices above the panel 1 cm under it"
    );
    // What a viewer sees on the ceiling 3 to 40 cm outside the outline, against exact readings.
    let points = viewer_points(&near, 5, 4000);
    let outside = |q: DVec3| (q.x - 2.0).abs().max((q.z - 2.0).abs()) - 0.4;
    let ring: Vec<_> = points
        .iter()
        .filter(|q| q.sensor.direction.y < -0.9 && (q.sensor.position.y - 2.5).abs() < 1e-3)
        .filter(|q| (0.03..0.4).contains(&outside(q.sensor.position)))
        .collect();
    assert!(ring.len() > 20, "{} points beside the panel", ring.len());
    let worst = ring
        .iter()
        .map(|q| (q.baked_lux - q.exact_lux).abs() / q.exact_lux)
        .fold(0.0, f64::max);
    validation_row(
        "Emissive panel 1 cm under a ceiling (draft): viewer error on the ceiling beside it",
        "exact point readings 3 to 40 cm outside the outline",
        &format!("{} points", ring.len()),
        &format!("worst {:.2}% (tolerance 10%)", 100.0 * worst),
        0.0,
    );
    assert!(worst < 0.10, "worst {worst}");
    let far = bake_draft(&panel_under_ceiling(0.3), &[]);
    let above = baked_vertices(&far, 0)
        .iter()
        .filter(on_ceiling)
        .filter(inside)
        .count();
    assert!(
        above > 0,
        "the ceiling above a panel 30 cm under it is solved"
    );
}

#[test]
fn no_light_leaks_into_a_closed_box_through_its_floor() {
    // A lit 4 x 3 x 4 m room and a closed 1 m box standing on its floor (one-sided, facing out,
    // no bottom). A sensor inside the box, 0.1 m above the floor, facing up: what reaches it can
    // only come through the contact. Against the same sensor with the box's walls gone, it
    // reads at most 1% (the CIE-style leak test of issue 11).
    let room = |with_box: bool| {
        let mut b = Builder::default();
        let wall = b.material(material("wall", 0.7, 0.0, false));
        let block = b.material(material("block", 0.5, 0.0, false));
        b.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [wall; 6]);
        if with_box {
            let first = b.scene.triangles.len();
            b.solid_box(DVec3::new(1.5, 0.0, 1.5), DVec3::new(2.5, 1.0, 2.5), block);
            b.scene.triangles.drain(first..first + 2);
        }
        b.light(Light::Point {
            position: DVec3::new(2.0, 2.8, 2.0),
            intensity_cd: Rgb::splat(300.0),
        });
        b.build()
    };
    let sensor = [Sensor {
        position: DVec3::new(2.0, 0.1, 2.0),
        direction: DVec3::Y,
    }];
    let open = bake_draft(&room(false), &sensor).readings[0].illuminance_lux;
    let closed = bake_draft(&room(true), &sensor).readings[0].illuminance_lux;
    validation_row(
        "Leak into a closed box standing on a lit floor (draft)",
        "nothing enters: at most 1% of the reading without the box",
        &format!("{closed:.3} of {open:.1} lux"),
        &format!("{:.3}% (tolerance 1%)", 100.0 * closed / open),
        0.0,
    );
    assert!(closed <= 0.01 * open, "{closed} of {open} lux leaked in");
}

#[test]
fn a_hard_shadow_falls_on_element_edges() {
    // A 1 x 1 m square occluder 1 m above a 4 x 4 m floor, a point light 3 m above the floor's
    // centre: the shadow is the square scaled by 3 / 2 about the centre, [1.25, 2.75]^2.
    let mut b = Builder::default();
    let floor = b.material(material("floor", 0.5, 0.0, false));
    let board = b.material(material("board", 0.5, 0.0, true));
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    b.floor(4.0, 4.0, floor);
    b.quad(
        p(1.5, 1.0, 1.5),
        p(1.5, 1.0, 2.5),
        p(2.5, 1.0, 2.5),
        p(2.5, 1.0, 1.5),
        board,
    );
    b.light(Light::Point {
        position: p(2.0, 3.0, 2.0),
        intensity_cd: Rgb::splat(100.0),
    });
    let scene = b.build();
    let bake = bake_draft(&scene, &[]);
    let vs = baked_vertices(&bake, 0);
    for (x, z) in [(1.25, 1.25), (2.75, 1.25), (2.75, 2.75), (1.25, 2.75)] {
        assert!(
            has_vertex(&vs, DVec3::new(x, 0.0, z)),
            "no floor vertex at the shadow corner ({x}, {z})"
        );
    }
    // No baked floor triangle straddles the shadow's sides.
    let line = |v: DVec3| {
        // Signed distance outside the shadow square (negative inside).
        (v.x - 2.0).abs().max((v.z - 2.0).abs()) - 0.75
    };
    for g in bake.baked.groups.iter().filter(|g| g.material == 0) {
        for t in g.indices.chunks(3) {
            let d: Vec<f64> = t
                .iter()
                .map(|&i| line(DVec3::from(g.positions[i as usize].map(|c| c as f64))))
                .collect();
            let (lo, hi) = d
                .iter()
                .fold((f64::MAX, f64::MIN), |(l, h), &v| (l.min(v), h.max(v)));
            assert!(
                !(lo < -1e-4 && hi > 1e-4),
                "a floor triangle straddles the shadow: {d:?}"
            );
        }
    }
    // What a viewer sees within 0.2 m of the shadow line against exact readings there.
    let points = viewer_points(&bake, 3, 3000);
    let near: Vec<_> = points
        .iter()
        .filter(|q| q.sensor.direction.y > 0.9 && q.sensor.position.y < 1e-3)
        .filter(|q| line(q.sensor.position).abs() < 0.2)
        .collect();
    assert!(
        near.len() > 20,
        "{} points near the shadow line",
        near.len()
    );
    let worst = near
        .iter()
        .map(|q| (q.baked_lux - q.exact_lux).abs() / q.exact_lux.max(1.0))
        .fold(0.0, f64::max);
    validation_row(
        "Hard shadow of a square under a point light (draft): viewer error near the shadow line",
        "exact point readings within 0.2 m of the line",
        &format!("{} points", near.len()),
        &format!("worst {:.2}% (tolerance 10%)", 100.0 * worst),
        0.0,
    );
    assert!(worst < 0.10, "worst {worst}");
}

#[test]
fn two_coplanar_layers_leave_one_surface_everywhere() {
    // The same 2 x 2 m floor twice, triangulated along different diagonals (a CAD export's
    // duplicate layer): wherever they coincide exactly one is kept, so the baked floor covers
    // the area once, with no hole and no second copy.
    let mut b = Builder::default();
    let a = b.material(material("layer a", 0.5, 0.0, false));
    let c = b.material(material("layer b", 0.5, 0.0, false));
    let p = |x: f64, z: f64| DVec3::new(x, 0.0, z);
    b.triangle([p(0.0, 0.0), p(0.0, 2.0), p(2.0, 2.0)], a);
    b.triangle([p(0.0, 0.0), p(2.0, 2.0), p(2.0, 0.0)], a);
    let mut other = Builder::default();
    other.triangle([p(0.0, 0.0), p(0.0, 2.0), p(2.0, 0.0)], c);
    other.triangle([p(0.0, 2.0), p(2.0, 2.0), p(2.0, 0.0)], c);
    for mut t in other.scene.triangles {
        t.source.mesh = 1;
        b.scene.triangles.push(t);
    }
    b.light(Light::Point {
        position: DVec3::new(1.0, 2.0, 1.0),
        intensity_cd: Rgb::splat(100.0),
    });
    let bake = bake_draft(&b.build(), &[]);
    let mut area = 0.0;
    for g in &bake.baked.groups {
        for t in g.indices.chunks(3) {
            let q: Vec<DVec3> = t
                .iter()
                .map(|&i| DVec3::from(g.positions[i as usize].map(|c| c as f64)))
                .collect();
            area += 0.5 * (q[1] - q[0]).cross(q[2] - q[0]).length();
        }
    }
    assert!(
        (area - 4.0).abs() < 1e-3,
        "baked area {area} m2 instead of 4"
    );
}

/// The shelf-underside case: the black 4 x 3 x 4 m room of CIE 171 5.3 (1 x 1 m source of
/// 1000 cd/m2 in the middle of the ceiling) with one grey wall (z = 0, rho 0.5) and a black
/// shelf board standing out from it: x 1-3 m, y 1.48-1.50 m, z 0-0.4 m.
const BOARD_LO: DVec3 = DVec3::new(1.0, 1.48, 0.0);
const BOARD_HI: DVec3 = DVec3::new(3.0, 1.50, 0.4);
const WALL_RHO: f64 = 0.5;

fn shelf_room() -> Scene {
    let mut b = Builder::default();
    let black = b.material(material("black", 0.0, 0.0, false));
    let grey = b.material(material("wall", WALL_RHO, 0.0, false));
    let lamp = b.material(material("source", 0.0, one_reflection::SOURCE_L, false));
    let board = b.material(material("board", 0.0, 0.0, false));
    b.closed_box(
        DVec3::ZERO,
        DVec3::new(4.0, 3.0, 4.0),
        [black, black, black, black, grey, black],
    );
    let s = one_reflection::source_square().map(|p| p - DVec3::new(0.0, 1e-6, 0.0));
    b.quad(s[0], s[1], s[2], s[3], lamp);
    b.solid_box(BOARD_LO, BOARD_HI, board);
    b.build()
}

/// Exact direct illuminance at a point `x` of the grey wall below the board (facing +z): the
/// source less the part the board hides. Seen from `x`, below the board, the convex board's
/// shadow on the ceiling plane is the convex hull of its eight corners projected from `x`;
/// the hidden part is the source clipped by that hull, and `E = pi L (F_source - F_hidden)`
/// by the contour integral.
fn wall_direct(x: DVec3) -> f64 {
    let source = one_reflection::source_square();
    let n = DVec3::Z;
    let mut f = contour_factor(x, n, &source);
    let h = 3.0;
    let mut pts: Vec<(f64, f64)> = (0..8)
        .map(|k| {
            let c = DVec3::new(
                if k & 1 == 0 { BOARD_LO.x } else { BOARD_HI.x },
                if k & 2 == 0 { BOARD_LO.y } else { BOARD_HI.y },
                if k & 4 == 0 { BOARD_LO.z } else { BOARD_HI.z },
            );
            let q = x + (c - x) * ((h - x.y) / (c.y - x.y));
            (q.x, q.z)
        })
        .collect();
    // Convex hull (monotone chain), counter-clockwise in (x, z).
    pts.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for pass in 0..2 {
        let start = hull.len();
        let seq: Vec<(f64, f64)> = if pass == 0 {
            pts.clone()
        } else {
            pts.iter().rev().copied().collect()
        };
        for p in seq {
            while hull.len() >= start + 2
                && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
            {
                hull.pop();
            }
            hull.push(p);
        }
        hull.pop();
    }
    let mut hidden: Vec<DVec3> = source.to_vec();
    for k in 0..hull.len() {
        let (a, b) = (hull[k], hull[(k + 1) % hull.len()]);
        // Inside is to the left of a -> b in (x, z).
        let normal = DVec3::new(-(b.1 - a.1), 0.0, b.0 - a.0);
        hidden = one_reflection::clip(&hidden, DVec3::new(a.0, h, a.1), normal);
        if hidden.len() < 3 {
            return std::f64::consts::PI * one_reflection::SOURCE_L * f;
        }
    }
    f -= contour_factor(x, n, &hidden);
    std::f64::consts::PI * one_reflection::SOURCE_L * f
}

/// One reflection from the grey wall into a down-facing sensor under the board: the board is
/// above the sensor's plane, so the sensor sees the wall below it unobstructed;
/// `E = int (rho E_wall / pi) cos th_x cos th_wall / r^2 dA`, midpoint rule on cells of `h`.
fn underside_reference(x: DVec3, h: f64) -> f64 {
    let (nx, ny) = ((4.0 / h).round() as usize, (x.y / h).ceil() as usize);
    let hy = x.y / ny as f64;
    let hx = 4.0 / nx as f64;
    let mut sum = 0.0;
    for j in 0..ny {
        for i in 0..nx {
            let y = DVec3::new((i as f64 + 0.5) * hx, (j as f64 + 0.5) * hy, 0.0);
            let d = y - x;
            let r2 = d.length_squared();
            let (cx, cy) = (-d.y, -d.z);
            sum += WALL_RHO * wall_direct(y) / std::f64::consts::PI * cx * cy / (r2 * r2) * hx * hy;
        }
    }
    sum
}

#[test]
fn a_shelf_boards_underside_reads_the_one_reflection_reference() {
    // The underside of a shelf board receives no direct light: all it reads is the wall below
    // it, lit by the source past the board's shadow (umbra to about y = 1.19 m, penumbra to
    // 0.93 m). A wall element straddling the board, lit above it, would leak into these
    // readings. The reference is exact one-bounce physics (only the wall reflects): the
    // direct light on the wall by the contour integral with the board's shadow clipped from
    // the source, the reflection by quadrature, converged by halving the cell (2 cm -> 1 cm).
    let y = BOARD_LO.y - 5e-4;
    let points = [
        DVec3::new(2.0, y, 0.1),
        DVec3::new(2.0, y, 0.2),
        DVec3::new(2.0, y, 0.35),
        DVec3::new(1.2, y, 0.2),
        DVec3::new(2.8, y, 0.3),
    ];
    let sensors: Vec<Sensor> = points
        .iter()
        .map(|&position| Sensor {
            position,
            direction: -DVec3::Y,
        })
        .collect();
    // Issue 11 asks for 3% at the default quality; draft holds it too (without the conforming
    // split draft read +3.5% at the first point: the wall's elements straddled the board).
    let references: Vec<f64> = points
        .iter()
        .map(|x| {
            let (coarse, fine) = (underside_reference(*x, 0.02), underside_reference(*x, 0.01));
            assert!(
                rel(coarse, fine) < 0.003,
                "reference at {x}: {coarse} vs {fine}"
            );
            fine
        })
        .collect();
    for (quality, name) in [(Quality::Medium, "medium"), (Quality::Draft, "draft")] {
        let mut check = Validation::new(
            &format!("Shelf board's underside, one reflection from the wall below it ({name})"),
            "exact direct on the wall (contour integral, board's shadow clipped) + quadrature",
            "lux",
            0.03,
        );
        let settings = BakeSettings::preset(quality);
        let bake = check.time(|| run(&shelf_room(), &settings, &sensors, 0, &Silent).unwrap());
        for ((x, r), &reference) in points.iter().zip(&bake.readings).zip(&references) {
            println!(
                "{name} {x}: lambert {:.3} lux (direct {:.3}), reference {reference:.3} lux",
                r.illuminance_lux, r.direct_lux
            );
            assert!(r.direct_lux < 1e-9, "{x}: direct {}", r.direct_lux);
            check.check(x, r.illuminance_lux, reference);
        }
        check.finish();
    }
}

#[test]
fn the_final_gather_reads_what_a_point_sees_not_an_elements_mean() {
    // CIE 171 5.7 in form (tests/common/one_reflection.rs: a grey floor, a black screen, exact
    // one-bounce reference) at draft, whose elements are coarse (with medium's sensor rays): a
    // wall sensor near the floor gathers most of its reflected light from the few floor
    // elements beside it, whose means miss the direct light's gradient there (measured: 12.7%
    // off at worst). With the final gather (the default) the reflected
    // part is within 2% at every point where it is more than a tenth of the reading (the
    // tolerance of issue 3 for inter-reflected light); with element means alone it is not.
    let occluders = [one_reflection::screen()];
    // Wall points a few centimetres above the floor, where the floor beside them fills half
    // their hemisphere: in the open, in the screen's shadow, beside it.
    let p = DVec3::new;
    let points = [
        (p(0.0, 0.05, 2.0), DVec3::X),
        (p(0.0, 0.1, 1.0), DVec3::X),
        (p(4.0, 0.05, 2.0), -DVec3::X),
        (p(4.0, 0.1, 0.5), -DVec3::X),
        (p(2.0, 0.05, 0.0), DVec3::Z),
        (p(3.4, 0.1, 4.0), -DVec3::Z),
    ];
    let reference = one_reflection::one_reflection_reference(&points, &occluders, 800);
    let coarse = one_reflection::one_reflection_reference(&points, &occluders, 400);
    for (c, f) in coarse.iter().zip(&reference) {
        assert!(
            rel(c.1, f.1) < 0.003,
            "reference not converged: {c:?} vs {f:?}"
        );
    }
    let sensors = sensors_at(&points);
    let worst = |near: f64| {
        let mut settings = BakeSettings::preset(Quality::Draft);
        settings.final_gather.near = near;
        // Medium's sensor rays: at draft's 4096 the gather's own noise is about 1.5% here.
        settings.sensor_rays = BakeSettings::preset(Quality::Medium).sensor_rays;
        let b = run(
            &one_reflection::one_reflection_room(true),
            &settings,
            &sensors,
            0,
            &Silent,
        )
        .unwrap();
        points
            .iter()
            .zip(&b.readings)
            .zip(&reference)
            .filter(|(_, (d, r))| *r > 0.1 * (d + r))
            .map(|(((x, _), reading), (_, r))| {
                println!(
                    "near {near}: {x}: reflected {:.3} vs {r:.3}",
                    reading.indirect_lux
                );
                (reading.indirect_lux - r).abs() / r
            })
            .fold(0.0, f64::max)
    };
    let (with, without) = (worst(3.0), worst(0.0));
    validation_row(
        "Final gather: reflected light at CIE 171 5.7-form points (draft mesh, medium sensor rays)",
        "exact one-bounce quadrature; element means alone for comparison",
        &format!(
            "worst {:.2}% (element means {:.2}%)",
            100.0 * with,
            100.0 * without
        ),
        &format!("{:.2}% (tolerance 2%)", 100.0 * with),
        0.0,
    );
    assert!(with <= 0.02, "final gather: worst {with}");
    assert!(
        without > with,
        "element means {without} vs final gather {with}"
    );
}

/// No splotches from a small bright spot. `models/simple_room` hangs its lamp 10 cm below the
/// ceiling, which makes a ceiling spot of up to 30,000 lux out of small elements. Each element's
/// inter-reflected light (from the form factors) is compared with a converged gather of the
/// solution at its centroid (4,096 rays over the same element means: the reference is the
/// solution itself, so only the form factors' sampling is under test). Before the rays went by
/// power (`form_factor::ray_budget`), a floor element beside a wall read 117 lux against 60 at its
/// centroid, because one of its 256 rays had hit the spot; 192 of the 5,119 elements were more
/// than 20% too bright and the worst 97%. A gradient across a large element also separates its
/// mean from its centroid's value, so a few percent of elements above 20% would still be
/// physics; splotches are what stand far above.
#[test]
fn a_small_bright_spot_makes_no_splotches() {
    let imported = lambert::import(
        std::path::Path::new("models/simple_room.gltf"),
        &Default::default(),
    )
    .unwrap();
    let b = run(
        &imported.scene,
        &BakeSettings::preset(Quality::Medium),
        &[],
        0,
        &Silent,
    )
    .unwrap();
    let centroids: Vec<Sensor> = b
        .mesh
        .elements
        .iter()
        .map(|e| Sensor {
            position: e.centroid,
            direction: e.normal,
        })
        .collect();
    let gathered = common::readings(&b, &b.direct, &centroids, 4096, 7);
    let ratios: Vec<f64> = b
        .indirect_illuminance
        .iter()
        .zip(&gathered)
        .map(|(e, g)| lambert::math::luminance(*e) / g.indirect_lux.max(1e-9) - 1.0)
        .collect();
    let over = ratios.iter().filter(|&&r| r > 0.2).count();
    let worst = ratios.iter().cloned().fold(f64::MIN, f64::max);
    println!(
        "{} elements, {over} more than 20% above their centroid's gather, worst {:+.1}%",
        ratios.len(),
        100.0 * worst
    );
    assert!(
        over * 100 < ratios.len(),
        "{over} of {} elements more than 20% above the gather at their centroid",
        ratios.len()
    );
    assert!(
        worst < 0.4,
        "worst element {:+.1}% above its centroid's gather",
        100.0 * worst
    );
}
