//! Numerical stress: reflectance near 1, extreme scales, slivers, overlapping and touching
//! geometry, emission over nine decades. Nothing panics, nothing is NaN, energy balance holds,
//! and where a closed form exists (CIE 171:2006 test 5.8, Phi / (S (1 - rho))) the answer is
//! right.

mod common;
use common::*;
use lambert::math::{luminance, DVec3, Rgb};
use lambert::pipeline::{run, Bake, BakeSettings, Quality, Silent};
use lambert::scene::light::Light;
use std::f64::consts::PI;

fn bake_with(scene: &lambert::Scene, tolerance: f64, max_iterations: u32) -> Bake {
    let mut settings = BakeSettings::preset(Quality::Draft);
    settings.solve.tolerance = tolerance;
    settings.solve.max_iterations = max_iterations;
    run(scene, &settings, &[], 0, &Silent).expect("bake")
}

fn mean_illuminance(b: &Bake) -> f64 {
    let (mut area, mut flux) = (0.0, 0.0);
    for (i, e) in b.mesh.elements.iter().enumerate() {
        area += e.area_m2;
        flux += e.area_m2 * luminance(b.direct_illuminance[i] + b.indirect_illuminance[i]);
    }
    flux / area
}

fn all_finite(b: &Bake) -> bool {
    b.solution.reflected.iter().all(|x| x.is_finite())
        && b.direct_illuminance.iter().all(|x| x.is_finite())
        && b.baked.groups.iter().all(|g| {
            g.luminance.iter().flatten().all(|v| v.is_finite())
                && g.illuminance.iter().all(|v| v.is_finite())
        })
}

#[test]
fn high_reflectance_converges_to_the_closed_form() {
    // CIE 171 5.8 up to rho = 0.99 (0.999: `f32_storage_of_the_matrix_at_rho_0_999`): with the tolerance tight enough for the amplification
    // 1 / (1 - rho), the average is right within 0.5%.
    let mut v = Validation::new(
        "CIE 171 5.8 average at rho 0.9, 0.95, 0.99 (draft, tolerance 1e-4 (1 - rho))",
        "Phi / (S (1 - rho))",
        "lux",
        0.005,
    );
    for rho in [0.9, 0.95, 0.99] {
        let b = v.time(|| {
            bake_with(
                &point_source_cube(4.0, rho, 10_000.0),
                1e-4 * (1.0 - rho),
                100_000,
            )
        });
        assert!(
            b.solution.converged,
            "rho {rho}: residual {}",
            b.solution.residual
        );
        let expected = 10_000.0 / (96.0 * (1.0 - rho));
        v.check(format!("rho {rho}"), mean_illuminance(&b), expected);
        assert!(
            b.report.energy.relative_error < 0.005,
            "rho {rho}: {:?}",
            b.report.energy
        );
    }
    v.finish();
}

#[test]
fn a_solver_out_of_iterations_says_so() {
    // rho = 0.999 needs thousands of sweeps; with ten the solver must report it did not
    // converge, with its true residual, and the answer must fall short as truncated bounces
    // predict (biased low, never NaN).
    let b = bake_with(&point_source_cube(4.0, 0.999, 10_000.0), 1e-6, 10);
    assert!(!b.solution.converged);
    assert_eq!(b.solution.iterations, 10);
    assert!(b.solution.residual > 1e-6 && b.solution.residual.is_finite());
    assert!(all_finite(&b));
    let expected = 10_000.0 / (96.0 * 0.001);
    assert!(mean_illuminance(&b) < expected);
}

#[test]
fn millimetre_and_kilometre_scenes_agree_after_scaling() {
    // The same cube at 1 mm and 10 km: illuminance scales as 1 / size^2 for the same flux, so
    // E * size^2 must agree with the 1 m cube.
    let mut v = Validation::new(
        "The 5.8 cube (rho 0.5) at 1 mm and 10 km (draft)",
        "E size^2 of the 1 m cube",
        "lux m2",
        0.01,
    );
    let reference = mean_illuminance(&bake_with(
        &point_source_cube(1.0, 0.5, 100.0),
        1e-6,
        10_000,
    ));
    for size in [1e-3, 1e4] {
        let b = v.time(|| bake_with(&point_source_cube(size, 0.5, 100.0), 1e-6, 10_000));
        assert!(all_finite(&b), "size {size}");
        v.check(
            format!("size {size} m"),
            mean_illuminance(&b) * size * size,
            reference,
        );
        assert!(
            b.report.energy.relative_error < 0.005,
            "size {size}: {:?}",
            b.report.energy
        );
    }
    v.finish();
}

#[test]
fn slivers_overlaps_and_touching_lights() {
    let mut b = Builder::default();
    let wall = b.material(material("wall", 0.6, 0.0, false));
    let lamp = b.material(material("lamp", 0.0, 1000.0, false));
    b.closed_box(DVec3::ZERO, DVec3::new(3.0, 2.5, 3.0), [wall; 6]);
    // A floor rug of 200 slivers, 3 m by 1.5 cm each, lying 1 mm above the floor.
    let rug = b.material(material("rug", 0.3, 0.0, false));
    for k in 0..200 {
        let z0 = 0.015 * k as f64;
        let (a, c) = (
            DVec3::new(0.0, 0.001, z0),
            DVec3::new(3.0, 0.001, z0 + 0.015),
        );
        b.triangle([a, DVec3::new(a.x, a.y, c.z), c], rug);
        b.triangle([a, c, DVec3::new(c.x, a.y, a.z)], rug);
    }
    // Two coplanar boards that overlap by half.
    let board = b.material(material("board", 0.5, 0.0, false));
    for x0 in [0.5, 1.0] {
        b.quad(
            DVec3::new(x0, 1.0, 0.5),
            DVec3::new(x0, 1.0, 1.5),
            DVec3::new(x0 + 1.0, 1.0, 1.5),
            DVec3::new(x0 + 1.0, 1.0, 0.5),
            board,
        );
    }
    // A luminous panel flush with the ceiling (touching it) and a point light on a wall.
    let y = 2.5 - 1e-9;
    b.quad(
        DVec3::new(1.0, y, 1.0),
        DVec3::new(2.0, y, 1.0),
        DVec3::new(2.0, y, 2.0),
        DVec3::new(1.0, y, 2.0),
        lamp,
    );
    b.light(Light::Point {
        position: DVec3::new(0.0, 1.5, 1.5),
        intensity_cd: Rgb::splat(50.0),
    });
    let scene = b.build();
    let bk = bake_with(&scene, 1e-6, 10_000);
    assert!(all_finite(&bk));
    assert!(
        bk.report.energy.relative_error < 0.01,
        "{:?}",
        bk.report.energy
    );
}

#[test]
fn emission_over_nine_decades_is_linear() {
    // Two panels of 1e-3 and 1e6 cd/m2 in one room; the solve is linear in emission, so
    // scaling all emission by 1000 scales every result by 1000, and the faint panel's light is
    // not lost next to the bright one.
    let build = |k: f64| {
        let mut b = Builder::default();
        let wall = b.material(material("wall", 0.5, 0.0, false));
        let faint = b.material(material("faint", 0.0, 1e-3 * k, false));
        let bright = b.material(material("bright", 0.0, 1e6 * k, false));
        b.closed_box(DVec3::ZERO, DVec3::splat(2.0), [wall; 6]);
        let y = 1.999;
        b.quad(
            DVec3::new(0.2, y, 0.2),
            DVec3::new(0.6, y, 0.2),
            DVec3::new(0.6, y, 0.6),
            DVec3::new(0.2, y, 0.6),
            faint,
        );
        b.quad(
            DVec3::new(1.4, y, 1.4),
            DVec3::new(1.8, y, 1.4),
            DVec3::new(1.8, y, 1.8),
            DVec3::new(1.4, y, 1.8),
            bright,
        );
        b.build()
    };
    let mut v = Validation::new(
        "Emission 1e-3 and 1e6 cd/m2 in one room, all scaled by 1000 (draft)",
        "linearity: 1000 x the unscaled result",
        "lux",
        1e-6,
    );
    let (one, thousand) = v.time(|| {
        (
            bake_with(&build(1.0), 1e-8, 10_000),
            bake_with(&build(1e3), 1e-8, 10_000),
        )
    });
    assert!(all_finite(&one) && all_finite(&thousand));
    let (a, b) = (mean_illuminance(&one), mean_illuminance(&thousand));
    v.check("mean", b, 1e3 * a);
    assert!(one.report.energy.relative_error < 0.005);
    v.finish();
}

#[test]
fn f32_storage_of_the_matrix_at_rho_0_999() {
    // The matrix is stored in f32 (half the memory of f64); the solver's sums are f64. At
    // rho = 0.999 each bounce keeps 99.9% of the light, so the answer amplifies a closure
    // error delta of the rows by rho / (1 - rho) = 999: a 1e-5 error in the rows would cost
    // 1%. Measured here (draft cube of CIE 171 5.8): the stored rows close within 7.5e-7, the
    // converged mean is the closed form Phi / (S (1 - rho)) within 3e-7, and Gauss-Seidel with
    // every sum in f32 instead lands within 5e-6 of it: rows of about a hundred links are
    // short sums. f64 is kept where sums are long (energy balance and summaries over 1e5 to
    // 1e6 elements, residual norms), not for the rows.
    let rho = 0.999;
    let mut v = Validation::new(
        "CIE 171 5.8 average at rho 0.999, f32 matrix, f64 and f32 sweeps (draft)",
        "Phi / (S (1 - rho))",
        "lux",
        1e-4,
    );
    let b = v.time(|| bake_with(&point_source_cube(4.0, rho, 10_000.0), 1e-7, 400_000));
    assert!(b.solution.converged, "residual {}", b.solution.residual);
    let expected = 10_000.0 / (96.0 * (1.0 - rho));
    let mean = mean_illuminance(&b);
    println!(
        "rho 0.999: mean {mean:.2} lux, closed form {expected:.2} lux, {} sweeps",
        b.solution.iterations
    );
    v.check("f64 sweeps", mean, expected);
    let f = &b.form_factors.transport.expand();
    let mut worst: f64 = 0.0;
    let mut worst_f32: f64 = 0.0;
    for row in f.outer_iterator() {
        let s64: f64 = row.data().iter().map(|&v| v as f64).sum();
        let s32: f32 = row.data().iter().sum();
        worst = worst.max((1.0 - s64).abs());
        worst_f32 = worst_f32.max((s64 - s32 as f64).abs());
    }
    println!("closure: max |1 - row sum| {worst:.2e}; f32 summation adds up to {worst_f32:.2e}");
    assert!(worst < 1e-5, "{worst}");
    // Gauss-Seidel in f32 on the same f32 matrix and sources, photometric channel only.
    let n = f.rows();
    let source: Vec<f32> = (0..n)
        .map(|i| (lambert::math::luminance(b.direct_illuminance[i]) * rho / PI) as f32)
        .collect();
    let mut x = source.clone();
    for _ in 0..b.solution.iterations {
        for i in 0..n {
            let row = f.outer_view(i).unwrap();
            let mut sum = 0.0f32;
            for (&j, &v) in row.indices().iter().zip(row.data()) {
                sum += v * x[j as usize];
            }
            x[i] = source[i] + rho as f32 * sum;
        }
    }
    let area: f64 = b.mesh.elements.iter().map(|e| e.area_m2).sum();
    // Total illuminance = direct + pi L_reflected / rho (inter-reflected incident light).
    let mean32: f64 = b
        .mesh
        .elements
        .iter()
        .enumerate()
        .map(|(i, e)| e.area_m2 * (x[i] as f64 * PI / rho))
        .sum::<f64>()
        / area;
    println!(
        "the same sweeps accumulated in f32: mean {mean32:.2} lux ({:+.2e})",
        (mean32 - expected) / expected
    );
    v.check("f32 sweeps", mean32, expected);
    v.finish();
}
