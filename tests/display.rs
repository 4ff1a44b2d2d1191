//! The display mesh (`radiosity::display`): baked vertices that are point readings, triangles
//! refined where interpolation misses them, vertices kept apart across shadow lines, light
//! groups that sum to what is baked, and a mesh without T-junctions.

mod common;

use common::*;
use lambert::math::DVec3;
use lambert::pipeline::{run, Bake, BakeSettings, Quality, Silent};
use lambert::scene::Scene;
use std::collections::HashMap;

/// The box on the floor (one-sided, no bottom) under two point lamps 3 m up, each its own
/// light group; the shadow lines on the floor are hard.
fn box_under_lamps() -> Scene {
    box_on_floor(false, &LAMPS)
}

const LAMPS: [DVec3; 2] = [DVec3::new(1.0, 3.0, 1.0), DVec3::new(3.2, 3.0, 1.0)];

fn display_bake(scene: &Scene, tolerance: f64) -> Bake {
    let mut settings = BakeSettings::preset(Quality::Draft);
    settings.display.read = true;
    settings.display.tolerance = tolerance;
    run(scene, &settings, &[], 0, &Silent).expect("bake")
}

fn at(p: [f32; 3]) -> DVec3 {
    DVec3::from(p.map(f64::from))
}

#[test]
fn light_group_shares_sum_to_the_baked_illuminance_on_every_vertex() {
    let b = display_bake(&box_under_lamps(), 0.05);
    let d = b.report.display.clone().expect("display report");
    assert!(d.readings > 0 && d.vertices > d.base_vertices, "{d:?}");
    assert_eq!(b.baked.light_groups.len(), 2);
    let mut worst: f64 = 0.0;
    for g in &b.baked.groups {
        assert_eq!(g.shares.len(), 2);
        for (v, &e) in g.illuminance.iter().enumerate() {
            let sum: f64 = g.shares.iter().map(|s| s.illuminance[v] as f64).sum();
            worst = worst.max((sum - e as f64).abs() / (e as f64).max(1e-3));
        }
    }
    assert!(worst < 1e-5, "largest relative difference {worst:e}");
}

/// Vertices at one place on the floor: where a shadow line runs, the two sides are two
/// vertices, one lit by the lamp (its direct light as the inverse-square law gives) and one in
/// the box's shadow.
#[test]
fn vertices_on_a_shadow_line_keep_each_side_s_light() {
    let b = display_bake(&box_under_lamps(), 0.05);
    let floor = b.baked.groups.iter().find(|g| g.material == 0).unwrap();
    let mut at_place: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    for (v, p) in floor.positions.iter().enumerate() {
        let key = at(*p) * 1e5;
        at_place
            .entry(key.round().as_i64vec3().to_array())
            .or_default()
            .push(v);
    }
    // The lamps' direct illuminance on the floor at x, lux: I h / r^3 each.
    let direct = |x: DVec3, lamp: DVec3| 100.0 * 3.0 / (lamp - x).length().powi(3);
    let lamps = LAMPS;
    let mut pairs = 0;
    for vs in at_place.values().filter(|vs| vs.len() == 2) {
        let p = at(floor.positions[vs[0]]);
        // Outside the footprint, away from the floor's border.
        let inside_box = (1.5..=2.5).contains(&p.x) && (1.5..=2.5).contains(&p.z);
        if inside_box || p.x < 0.05 || p.x > 3.95 || p.z < 0.05 || p.z > 3.95 {
            continue;
        }
        let (a, c) = (
            floor.illuminance[vs[0]] as f64,
            floor.illuminance[vs[1]] as f64,
        );
        let (hi, lo) = (a.max(c), a.min(c));
        let both = direct(p, lamps[0]) + direct(p, lamps[1]);
        let one = direct(p, lamps[0]).min(direct(p, lamps[1]));
        // The lit side has both lamps (and a little light from the box), the shadowed side
        // at most the other lamp's.
        assert!(
            hi > 0.9 * both && lo < both - 0.8 * one,
            "at {p:?}: sides {hi:.2} and {lo:.2} lux, both lamps {both:.2}, the nearer {one:.2}"
        );
        pairs += 1;
    }
    assert!(pairs >= 4, "{pairs} vertex pairs on the shadow lines");
}

/// No vertex of the display mesh lies inside another triangle's edge: splits close across
/// regions and materials.
#[test]
fn the_display_mesh_has_no_t_junctions_of_its_own() {
    let b = display_bake(&box_under_lamps(), 0.05);
    let d = b.report.display.clone().unwrap();
    assert!(d.split_edges > 0, "{d:?}");
    let base = display_bake_off(&box_under_lamps());
    let count = |b: &Bake| {
        let mut points: Vec<DVec3> = Vec::new();
        let mut edges: Vec<(DVec3, DVec3)> = Vec::new();
        for g in &b.baked.groups {
            points.extend(g.positions.iter().map(|&p| at(p)));
            for t in g.indices.chunks_exact(3) {
                for k in 0..3 {
                    edges.push((
                        at(g.positions[t[k] as usize]),
                        at(g.positions[t[(k + 1) % 3] as usize]),
                    ));
                }
            }
        }
        let mut hanging = 0;
        for &(a, c) in &edges {
            let len = (c - a).length();
            for &p in &points {
                let s = (p - a).dot(c - a) / (len * len);
                if s > 1e-4 && s < 1.0 - 1e-4 && (a + (c - a) * s - p).length() < 1e-6 {
                    hanging += 1;
                }
            }
        }
        hanging
    };
    // The element mesh's own T-junctions (across regions) may stay; the refinement adds none.
    let (before, after) = (count(&base), count(&b));
    assert!(
        after <= before,
        "{after} vertices hang on display edges, {before} on the element mesh's"
    );
}

fn display_bake_off(scene: &Scene) -> Bake {
    run(
        scene,
        &BakeSettings::preset(Quality::Draft),
        &[],
        0,
        &Silent,
    )
    .expect("bake")
}

/// The viewer error the bake states (its own seeded points) improves when the vertices are
/// read and refined, and it agrees with a check at other points.
#[test]
fn reading_the_vertices_brings_the_viewer_error_down() {
    let scene = furnished_office();
    let off = display_bake_off(&scene);
    let on = display_bake(&scene, 0.05);
    let (v_off, v_on) = (
        off.report.viewer_error.clone().unwrap(),
        on.report.viewer_error.clone().unwrap(),
    );
    assert!(
        v_on.p95 < v_off.p95,
        "P95 {:.1}% read against {:.1}% from the elements",
        100.0 * v_on.p95,
        100.0 * v_off.p95
    );
    validation_row(
        "Display mesh (draft, tolerance 5%): viewer error of the furnished office",
        "exact point readings at 200 seeded surface points",
        &format!(
            "P95 {:.1}%, RMS {:.1}% (element values: {:.1}%, {:.1}%)",
            100.0 * v_on.p95,
            100.0 * v_on.rms,
            100.0 * v_off.p95,
            100.0 * v_off.rms
        ),
        "improves",
        0.0,
    );
}
