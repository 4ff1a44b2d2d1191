//! Hierarchical radiosity (`radiosity::hierarchy`): links between clusters of elements must
//! transport light as the element-to-element links they stand for, with reciprocity and
//! closure holding across levels.

mod common;

use common::uniform_box;
use lambert::math::Rgb;
use lambert::pipeline::{run, BakeSettings, Quality, Silent};
use std::path::Path;

#[test]
fn links_across_levels_are_reciprocal_and_closed() {
    // Reference: in a closed room every row of F sums to 1 and A_i F_ij = A_j F_ji for every
    // pair (the summation relation and reciprocity, e.g. Cohen and Wallace 1993, sec. 4.2).
    // The operator applies links between clusters to every pair of elements under them, so
    // the leaf-level matrix it equals is expanded and checked pair by pair. Symmetric links and
    // symmetric scales make reciprocity exact up to f32 rounding; closure holds to the
    // balancing's stopping point.
    let mut scene = uniform_box(1.0, 0.5, 0.0);
    scene.materials[0].emission = Rgb::splat(1.0);
    let b = run(
        &scene,
        &BakeSettings::preset(Quality::Draft),
        &[],
        0,
        &Silent,
    )
    .expect("bake");
    let stats = &b.form_factors.stats;
    assert!(
        stats.cluster_links > stats.links / 4,
        "the cube's far pairs go through clusters: {} of {} links",
        stats.cluster_links,
        stats.links
    );
    let f = b.form_factors.transport.expand();
    let areas: Vec<f64> = b.mesh.elements.iter().map(|e| e.area_m2).collect();
    let mut worst_closure: f64 = 0.0;
    let mut worst_reciprocity: f64 = 0.0;
    for (i, row) in f.outer_iterator().enumerate() {
        let sum: f64 = row.data().iter().map(|&v| v as f64).sum();
        worst_closure = worst_closure.max((sum - 1.0).abs());
        for (j, &v) in row.iter() {
            let back = f.get(j, i).copied().unwrap_or(0.0) as f64;
            let (aij, aji) = (areas[i] * v as f64, areas[j] * back);
            worst_reciprocity = worst_reciprocity.max((aij - aji).abs() / aij.max(aji));
        }
    }
    println!(
        "{} elements, {} links ({} with clusters): worst |1 - row sum| {worst_closure:.1e}, \
         worst reciprocity {worst_reciprocity:.1e}",
        areas.len(),
        stats.links,
        stats.cluster_links
    );
    assert!(worst_closure < 1e-4, "closure {worst_closure}");
    assert!(worst_reciprocity < 1e-4, "reciprocity {worst_reciprocity}");
    // The many-column operator (the annual run's per-source gather) is the same `F`, column by
    // column, up to f32 rounding.
    let t = &b.form_factors.transport;
    let columns = 3;
    let x: Vec<f32> = (0..t.len() * columns)
        .map(|k| ((k * 7919) % 101) as f32 / 100.0)
        .collect();
    let many = t.apply_columns(&x, columns);
    for m in 0..columns {
        let one: Vec<f64> = (0..t.len()).map(|l| x[l * columns + m] as f64).collect();
        for (l, v) in t.apply(&one).iter().enumerate() {
            let w = many[l * columns + m] as f64;
            assert!(
                (w - v).abs() <= 1e-5 * v.abs().max(1.0),
                "column {m}, leaf {l}: {w} vs {v}"
            );
        }
    }
}

#[test]
fn clusters_cut_links_and_keep_the_light() {
    // Reference: the same bake with every link between two elements (`link_share` 0, the
    // element-to-element form factors the clusters stand for), same rays and mesh. Clusters
    // must carry the same light with far fewer links: the sensors of the shipped simple room
    // within 1.5% (their noise between seeds is about 1%), the mean illuminance within 0.5%, and
    // the energy balanced as before.
    let imported =
        lambert::io::gltf::import(Path::new("models/simple_room.gltf"), &Default::default())
            .expect("models/simple_room.gltf");
    let sensors = lambert::io::points::read(Path::new("models/simple_room.pts")).expect("points");
    let settings = BakeSettings::preset(Quality::Medium);
    let mut flat = settings.clone();
    flat.form_factors.link_share = 0.0;
    let h = run(&imported.scene, &settings, &sensors, 0, &Silent).expect("bake");
    let e = run(&imported.scene, &flat, &sensors, 0, &Silent).expect("element-to-element bake");
    let (hl, el) = (h.form_factors.stats.links, e.form_factors.stats.links);
    println!(
        "links: {hl} with clusters ({} of them to or from one), {el} element to element",
        h.form_factors.stats.cluster_links
    );
    assert_eq!(e.form_factors.stats.cluster_links, 0);
    assert!(hl * 2 < el, "{hl} links against {el}");
    for (k, (a, b)) in h.readings.iter().zip(&e.readings).enumerate() {
        let d = (a.illuminance_lux - b.illuminance_lux).abs() / b.illuminance_lux;
        assert!(
            d < 0.015,
            "sensor {k}: {} against {} lux",
            a.illuminance_lux,
            b.illuminance_lux
        );
    }
    let (mh, me) = (h.report.illuminance.mean_lux, e.report.illuminance.mean_lux);
    assert!((mh - me).abs() / me < 0.005, "mean {mh} against {me} lux");
    assert!(
        h.report.energy.relative_error.abs() < 1e-3,
        "{:?}",
        h.report.energy
    );
}
