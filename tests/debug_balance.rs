mod common;
use common::*;
use lambert::math::DVec3;
use lambert::pipeline::{run, BakeSettings, Quality, Silent};

fn icosphere(b: &mut Builder, c: DVec3, r: f64, m: lambert::scene::MaterialId, levels: u32) {
    let t = (1.0 + 5f64.sqrt()) / 2.0;
    let v = [(-1.0, t, 0.0), (1.0, t, 0.0), (-1.0, -t, 0.0), (1.0, -t, 0.0), (0.0, -1.0, t), (0.0, 1.0, t), (0.0, -1.0, -t), (0.0, 1.0, -t), (t, 0.0, -1.0), (t, 0.0, 1.0), (-t, 0.0, -1.0), (-t, 0.0, 1.0)];
    let v: Vec<DVec3> = v.iter().map(|&(x, y, z)| DVec3::new(x, y, z).normalize()).collect();
    let f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)];
    let mut tris: Vec<[DVec3; 3]> = f.iter().map(|&(a, b, c)| [v[a], v[b], v[c]]).collect();
    for _ in 0..levels {
        tris = tris.iter().flat_map(|t| {
            let ab = ((t[0] + t[1]) * 0.5).normalize();
            let bc = ((t[1] + t[2]) * 0.5).normalize();
            let ca = ((t[2] + t[0]) * 0.5).normalize();
            [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [ab, bc, ca]]
        }).collect();
    }
    for t in tris {
        b.triangle(t.map(|p| c + p * r), m);
    }
}

#[test]
fn debug_direct_balance() {
    for (name, double) in [("one-sided bulb", false), ("double-sided bulb", true)] {
        let mut b = Builder::default();
        let wall = b.material(material("wall", 0.0, 0.0, false));
        let lamp = b.material(material("lamp", 0.0, 100.0, double));
        b.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [wall; 6]);
        icosphere(&mut b, DVec3::new(2.0, 2.0, 2.0), 0.05, lamp, 2);
        let scene = b.build();
        for q in [Quality::Draft] {
            let bake = run(&scene, &BakeSettings::preset(q), &[], 0, &Silent).unwrap();
            let e = &bake.report.energy;
            println!("{name} {q:?} emitted {:.3} received {:.3} escaped {:.3} err {:.4} elements {}", e.emitted_lm, e.direct_received_lm, e.escaped_lm, e.relative_error, bake.mesh.elements.len());
        }
    }
}

#[test]
fn debug_bulb_point() {
    let mut b = Builder::default();
    let lamp = b.material(material("lamp", 0.0, 100.0, false));
    icosphere(&mut b, DVec3::ZERO, 0.05, lamp, 2);
    let scene = b.build();
    let settings = BakeSettings::preset(Quality::Draft);
    let mesh = lambert::mesh::Mesh::build(&scene, &lambert::mesh::MeshSettings { max_edge_m: 1.0, min_area_m2: 1e-9, max_depth: 4, crease_angle: 0.5 });
    let tris: Vec<[DVec3; 3]> = scene.triangles.iter().map(|t| t.positions).collect();
    let vis = lambert::visibility::Visibility::new(&tris, scene.diagonal(), 0).unwrap();
    let direct = lambert::direct::DirectLight::new(&mesh, &[], settings.direct);
    let area: f64 = tris.iter().map(|t| lambert::math::triangle_area(t[0], t[1], t[2])).sum();
    let r_eff = (area / (4.0 * std::f64::consts::PI)).sqrt();
    for d in [0.06, 0.1, 0.3, 0.5, 1.0, 2.0] {
        let (e, _) = direct.illuminance(&vis, DVec3::new(d, 0.0, 0.0), -DVec3::X, 1);
        let expected = std::f64::consts::PI * 100.0 * r_eff * r_eff / (d * d);
        println!("d {d}: E {:.4} expected {:.4} ratio {:.4}", e.x, expected, e.x / expected);
    }
}

#[test]
fn debug_bulb_split() {
    let mut b = Builder::default();
    let wall = b.material(material("wall", 0.0, 0.0, false));
    let lamp = b.material(material("lamp", 0.0, 100.0, false));
    b.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [wall; 6]);
    icosphere(&mut b, DVec3::new(2.0, 2.0, 2.0), 0.05, lamp, 2);
    let scene = b.build();
    let bake = run(&scene, &BakeSettings::preset(Quality::Draft), &[], 0, &Silent).unwrap();
    let mut by = [0.0f64; 2];
    let mut max_e = [0.0f64; 2];
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        let m = scene.triangles[bake.mesh.faces[e.face as usize].triangle as usize].material.0 as usize;
        by[m] += e.area_m2 * bake.direct_illuminance[i].x;
        max_e[m] = max_e[m].max(bake.direct_illuminance[i].x);
    }
    println!("received by wall {:.4} by lamp {:.4}; max E wall {:.3} lamp {:.3}", by[0], by[1], max_e[0], max_e[1]);
}
