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

#[test]
fn debug_cornell_rows() {
    let imported = lambert::import(std::path::Path::new("../shared/models/cornell-box/cornell_box.gltf"), &Default::default()).unwrap();
    let scene = imported.scene;
    let bake = run(&scene, &BakeSettings::preset(Quality::Draft), &[], 0, &Silent).unwrap();
    let m = &bake.form_factors.matrix;
    let mut lost_rows = 0.0; let mut lost_rays = 0.0; let mut emitted = 0.0;
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        if e.emission.x > 0.0 {
            let s: f64 = m.outer_view(i).unwrap().data().iter().map(|&f| f as f64).sum();
            let w = std::f64::consts::PI * e.area_m2 * lambert::math::luminance(e.emission);
            emitted += w;
            lost_rows += w * (1.0 - s);
            lost_rays += w * (bake.form_factors.escape[i] + bake.form_factors.back[i]) as f64;
        }
    }
    println!("closure {:.2e} emitted {emitted:.4} lost by rows {lost_rows:.4} lost by rays {lost_rays:.4} received {:.4}", bake.form_factors.stats.closure_error, bake.report.energy.direct_received_lm);
}

#[test]
fn debug_cornell_by_material() {
    let imported = lambert::import(std::path::Path::new("../shared/models/cornell-box/cornell_box.gltf"), &Default::default()).unwrap();
    let scene = imported.scene;
    let bake = run(&scene, &BakeSettings::preset(Quality::Draft), &[], 0, &Silent).unwrap();
    let m = &bake.form_factors.matrix;
    let mat = |e: usize| scene.triangles[bake.mesh.faces[bake.mesh.elements[e].face as usize].triangle as usize].material.0 as usize;
    let mut by_rows = vec![0.0; scene.materials.len()];
    let mut by_direct = vec![0.0; scene.materials.len()];
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        by_direct[mat(i)] += e.area_m2 * lambert::math::luminance(bake.direct_illuminance[i]);
        if e.emission.x > 0.0 {
            let w = std::f64::consts::PI * e.area_m2 * lambert::math::luminance(e.emission);
            let row = m.outer_view(i).unwrap();
            for (&j, &f) in row.indices().iter().zip(row.data()) {
                by_rows[mat(j as usize)] += w * f as f64;
            }
        }
    }
    for (k, mm) in scene.materials.iter().enumerate() {
        println!("{:10} direct {:.4} rows {:.4} ratio {:.4}", mm.name, by_direct[k], by_rows[k], by_direct[k] / by_rows[k].max(1e-12));
    }
}

#[test]
fn debug_cornell_raw_rays() {
    use lambert::math::*;
    let imported = lambert::import(std::path::Path::new("../shared/models/cornell-box/cornell_box.gltf"), &Default::default()).unwrap();
    let scene = imported.scene;
    let bake = run(&scene, &BakeSettings::preset(Quality::Draft), &[], 0, &Silent).unwrap();
    let mat = |e: usize| scene.triangles[bake.mesh.faces[bake.mesh.elements[e].face as usize].triangle as usize].material.0 as usize;
    let mut by = vec![0.0; scene.materials.len()];
    let vis = &bake.visibility;
    for e in bake.mesh.elements.iter() {
        if e.emission.x <= 0.0 { continue; }
        let w = std::f64::consts::PI * e.area_m2 * luminance(e.emission);
        let n = 20000;
        for k in 0..n {
            let (a, b) = hash_offset(k as u64 * 7 + 3);
            let (u, v) = triangle_sample(a, b);
            let p = barycentric_point(&e.corners, u, v);
            let (c, d) = r2_point(k, (0.3, 0.6));
            let dir = cosine_direction(e.normal, c, d);
            if let Some(hit) = vis.intersect(vis.offset(p, e.normal), dir) {
                let front = &bake.mesh.faces[bake.mesh.face_of_triangle[hit.triangle as usize][0] as usize];
                let face = bake.mesh.face_hit(hit.triangle, dir.dot(front.normal));
                if face != u32::MAX {
                    let j = bake.mesh.element_at_hit(face, hit.u, hit.v);
                    by[mat(j as usize)] += w / n as f64;
                }
            }
        }
    }
    for (k, mm) in scene.materials.iter().enumerate() {
        println!("{:10} raw rays {:.4}", mm.name, by[k]);
    }
}

#[test]
fn debug_tallbox_faces() {
    use lambert::math::*;
    let imported = lambert::import(std::path::Path::new("../shared/models/cornell-box/cornell_box.gltf"), &Default::default()).unwrap();
    let scene = imported.scene;
    let bake = run(&scene, &BakeSettings::preset(Quality::Draft), &[], 0, &Silent).unwrap();
    let tall = scene.materials.iter().position(|m| m.name == "tallBox").unwrap() as u32;
    let vis = &bake.visibility;
    let nt = scene.triangles.len();
    let mut by_rays = vec![0.0; nt];
    let mut by_direct = vec![0.0; nt];
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        let t = bake.mesh.faces[e.face as usize].triangle as usize;
        by_direct[t] += e.area_m2 * luminance(bake.direct_illuminance[i]);
        if e.emission.x <= 0.0 { continue; }
        let w = std::f64::consts::PI * e.area_m2 * luminance(e.emission);
        let n = 20000;
        for k in 0..n {
            let (a, b) = hash_offset(k as u64 * 7 + 3);
            let (u, v) = triangle_sample(a, b);
            let p = barycentric_point(&e.corners, u, v);
            let (c, d) = r2_point(k, (0.3, 0.6));
            let dir = cosine_direction(e.normal, c, d);
            if let Some(hit) = vis.intersect(vis.offset(p, e.normal), dir) {
                let front = &bake.mesh.faces[bake.mesh.face_of_triangle[hit.triangle as usize][0] as usize];
                if dir.dot(front.normal) < 0.0 { by_rays[hit.triangle as usize] += w / n as f64; }
            }
        }
    }
    for (t, tri) in scene.triangles.iter().enumerate() {
        if tri.material.0 == tall {
            let n = triangle_normal(tri.positions[0], tri.positions[1], tri.positions[2]);
            let c = (tri.positions[0] + tri.positions[1] + tri.positions[2]) / 3.0;
            println!("tri {t} n {:.2?} c {:.2?} direct {:.4} rays {:.4}", n, c, by_direct[t], by_rays[t]);
        }
    }
}
