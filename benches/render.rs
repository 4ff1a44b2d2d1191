//! Render benchmark: 1920 x 1080 of the shared Radiance office from its reference camera
//! (eye (0.610, 2.743, -2.057), direction (-0.561, -0.234, 0.794), from its office.rif), with
//! and without `--specular`, after one medium bake. Reports time and rays per second, to be
//! read against this machine's Embree throughput (`cargo bench --bench stages`).
//!
//! `cargo bench --bench render`; images and reports go to `target/bench/`.

#[path = "shared_scenes.rs"]
mod shared_scenes;

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

fn main() {
    let Some(office) =
        shared_scenes::shared("../shared/models/radiance-office/radiance_office.gltf")
    else {
        return;
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    let exe = env!("CARGO_BIN_EXE_lambert");
    let baked = dir.join("office_medium.glb");
    if !baked.exists() {
        let status = Command::new(exe)
            .args([
                "bake",
                office,
                "--emissive-scale",
                "179",
                "--quality",
                "medium",
                "-q",
                "-o",
            ])
            .arg(&baked)
            .status()
            .unwrap();
        assert!(status.success());
    }
    let (eye, dir_v) = ([0.610, 2.743, -2.057], [-0.561, -0.234, 0.794]);
    let at = format!(
        "{},{},{}",
        eye[0] + dir_v[0],
        eye[1] + dir_v[1],
        eye[2] + dir_v[2]
    );
    let from = format!("{},{},{}", eye[0], eye[1], eye[2]);
    println!("| render | samples | seconds | primary | secondary | shadow | M rays/s |\n|---|---:|---:|---:|---:|---:|---:|");
    for (name, specular) in [("diffuse", false), ("specular", true)] {
        let png = dir.join(format!("office_{name}.png"));
        let report = dir.join(format!("office_render_{name}.json"));
        let mut cmd = Command::new(exe);
        cmd.args(["render"]).arg(&baked).arg("-o").arg(&png);
        cmd.args([
            "--look-from",
            &from,
            "--look-at",
            &at,
            "--fov",
            "60",
            "--width",
            "1920",
            "--height",
            "1080",
            "--samples",
            "1",
            "-q",
            "--report",
        ])
        .arg(&report);
        if specular {
            cmd.arg("--specular");
        }
        assert!(cmd.status().unwrap().success());
        let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        let s = &r["stats"];
        println!(
            "| {name} | 1 | {:.2} | {} | {} | {} | {:.2} |",
            s["seconds"].as_f64().unwrap(),
            s["primary_rays"],
            s["secondary_rays"],
            s["shadow_rays"],
            s["rays_per_second"].as_f64().unwrap() / 1e6
        );
    }
}
