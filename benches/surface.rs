//! Surface sensors against a converged path-traced reference: the Radiance office under its
//! own lamps at 200 points on its surfaces (shelf interiors, undersides, the floor beside
//! furniture), against Mitsuba 3 at 2^20 samples per sensor; the conference room likewise at
//! 2^18.
//!
//! `cargo bench --bench surface` (the office), `cargo bench --bench surface -- conference`
//! (about 30 minutes a bake here), `LAMBERT_BENCH_SKIP_HIGH=1` leaves out the high bakes.
//! Each configuration is a separate `lambert bake` process with `--points`; the reference is
//! stored beside this file (`benches/reference/office_surface.*`, how it was made is in its
//! header). The error of a sensor is relative to its reference with a floor of a tenth of the
//! mean (a 3 lux point in a 200 lux room counts its difference against 20 lux): RMS, bias, the
//! largest, and how many exceed 8% (issue 11 asks for 2% RMS and none beyond 8% at the default
//! quality). Results go to stdout and `target/bench/surface.md`.

#[path = "shared_scenes.rs"]
mod shared_scenes;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Scene {
    name: &'static str,
    path: &'static str,
    extra: &'static [&'static str],
}

const SCENES: &[Scene] = &[
    Scene {
        name: "office",
        path: "../shared/models/radiance-office/radiance_office.gltf",
        extra: &["--emissive-scale", "179"],
    },
    Scene {
        name: "conference",
        path: "../shared/models/conference/conference_lit.gltf",
        extra: &[],
    },
];

/// Reference values, lux, one per sensor (lines starting with `#` are its provenance).
fn reference(path: &Path) -> Vec<f64> {
    std::fs::read_to_string(path)
        .expect("reference values")
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .skip(1)
        .map(|l| l.trim().parse().expect("a reference value"))
        .collect()
}

struct Errors {
    rms: f64,
    bias: f64,
    max: f64,
    over_8: usize,
}

fn errors(values: &[f64], reference: &[f64]) -> Errors {
    let mean = reference.iter().sum::<f64>() / reference.len() as f64;
    let e: Vec<f64> = values
        .iter()
        .zip(reference)
        .map(|(v, r)| (v - r) / r.max(0.1 * mean))
        .collect();
    let n = e.len() as f64;
    Errors {
        rms: (e.iter().map(|x| x * x).sum::<f64>() / n).sqrt(),
        bias: e.iter().sum::<f64>() / n,
        max: e.iter().fold(0.0, |m: f64, x| m.max(x.abs())),
        over_8: e.iter().filter(|x| x.abs() > 0.08).count(),
    }
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let asked: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_lambert"));
    let out = root.join("target/bench");
    std::fs::create_dir_all(&out).expect("target/bench");
    let skip_high = std::env::var("LAMBERT_BENCH_SKIP_HIGH").is_ok();
    let mut md = String::from(
        "| scene | quality | final gather | bake s | sensors s | peak MB | RMS | bias | max | over 8% |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    for scene in SCENES {
        let wanted = if asked.is_empty() {
            scene.name == "office"
        } else {
            asked.iter().any(|a| a == scene.name)
        };
        if !wanted || shared_scenes::shared(scene.path).is_none() {
            continue;
        }
        let points = format!("benches/reference/{}_surface.pts", scene.name);
        let reference = reference(&root.join(format!(
            "benches/reference/{}_surface_mitsuba.csv",
            scene.name
        )));
        for quality in ["draft", "medium", "high"] {
            if quality == "high" && skip_high {
                eprintln!("skipping high (LAMBERT_BENCH_SKIP_HIGH)");
                continue;
            }
            for near in ["0", "3"] {
                let stem = format!("surface_{}_{quality}_{near}", scene.name);
                let csv = out.join(format!("{stem}.csv"));
                let report = out.join(format!("{stem}.json"));
                let status = Command::new(&exe)
                    .current_dir(&root)
                    .args(["bake", scene.path, "-o"])
                    .arg(out.join("surface.glb"))
                    .args(scene.extra)
                    .args(["--quiet", "--quality", quality, "--final-gather", near])
                    .args(["--points", &points, "--points-out"])
                    .arg(&csv)
                    .arg("--report")
                    .arg(&report)
                    .status()
                    .expect("lambert bake");
                assert!(status.success(), "lambert bake {quality} failed");
                let values: Vec<f64> = std::fs::read_to_string(&csv)
                    .expect("csv")
                    .lines()
                    .skip(1)
                    .map(|l| l.split(',').next().unwrap().parse().unwrap())
                    .collect();
                assert_eq!(values.len(), reference.len(), "one value per sensor");
                let r: Value =
                    serde_json::from_str(&std::fs::read_to_string(&report).expect("report"))
                        .expect("report JSON");
                let stage = |name: &str| -> f64 {
                    r["stages"]
                        .as_array()
                        .unwrap()
                        .iter()
                        .filter(|s| s["name"] == name)
                        .map(|s| s["seconds"].as_f64().unwrap())
                        .sum()
                };
                let (sensors, viewer) = (stage("sensors"), stage("viewer error"));
                let bake = r["total_seconds"].as_f64().unwrap() - sensors - viewer;
                let e = errors(&values, &reference);
                let line = format!(
                    "| {} | {quality} | {} | {bake:.1} | {sensors:.1} | {:.0} | {:.2}% | {:+.2}% | {:.1}% | {} |",
                    scene.name,
                    if near == "0" { "off" } else { "3 element sizes" },
                    r["peak_memory_bytes"].as_f64().unwrap() / 1e6,
                    100.0 * e.rms,
                    100.0 * e.bias,
                    100.0 * e.max,
                    e.over_8
                );
                println!("{line}");
                md.push_str(&line);
                md.push('\n');
            }
        }
    }
    std::fs::write(out.join("surface.md"), md).expect("surface.md");
}
