//! Physics of the whole bake against known answers: closure and reciprocity, the furnace test,
//! the CIE 171:2006 test 5.8 closed form for inter-reflection, solver agreement and energy
//! balance. Each test says where its reference comes from.

// The references index walls and patches by number, as their derivations do.
#![allow(clippy::needless_range_loop)]

mod common;
use common::*;
use lambert::math::{luminance, DVec3, Rgb};
use lambert::pipeline::{run, Bake, BakeSettings, Quality, Silent};
use lambert::radiosity::solve::SolverKind;
use lambert::scene::light::Light;
use std::f64::consts::PI;

fn bake(scene: &lambert::Scene, quality: Quality, solver: SolverKind, tolerance: f64) -> Bake {
    let mut settings = BakeSettings::preset(quality);
    settings.solver = solver;
    settings.solve.tolerance = tolerance;
    run(scene, &settings, &[], 0, &Silent).expect("bake")
}

/// Wall of an element in `uniform_box`: its normal picks the wall.
fn wall_of(n: DVec3) -> usize {
    let a = n.abs();
    let axis = if a.x > a.y && a.x > a.z {
        0
    } else if a.y > a.z {
        1
    } else {
        2
    };
    2 * axis + (n[axis] < 0.0) as usize
}

#[test]
fn closed_box_rows_sum_to_one_and_pairs_are_reciprocal() {
    // Closure: in a closed room every row of F sums to 1. Reciprocity: A_i F_ij = A_j F_ji.
    // Wall to wall, the cube's factors are Howell's: opposite 0.199825 (C-11), adjacent
    // 0.200044 (C-14).
    let scene = uniform_box(1.0, 0.5, 0.0);
    let mut scene = scene;
    scene.materials[0].emission = Rgb::splat(1.0);
    let mut v = Validation::new(
        "Closed unit cube, wall-to-wall factors of the bake's matrix (medium)",
        "Howell C-11 0.199825 (opposite), C-14 0.200044 (adjacent)",
        "",
        0.01,
    );
    let b = v.time(|| bake(&scene, Quality::Medium, SolverKind::GaussSeidel, 1e-6));
    let f = &b.form_factors.transport.expand();
    let areas: Vec<f64> = b.mesh.elements.iter().map(|e| e.area_m2).collect();
    let mut wall_flux = [[0.0f64; 6]; 6];
    let mut wall_area = [0.0f64; 6];
    for (i, row) in f.outer_iterator().enumerate() {
        let sum: f64 = row.data().iter().map(|&v| v as f64).sum();
        assert!((sum - 1.0).abs() < 0.01, "row {i} sums to {sum}");
        let wi = wall_of(b.mesh.elements[i].normal);
        wall_area[wi] += areas[i];
        for (j, &v) in row.iter() {
            wall_flux[wi][wall_of(b.mesh.elements[j].normal)] += areas[i] * v as f64;
            let back = f.get(j, i).copied().unwrap_or(0.0) as f64;
            let (aij, aji) = (areas[i] * v as f64, areas[j] * back);
            assert!(
                (aij - aji).abs() <= 0.01 * aij.max(aji),
                "A_i F_ij {aij} vs A_j F_ji {aji}"
            );
        }
    }
    for wi in 0..6 {
        for wj in 0..6 {
            let factor = wall_flux[wi][wj] / wall_area[wi];
            let expected = if wi == wj {
                0.0
            } else if wi / 2 == wj / 2 {
                0.199825
            } else {
                0.200044
            };
            v.check(format!("F(wall {wi} -> wall {wj})"), factor, expected);
        }
    }
    v.finish();
}

#[test]
fn furnace_radiosity_is_one_everywhere() {
    // Closed box, reflectance 0.5, emission 0.5: L = 0.5 + 0.5 * 1 = 1 at every element
    // (the furnace test), with either solver.
    let scene = uniform_box(2.0, 0.5, 0.5);
    let mut v = Validation::new(
        "Furnace: closed box, rho 0.5, emission 0.5, both solvers (draft)",
        "L = 1 at every element and baked vertex",
        "cd/m2",
        0.01,
    );
    for solver in [SolverKind::GaussSeidel, SolverKind::Progressive] {
        let b = v.time(|| bake(&scene, Quality::Draft, solver, 1e-6));
        for (i, (e, x)) in b
            .mesh
            .elements
            .iter()
            .zip(&b.solution.reflected)
            .enumerate()
        {
            let l = e.emission + *x;
            for c in l.to_array() {
                v.check(format!("{solver:?} element {i}"), c, 1.0);
            }
        }
        // The baked vertices say the same.
        for g in &b.baked.groups {
            for l in &g.luminance {
                v.check(format!("{solver:?} vertex"), l[0] as f64, 1.0);
            }
        }
    }
    v.finish();
}

#[test]
fn viewer_error_vanishes_in_the_furnace() {
    // In the furnace every surface point reads E = pi (L = 1 everywhere), so what a viewer
    // interpolates is exact: the bake's own viewer error must be nothing but the readings' noise.
    let scene = uniform_box(2.0, 0.5, 0.5);
    let start = std::time::Instant::now();
    let b = bake(&scene, Quality::Draft, SolverKind::GaussSeidel, 1e-6);
    let seconds = start.elapsed().as_secs_f64();
    let e = b.report.viewer_error.as_ref().expect("measured");
    assert!(e.points >= 190 && e.hidden_points == 0, "{e:?}");
    assert!(e.max < 0.005, "{e:?}");
    validation_row(
        "Viewer error in the furnace (draft): interpolated bake against exact readings",
        "E = pi at every surface point",
        &format!("{} points", e.points),
        &format!(
            "RMS {:.1e}, P95 {:.1e}, max {:.1e} (tolerance 0.5%)",
            e.rms, e.p95, e.max
        ),
        seconds,
    );
}

/// A 4 m cube, reflectance rho, an isotropic point source of `flux` lm at its centre.
fn cie_5_8_cube(rho: f64, flux: f64) -> lambert::Scene {
    point_source_cube(4.0, rho, flux)
}

#[test]
fn cie_171_test_5_8_average_illuminance() {
    // CIE 171:2006 test 5.8: closed 4 m cube, isotropic 10 000 lm source at its centre,
    // uniform reflectance rho. Every bounce lands somewhere, so the area-average total
    // illuminance is exactly Phi / (S (1 - rho)), S = 96 m2. Issue 3: within 0.5% at every rho
    // from 0.05 to 0.95 (0.99 and 0.999 are in tests/stress.rs). Lambert meets it to rounding
    // (measured 1e-6 %): the matrix rows are closed and the direct flux sums to Phi, so this
    // average checks conservation; discretisation error is measured pointwise below.
    let mut v = Validation::new(
        "CIE 171 5.8 area average, rho 0.05 to 0.95 (draft)",
        "Phi / (S (1 - rho))",
        "lux",
        0.005,
    );
    for rho in [0.05, 0.2, 0.5, 0.8, 0.9, 0.95] {
        let b = v.time(|| {
            bake(
                &cie_5_8_cube(rho, 10_000.0),
                Quality::Draft,
                SolverKind::GaussSeidel,
                1e-7,
            )
        });
        let (mut area, mut flux) = (0.0, 0.0);
        for (i, e) in b.mesh.elements.iter().enumerate() {
            area += e.area_m2;
            flux += e.area_m2 * luminance(b.direct_illuminance[i] + b.indirect_illuminance[i]);
        }
        let expected = 10_000.0 / (96.0 * (1.0 - rho));
        v.check(format!("rho {rho}"), flux / area, expected);
        // The baked file's summary integrates the same light.
        assert!(
            rel(b.report.illuminance.mean_lux, expected) < 0.01,
            "rho {rho}: baked mean {}",
            b.report.illuminance.mean_lux
        );
    }
    v.finish();
}

#[test]
fn point_light_direct_illuminance_is_inverse_square() {
    // Directly under an isotropic point source of I cd at height h: E = I / h^2.
    let mut v = Validation::new(
        "Point source 100 cd, 2 m above the floor (draft)",
        "E = I / h^2",
        "lux",
        1e-9,
    );
    let b = v.time(|| {
        bake(
            &cie_5_8_cube(0.0, 4.0 * PI * 100.0),
            Quality::Draft,
            SolverKind::GaussSeidel,
            1e-6,
        )
    });
    let sensors = [lambert::radiosity::sensors::Sensor {
        position: DVec3::new(2.0, 0.0, 2.0),
        direction: DVec3::Y,
    }];
    let readings = common::readings(&b, &b.direct, &sensors, 1024, 1);
    v.check("under the source", readings[0].illuminance_lux, 100.0 / 4.0);
    v.finish();
}

#[test]
fn solvers_agree_on_the_cornell_box() {
    // Gauss-Seidel and progressive refinement solve the same system: run both well below the
    // default tolerance 1e-4 and they must agree within it (area-weighted relative L1).
    let imported = lambert::import(
        std::path::Path::new("models/cornell_box.gltf"),
        &Default::default(),
    )
    .expect("the Cornell box (models/make_models.py)");
    let gs = bake(
        &imported.scene,
        Quality::Draft,
        SolverKind::GaussSeidel,
        1e-7,
    );
    let pr = bake(
        &imported.scene,
        Quality::Draft,
        SolverKind::Progressive,
        1e-7,
    );
    assert!(gs.solution.converged && pr.solution.converged);
    let (mut diff, mut norm) = (0.0, 0.0);
    for (i, e) in gs.mesh.elements.iter().enumerate() {
        let (a, b) = (gs.solution.reflected[i], pr.solution.reflected[i]);
        diff += e.area_m2 * (a - b).abs().element_sum();
        norm += e.area_m2 * a.abs().element_sum();
    }
    assert!(diff / norm < 1e-4, "relative difference {}", diff / norm);
    // The residual history falls and ends at the reported residual.
    let h = &gs.solution.history;
    assert!(h
        .windows(2)
        .all(|w| w[1].residual <= w[0].residual * 1.0001));
    assert_eq!(h.last().unwrap().residual, gs.solution.residual);
}

#[test]
fn energy_balance_holds() {
    // Emitted = absorbed + escaped (+ lost on backs of one-sided surfaces), within 0.5%: an
    // open box (the Cornell box, its front is open), a closed box with a point light and
    // a spot light.
    let imported = lambert::import(
        std::path::Path::new("models/cornell_box.gltf"),
        &Default::default(),
    )
    .expect("the Cornell box (models/make_models.py)");
    let mut scenes = vec![("cornell", imported.scene)];
    scenes.push(("cube with point", cie_5_8_cube(0.6, 1000.0)));
    let mut spot = uniform_box(3.0, 0.7, 0.0);
    spot.lights.push(Light::Spot {
        position: DVec3::new(1.5, 2.9, 1.5),
        direction: DVec3::new(0.3, -1.0, 0.1).normalize(),
        intensity_cd: Rgb::new(500.0, 400.0, 300.0),
        inner_cone: 0.3,
        outer_cone: 0.6,
    });
    scenes.push(("cube with spot", spot));
    let (mut worst, mut seconds) = (0.0f64, 0.0);
    for (name, scene) in scenes {
        for quality in [Quality::Draft, Quality::Medium] {
            let start = std::time::Instant::now();
            let b = bake(&scene, quality, SolverKind::GaussSeidel, 1e-6);
            seconds += start.elapsed().as_secs_f64();
            let e = &b.report.energy;
            assert!(e.relative_error < 0.005, "{name} {quality:?}: {e:?}");
            assert!(e.emitted_lm > 0.0 && e.absorbed_lm > 0.0);
            worst = worst.max(e.relative_error);
        }
    }
    validation_row(
        "CIE 171 5.4 flux conservation: Cornell box (open), cube with point, cube with spot",
        "emitted = absorbed + escaped",
        "6 bakes (draft and medium)",
        &format!("worst {:.4}% (tolerance 0.5%)", 100.0 * worst),
        seconds,
    );
}

#[test]
fn refinement_follows_shadows_not_smooth_light() {
    // A block under a point light. Without the conforming split, adaptive refinement splits
    // the elements along its shadow on the floor (as it does for area sources' penumbrae), and
    // the smoothly lit floor far from it stays coarse. With it (the default), the shadow line
    // is an edge of the mesh and no floor element straddles it.
    let mut b = Builder::default();
    let wall = b.material(material("wall", 0.5, 0.0, false));
    b.closed_box(DVec3::ZERO, DVec3::new(6.0, 3.0, 6.0), [wall; 6]);
    let block = b.material(material("block", 0.5, 0.0, false));
    let (lo, hi) = (DVec3::new(2.5, 0.0, 2.5), DVec3::new(3.5, 1.0, 3.5));
    // Top of the block, facing up.
    b.quad(
        DVec3::new(lo.x, hi.y, lo.z),
        DVec3::new(lo.x, hi.y, hi.z),
        DVec3::new(hi.x, hi.y, hi.z),
        DVec3::new(hi.x, hi.y, lo.z),
        block,
    );
    b.light(Light::Point {
        position: DVec3::new(3.0, 2.8, 3.0),
        intensity_cd: Rgb::splat(100.0),
    });
    let scene = b.build();
    let mut settings = BakeSettings::preset(Quality::Medium);
    settings.contact_tolerance_share = 0.0;
    let bk = run(&scene, &settings, &[], 0, &Silent).expect("bake");
    let floor: Vec<&lambert::radiosity::mesh::Element> = bk
        .mesh
        .elements
        .iter()
        .filter(|e| e.normal.y > 0.9 && e.centroid.y < 0.01)
        .collect();
    let near_shadow_edge = |e: &&lambert::radiosity::mesh::Element| {
        // The shadow of the block's edge x = 2.5 on the floor: from the light at height 2.8
        // through height 1.0 it falls at 3.0 - 0.5 * 2.8 / 1.8 = 2.222.
        (e.centroid.x - 2.222).abs() < 0.2 && (e.centroid.z - 3.0).abs() < 0.5
    };
    let far_corner =
        |e: &&lambert::radiosity::mesh::Element| e.centroid.x > 5.0 && e.centroid.z > 5.0;
    let mean_area = |f: &dyn Fn(&&lambert::radiosity::mesh::Element) -> bool| {
        let v: Vec<f64> = floor.iter().filter(|e| f(e)).map(|e| e.area_m2).collect();
        v.iter().sum::<f64>() / v.len().max(1) as f64
    };
    let (edge, corner) = (mean_area(&near_shadow_edge), mean_area(&far_corner));
    assert!(edge > 0.0 && corner > 0.0);
    assert!(
        edge * 8.0 < corner,
        "elements at the shadow edge {edge} m2, in the far corner {corner} m2"
    );
    // Conforming: the shadow of the edge x = 2.5 (z from 2.5 to 3.5 on the block, from
    // 2.222 to 3.778 on the floor) runs along element edges.
    let conformed = bake(&scene, Quality::Medium, SolverKind::GaussSeidel, 1e-4);
    for e in conformed
        .mesh
        .elements
        .iter()
        .filter(|e| e.normal.y > 0.9 && e.centroid.y < 0.01)
    {
        let xs = e.corners.map(|c| c.x - 2.2222);
        let zs = e.corners.map(|c| c.z);
        let across = xs.iter().any(|&x| x < -1e-4) && xs.iter().any(|&x| x > 1e-4);
        let within = zs.iter().all(|&z| z > 2.3 && z < 3.7);
        assert!(
            !(across && within),
            "a floor element straddles the shadow: {:?}",
            e.corners
        );
    }
}

#[test]
fn iterative_solvers_match_a_dense_direct_solve() {
    // Reference: the same system (I - R F) x = b solved by LU decomposition (nalgebra), on a
    // scene small enough for a dense matrix: the project's closed box at draft quality.
    let imported = lambert::import(
        std::path::Path::new("models/closed_box.gltf"),
        &Default::default(),
    )
    .expect("models/closed_box.gltf");
    for solver in [SolverKind::GaussSeidel, SolverKind::Progressive] {
        let b = bake(&imported.scene, Quality::Draft, solver, 1e-9);
        let n = b.mesh.elements.len();
        assert!(n < 3000, "{n} elements is too many for the dense reference");
        let f = &b.form_factors.transport.expand();
        for channel in 0..3 {
            let mut a = nalgebra::DMatrix::<f64>::identity(n, n);
            let mut rhs = nalgebra::DVector::<f64>::zeros(n);
            for (i, row) in f.outer_iterator().enumerate() {
                let r = b.mesh.elements[i].reflectance[channel];
                for (j, &v) in row.iter() {
                    a[(i, j)] -= r * v as f64;
                }
                rhs[i] = r * b.direct_illuminance[i][channel] / PI;
            }
            let x = a.lu().solve(&rhs).expect("non-singular");
            for i in 0..n {
                let got = b.solution.reflected[i][channel];
                assert!(
                    (got - x[i]).abs() <= 1e-6 * x.amax(),
                    "{solver:?} element {i}: {got} vs {}",
                    x[i]
                );
            }
        }
    }
}

#[test]
fn energy_balance_holds_in_a_furnished_office() {
    // A room as users bake them: double-sided everywhere, furniture touching floor and walls,
    // inconsistent winding, two luminaires and a 320-triangle lamp bulb (see
    // common::furnished_office). Emitted = absorbed + escaped + lost on backs, within 0.5%, for
    // the whole bake and for the direct stage alone.
    let scene = common::furnished_office();
    let (mut worst, mut worst_direct, mut seconds) = (0.0f64, 0.0f64, 0.0);
    for quality in [Quality::Draft, Quality::Medium] {
        let start = std::time::Instant::now();
        let b = bake(&scene, quality, SolverKind::GaussSeidel, 1e-4);
        seconds += start.elapsed().as_secs_f64();
        let e = &b.report.energy;
        assert!(e.relative_error < 0.005, "{quality:?}: {e:?}");
        assert!(e.direct_relative_error < 0.005, "{quality:?}: {e:?}");
        worst = worst.max(e.relative_error);
        worst_direct = worst_direct.max(e.direct_relative_error);
    }
    validation_row(
        "Flux conservation in a furnished office (528 triangles, double-sided, 322 emitters)",
        "emitted = absorbed + escaped",
        "draft and medium",
        &format!(
            "worst {:.3}%, direct stage {:.3}% (tolerance 0.5%)",
            100.0 * worst,
            100.0 * worst_direct
        ),
        seconds,
    );
}

/// Solid angle of the planar quad `p` seen from `x`: two triangles by Van Oosterom and
/// Strackee (1983).
fn quad_solid_angle(x: DVec3, p: &[DVec3; 4]) -> f64 {
    let tri = |a: DVec3, b: DVec3, c: DVec3| {
        let (a, b, c) = (a - x, b - x, c - x);
        let (la, lb, lc) = (a.length(), b.length(), c.length());
        2.0 * a
            .dot(b.cross(c))
            .abs()
            .atan2(la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la)
    };
    tri(p[0], p[1], p[2]) + tri(p[0], p[2], p[3])
}

/// Converged reference for CIE 171 5.8 at points: the cube's radiosity on an n x n grid per
/// face with the cube's symmetry folded in (the source at the centre makes every face's light
/// the same function, itself symmetric under the square's 8 symmetries, so one face's n^2
/// unknowns serve all six). Patch-to-patch factors by the contour integral from the receiving
/// patch's centre; direct light per patch exact (the solid angle the patch subtends at the
/// source, times I, over its area); Gauss-Seidel to 1e-12. Returns a function giving the total
/// illuminance at a point on a face (direct exact, inter-reflected as the sum over all patches
/// of pi B_j F(x -> j)).
fn cube_reference(size: f64, rho: f64, flux: f64, n: usize) -> impl Fn(DVec3, DVec3) -> f64 {
    let intensity = flux / (4.0 * PI);
    let source = DVec3::splat(size / 2.0);
    // Face f: a point of the cube surface from (u, v) in [0, size]^2, and its inward normal.
    let faces: [(DVec3, DVec3, DVec3, DVec3); 6] = [
        (DVec3::ZERO, DVec3::X, DVec3::Z, DVec3::Y),
        (DVec3::new(0.0, size, 0.0), DVec3::X, DVec3::Z, -DVec3::Y),
        (DVec3::ZERO, DVec3::Y, DVec3::Z, DVec3::X),
        (DVec3::new(size, 0.0, 0.0), DVec3::Y, DVec3::Z, -DVec3::X),
        (DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z),
        (DVec3::new(0.0, 0.0, size), DVec3::X, DVec3::Y, -DVec3::Z),
    ];
    let h = size / n as f64;
    let quad = move |f: usize, a: usize, b: usize| {
        let (o, u, v, _) = faces[f];
        let p = |i: f64, j: f64| o + u * (i * h) + v * (j * h);
        let (i, j) = (a as f64, b as f64);
        [p(i, j), p(i + 1.0, j), p(i + 1.0, j + 1.0), p(i, j + 1.0)]
    };
    let centre = |q: &[DVec3; 4]| (q[0] + q[1] + q[2] + q[3]) / 4.0;
    let m = n * n;
    // Folded factors from patch i of face 0 to patch j of every other face.
    let mut fold = vec![0.0f64; m * m];
    let x_normal = faces[0].3;
    for i in 0..m {
        let x = centre(&quad(0, i % n, i / n));
        for f in 1..6 {
            for j in 0..m {
                fold[i * m + j] += contour_factor(x, x_normal, &quad(f, j % n, j / n));
            }
        }
    }
    let direct: Vec<f64> = (0..m)
        .map(|i| {
            let q = quad(0, i % n, i / n);
            intensity * quad_solid_angle(source, &q) / (h * h)
        })
        .collect();
    let mut b: Vec<f64> = direct.iter().map(|e| rho * e / PI).collect();
    for _ in 0..100_000 {
        let mut change: f64 = 0.0;
        for i in 0..m {
            let gathered: f64 = (0..m).map(|j| fold[i * m + j] * b[j]).sum();
            let next = rho * direct[i] / PI + rho * gathered;
            change = change.max((next - b[i]).abs() / next);
            b[i] = next;
        }
        if change < 1e-12 {
            break;
        }
    }
    move |x: DVec3, normal: DVec3| {
        let d = source - x;
        let direct = intensity * normal.dot(d).max(0.0) / d.length().powi(3);
        let mut indirect = 0.0;
        for f in 0..6 {
            if faces[f].3.dot(normal) > 0.999 {
                continue; // the face x lies on
            }
            for j in 0..m {
                indirect += PI * b[j] * contour_factor(x, normal, &quad(f, j % n, j / n));
            }
        }
        direct + indirect
    }
}

#[test]
fn cie_171_test_5_8_pointwise_at_rho_0_95() {
    // CIE 171 5.8 at rho = 0.95: not the average (exact, tested above) but the illuminance at
    // points on the floor and a wall, against the converged reference above. The reference's
    // own discretisation error is bounded by comparing it on 16 x 16 and 24 x 24 grids (within
    // 0.3%). Measured: Lambert at medium within 0.14% of it at all six points.
    let (rho, flux) = (0.95, 10_000.0);
    let coarse = cube_reference(4.0, rho, flux, 16);
    let fine = cube_reference(4.0, rho, flux, 24);
    let points = [
        (DVec3::new(2.0, 0.0, 2.0), DVec3::Y),
        (DVec3::new(1.0, 0.0, 1.0), DVec3::Y),
        (DVec3::new(0.3, 0.0, 2.0), DVec3::Y),
        (DVec3::new(0.2, 0.0, 0.2), DVec3::Y),
        (DVec3::new(0.0, 1.0, 2.0), DVec3::X),
        (DVec3::new(0.0, 3.7, 0.4), DVec3::X),
    ];
    let mut settings = BakeSettings::preset(Quality::Medium);
    settings.solve.tolerance = 1e-7;
    let sensors: Vec<lambert::radiosity::sensors::Sensor> = points
        .iter()
        .map(
            |&(position, direction)| lambert::radiosity::sensors::Sensor {
                position,
                direction,
            },
        )
        .collect();
    let mut v = Validation::new(
        "CIE 171 5.8 pointwise, rho 0.95 (medium)",
        "converged radiosity, 24 x 24 patches per face, within 0.3% of 16 x 16",
        "lux",
        0.01,
    );
    let b = v.time(|| run(&cie_5_8_cube(rho, flux), &settings, &sensors, 0, &Silent).unwrap());
    for ((x, n), r) in points.iter().zip(&b.readings) {
        let (c, f) = (coarse(*x, *n), fine(*x, *n));
        assert!(
            rel(c, f) < 0.003,
            "reference not converged at {x}: {c} vs {f}"
        );
        println!(
            "{x}: lambert {:.1} lux, reference {f:.1} lux ({:+.3}%)",
            r.illuminance_lux,
            100.0 * (r.illuminance_lux - f) / f
        );
        v.check(x, r.illuminance_lux, f);
    }
    v.finish();
}

#[test]
fn many_small_emitters_cost_a_bounded_number_of_shadow_rays() {
    // A 4 x 3 x 4 m room lit by 1,000 emissive triangles (a 20 x 25 grid of 5 cm squares, 1 cm
    // under the ceiling), a 1 m board at mid-height casting a penumbra on the floor. Shadow
    // rays per point follow the emitters' share of the light (`direct::CUT_BUDGET` times the
    // emitter rays in all, plus rounding), not their number. The reference is the same cut
    // with every entry given its full ray count at 4,096 rays per patch: the unshadowed light
    // is the same closed form (exactly), and the shadowed light, averaged over 1,024 seeds of
    // the budgeted estimate (32 rays each), agrees within 1% of the unshadowed light (its
    // noise there is about 0.3%).
    let mut b = Builder::default();
    let room = b.material(material("room", 0.5, 0.0, false));
    let lamp = b.material(material("lamp", 0.0, 3000.0, false));
    let board = b.material(material("board", 0.5, 0.0, true));
    b.closed_box(DVec3::ZERO, DVec3::new(4.0, 3.0, 4.0), [room; 6]);
    for i in 0..20 {
        for k in 0..25 {
            let (x, z) = (1.0 + 0.1 * i as f64, 0.8 + 0.1 * k as f64);
            let p = |dx: f64, dz: f64| DVec3::new(x + dx, 2.99, z + dz);
            b.quad(p(0.0, 0.0), p(0.05, 0.0), p(0.05, 0.05), p(0.0, 0.05), lamp);
        }
    }
    let p = |x: f64, z: f64| DVec3::new(x, 1.5, z);
    b.quad(p(1.5, 1.5), p(1.5, 2.5), p(2.5, 2.5), p(2.5, 1.5), board);
    let settings = BakeSettings::preset(Quality::Draft);
    let bake = run(&b.build(), &settings, &[], 0, &Silent).expect("bake");
    assert_eq!(bake.direct.emitters.len(), 1000);
    let budget = lambert::radiosity::direct::CUT_BUDGET * settings.direct.emitter_rays;
    let reference = bake.direct.with_emitter_rays(4096);
    let vis = &bake.visibility;
    let mut worst = 0.0f64;
    let mut most_rays = 0;
    // Floor points from full light (x = 0.3) across the board's penumbra to its umbra.
    for x in [0.3, 1.0, 1.3, 1.6, 2.0] {
        let at = DVec3::new(x, 0.0, 2.0);
        let (exact, _) = reference.sample(vis, at, DVec3::Y, 1);
        let mut mean = 0.0;
        const KEYS: u64 = 1024;
        for key in 0..KEYS {
            let (s, rays) = bake.direct.sample(vis, at, DVec3::Y, 100 + key);
            most_rays = most_rays.max(rays);
            assert!(
                (s.unoccluded.y - exact.unoccluded.y).abs() <= 1e-9 * exact.unoccluded.y,
                "unshadowed {} against {}",
                s.unoccluded.y,
                exact.unoccluded.y
            );
            mean += s.occluded.y / KEYS as f64;
        }
        let error = (mean - exact.occluded.y).abs() / exact.unoccluded.y;
        worst = worst.max(error);
    }
    validation_row(
        "1,000 small emitters and a board's penumbra (draft): direct light with a bounded ray budget",
        "the same cut at 4,096 rays per patch",
        &format!("at most {most_rays} rays a point (budget {budget})"),
        &format!("mean of 1,024 seeds' estimates: worst {:.2}% of the unshadowed light (tolerance 1%)", 100.0 * worst),
        0.0,
    );
    assert!(
        most_rays <= 2 * budget as u64 + 1,
        "{most_rays} rays a point"
    );
    assert!(worst < 0.01, "worst {worst}");
}
