mod common;
use common::*;
use lambert::pipeline::{run, BakeSettings, Quality, Silent};

#[test]
fn debug_closure() {
    let scene = uniform_box(1.0, 0.5, 0.5);
    for q in [Quality::Draft, Quality::Medium] {
        let bake = run(&scene, &BakeSettings::preset(q), &[], 0, &Silent).unwrap();
        let m = &bake.form_factors.matrix;
        let mut worst: f64 = 0.0;
        let mut mean = 0.0;
        for (i, row) in m.outer_iterator().enumerate() {
            let s: f64 = row.data().iter().map(|&f| f as f64).sum();
            worst = worst.max((s - 1.0).abs());
            mean += s;
            let _ = i;
        }
        let l: Vec<f64> = bake.mesh.elements.iter().zip(&bake.solution.reflected).map(|(e, x)| e.emission.x + x.x).collect();
        let lmin = l.iter().cloned().fold(f64::INFINITY, f64::min);
        let lmax = l.iter().cloned().fold(0.0, f64::max);
        let dmin = bake.direct_illuminance.iter().map(|e| e.x).fold(f64::INFINITY, f64::min);
        let dmax = bake.direct_illuminance.iter().map(|e| e.x).fold(0.0, f64::max);
        println!("{q:?}: n {} mean row {:.5} worst {:.5} L in [{lmin:.4}, {lmax:.4}] Edir/pi in [{:.4},{:.4}] closure {:.2e} energy {:?}", m.rows(), mean / m.rows() as f64, worst, dmin/3.14159, dmax/3.14159, bake.form_factors.stats.closure_error, bake.report.energy.relative_error);
    }
}
