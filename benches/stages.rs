//! Stage benchmarks (criterion): Embree ray throughput, form-factor rows, both solvers, on the
//! project's Cornell box (models/cornell_box.gltf, from the published measurements) at draft
//! quality. Inputs are built outside the timed closures from the
//! fixed seed; throughput is reported in rays or rows.
//!
//! `cargo bench --bench stages`

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use lambert::math::{cosine_direction, hash_offset, r2_point, DVec3};
use lambert::pipeline::{run, BakeSettings, Quality, Silent};
use lambert::radiosity::solve::{self, SolverKind, System};
use std::path::Path;

fn cornell() -> (lambert::Scene, lambert::Bake) {
    let imported = lambert::import(Path::new("models/cornell_box.gltf"), &Default::default())
        .expect("models/cornell_box.gltf");
    let bake = run(
        &imported.scene,
        &BakeSettings::preset(Quality::Draft),
        &[],
        0,
        &Silent,
    )
    .expect("bake");
    (imported.scene, bake)
}

fn visibility(c: &mut Criterion) {
    let (_, bake) = cornell();
    let vis = &bake.visibility;
    let n = 100_000u32;
    let origins: Vec<(DVec3, DVec3)> = (0..n)
        .map(|k| {
            let e = &bake.mesh.elements[(k as usize * 7919) % bake.mesh.elements.len()];
            let (a, b) = r2_point(k, hash_offset(3));
            (
                vis.offset(e.centroid, e.normal),
                cosine_direction(e.normal, a, b),
            )
        })
        .collect();
    let mut group = c.benchmark_group("visibility");
    group.throughput(Throughput::Elements(n as u64));
    group.bench_function("closest hit, cosine rays", |b| {
        b.iter(|| {
            origins
                .iter()
                .filter(|(o, d)| vis.intersect(*o, *d).is_some())
                .count()
        })
    });
    group.bench_function("occlusion, element to element", |b| {
        b.iter(|| {
            origins
                .windows(2)
                .filter(|w| vis.occluded(w[0].0, w[1].0))
                .count()
        })
    });
    group.finish();
}

fn form_factors(c: &mut Criterion) {
    let (_, bake) = cornell();
    let settings = BakeSettings::preset(Quality::Draft);
    let mut group = c.benchmark_group("form factors");
    group.sample_size(10);
    group.throughput(Throughput::Elements(bake.mesh.elements.len() as u64));
    group.bench_function("all rows, draft", |b| {
        b.iter(|| {
            lambert::radiosity::form_factor::compute(
                &bake.mesh,
                &bake.visibility,
                &lambert::radiosity::form_factor::ray_budget(
                    &bake.mesh,
                    &bake.direct_illuminance,
                    &settings.form_factors,
                ),
                &bake.direct_illuminance,
                &settings.form_factors,
                &|_| {},
            )
            .stats
            .links
        })
    });
    group.finish();
}

fn solvers(c: &mut Criterion) {
    let (_, bake) = cornell();
    let areas: Vec<f64> = bake.mesh.elements.iter().map(|e| e.area_m2).collect();
    let reflectance: Vec<_> = bake.mesh.elements.iter().map(|e| e.reflectance).collect();
    let source: Vec<_> = bake
        .direct_illuminance
        .iter()
        .zip(&reflectance)
        .map(|(e, r)| *r * *e / std::f64::consts::PI)
        .collect();
    let system = System {
        transport: &bake.form_factors.transport,
        reflectance: &reflectance,
        source: &source,
        areas: &areas,
    };
    let settings = solve::SolveSettings {
        tolerance: 1e-6,
        max_iterations: 10_000,
    };
    let mut group = c.benchmark_group("solve to 1e-6");
    for kind in [SolverKind::GaussSeidel, SolverKind::Progressive] {
        group.bench_function(format!("{kind:?}"), |b| {
            b.iter(|| solve::solve(&system, kind, &settings).residual)
        });
    }
    group.finish();
}

criterion_group!(benches, visibility, form_factors, solvers);
criterion_main!(benches);
