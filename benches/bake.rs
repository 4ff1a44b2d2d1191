//! End-to-end bake benchmark: run time, memory, rays per second and sensor error per stage and
//! quality on the shared scenes.
//!
//! `cargo bench --bench bake` (all scenes), or `cargo bench --bench bake -- cornell office`.
//! Each run is a separate `lambert bake` process, so that its peak memory is its own. The
//! reference for the error is the `high` bake of the same scene; `LAMBERT_BENCH_SKIP_HIGH=conference`
//! skips the slowest. Results go to stdout and `target/bench/bake.md`, with a table of where
//! each medium bake's time goes, stage by stage.

#[path = "shared_scenes.rs"]
mod shared_scenes;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

struct Scene {
    name: &'static str,
    path: &'static str,
    extra: &'static [&'static str],
    /// Work plane: height y, x range, z range, step (metres, model coordinates).
    grid: (f64, (f64, f64), (f64, f64), f64),
}

const SCENES: &[Scene] = &[
    Scene {
        name: "cornell",
        path: "../shared/models/cornell-box/cornell_box.gltf",
        extra: &[],
        grid: (0.5, (-0.8, 0.8), (-0.8, 0.8), 0.2),
    },
    Scene {
        name: "office",
        path: "../shared/models/radiance-office/radiance_office.gltf",
        extra: &["--emissive-scale", "179"],
        // Floor at y = 1.1811; the work plane 0.8 m above it.
        grid: (1.9811, (-2.0, 2.0), (-2.0, 2.0), 0.5),
    },
    Scene {
        name: "conference",
        path: "../shared/models/conference/conference_lit.gltf",
        extra: &[],
        grid: (0.6, (-2.5, 4.5), (-2.75, 1.5), 0.5),
    },
];

fn write_grid(path: &Path, (y, xr, zr, step): (f64, (f64, f64), (f64, f64), f64)) {
    let nx = ((xr.1 - xr.0) / step).round() as usize + 1;
    let nz = ((zr.1 - zr.0) / step).round() as usize + 1;
    let mut text = String::new();
    for i in 0..nx {
        for k in 0..nz {
            text.push_str(&format!(
                "{:.4} {y:.4} {:.4} 0 1 0\n",
                xr.0 + i as f64 * step,
                zr.0 + k as f64 * step
            ));
        }
    }
    std::fs::write(path, text).expect("write sensors");
}

struct Run {
    quality: &'static str,
    report: Value,
    wall_seconds: f64,
    lux: Vec<f64>,
}

fn bake(scene: &Scene, quality: &'static str, dir: &Path) -> Run {
    let pts = dir.join(format!("{}.pts", scene.name));
    let csv = dir.join(format!("{}_{quality}.csv", scene.name));
    let report = dir.join(format!("{}_{quality}.json", scene.name));
    let out = dir.join(format!("{}_{quality}.glb", scene.name));
    let start = std::time::Instant::now();
    let status = Command::new(env!("CARGO_BIN_EXE_lambert"))
        .args(["bake", scene.path, "-o"])
        .arg(&out)
        .args(["--quality", quality, "--quiet", "--points"])
        .arg(&pts)
        .arg("--points-out")
        .arg(&csv)
        .arg("--report")
        .arg(&report)
        .args(scene.extra)
        .status()
        .expect("run lambert");
    assert!(status.success(), "{} {quality} failed", scene.name);
    let wall_seconds = start.elapsed().as_secs_f64();
    let report: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let lux = std::fs::read_to_string(&csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    Run {
        quality,
        report,
        wall_seconds,
        lux,
    }
}

/// RMS of the differences over the mean reference, and the largest relative difference at
/// sensors receiving at least a tenth of the mean (sensors inside furniture read 0).
fn errors(values: &[f64], reference: &[f64]) -> (f64, f64) {
    let mean = reference.iter().sum::<f64>() / reference.len() as f64;
    let rms = (values
        .iter()
        .zip(reference)
        .map(|(v, r)| (v - r).powi(2))
        .sum::<f64>()
        / values.len() as f64)
        .sqrt();
    let max = values
        .iter()
        .zip(reference)
        .filter(|(_, r)| **r > 0.1 * mean)
        .map(|(v, r)| (v - r).abs() / r)
        .fold(0.0, f64::max);
    (rms / mean, max)
}

/// The bake's own viewer error (RMS, P95, max) as table cells.
fn viewer(v: &Value) -> String {
    let cell = |k: &str| {
        v[k].as_f64()
            .map(|x| format!("{:.1}%", 100.0 * x))
            .unwrap_or_default()
    };
    format!("{} | {} | {}", cell("rms"), cell("p95"), cell("max"))
}

fn stage(report: &Value, prefix: &str) -> f64 {
    report["stages"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["name"].as_str().unwrap().starts_with(prefix))
        .map(|s| s["seconds"].as_f64().unwrap())
        .sum()
}

/// Where a run's time goes, stage by stage: wall seconds and their share of the bake, the
/// CPU seconds inside Embree's queries (summed over threads, estimated from one query in 64:
/// `visibility::embree_seconds`) and their share of the stage's thread time (wall seconds
/// times `threads`: a stage that leaves threads idle reads low), rays, and rays per second of
/// Embree's time.
fn stage_table(name: &str, run: &Run, threads: f64) -> String {
    let r = &run.report;
    let total = r["total_seconds"].as_f64().unwrap_or(0.0).max(1e-9);
    let mut md = format!(
        "\n{name} at {}: {total:.2} s, {:.0}% of the thread time inside Embree\n\n| stage | s | share | Embree s | inside Embree | rays | M rays per Embree s | peak MB |\n|---|---:|---:|---:|---:|---:|---:|---:|\n",
        run.quality,
        100.0 * r["embree_share"].as_f64().unwrap_or(0.0)
    );
    for st in r["stages"].as_array().unwrap() {
        let seconds = st["seconds"].as_f64().unwrap_or(0.0);
        if seconds < 0.01 * total {
            continue;
        }
        let embree = st["embree_seconds"].as_f64().unwrap_or(0.0);
        let rays = st["rays"].as_u64().unwrap_or(0);
        md.push_str(&format!(
            "| {} | {seconds:.2} | {:.0}% | {embree:.2} | {:.0}% | {rays} | {} | {:.0} |\n",
            st["name"].as_str().unwrap_or(""),
            100.0 * seconds / total,
            100.0 * embree / (seconds * threads).max(1e-9),
            if embree > 0.0 {
                format!("{:.1}", rays as f64 / embree / 1e6)
            } else {
                String::new()
            },
            st["peak_bytes"].as_f64().unwrap_or(0.0) / 1e6,
        ));
    }
    md
}

fn main() {
    let filters: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let skip_high = std::env::var("LAMBERT_BENCH_SKIP_HIGH").unwrap_or_default();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench");
    std::fs::create_dir_all(&dir).unwrap();
    let mut md = String::from("| scene | quality | elements | links | direct s | form factors s | solve s | total s | rays | M rays/s | peak MB | sensor RMS err | max err | energy err | viewer RMS | viewer P95 | viewer max |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get()) as f64;
    let mut stages = String::new();
    for scene in SCENES {
        if !filters.is_empty() && !filters.iter().any(|f| scene.name.contains(f.as_str())) {
            continue;
        }
        if shared_scenes::shared(scene.path).is_none() {
            continue;
        }
        write_grid(&dir.join(format!("{}.pts", scene.name)), scene.grid);
        let qualities: &[&'static str] = if skip_high.split(',').any(|s| s == scene.name) {
            &["draft", "medium"]
        } else {
            &["draft", "medium", "high"]
        };
        let runs: Vec<Run> = qualities.iter().map(|q| bake(scene, q, &dir)).collect();
        let reference = &runs.last().unwrap().lux;
        for run in &runs {
            let r = &run.report;
            let (rms, max) = errors(&run.lux, reference);
            let line = format!(
                "| {} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {:.0} | {} | {} | {:.3}% | {} |\n",
                scene.name,
                run.quality,
                r["counts"]["elements"],
                r["counts"]["links"],
                stage(r, "direct"),
                stage(r, "form factors"),
                stage(r, "solve"),
                run.wall_seconds,
                r["rays_total"],
                r["rays_per_second"].as_f64().unwrap() / 1e6,
                r["peak_memory_bytes"].as_f64().unwrap() / 1e6,
                if std::ptr::eq(run, runs.last().unwrap()) { "(reference)".to_string() } else { format!("{:.2}%", 100.0 * rms) },
                if std::ptr::eq(run, runs.last().unwrap()) { "".to_string() } else { format!("{:.2}%", 100.0 * max) },
                100.0 * r["energy"]["relative_error"].as_f64().unwrap(),
                viewer(&r["viewer_error"]),
            );
            print!("{line}");
            md.push_str(&line);
            if run.quality == "medium" {
                stages.push_str(&stage_table(scene.name, run, threads));
            }
        }
    }
    print!("{stages}");
    md.push_str(&stages);
    std::fs::write(dir.join("bake.md"), &md).unwrap();
    println!("\nwritten to {}", dir.join("bake.md").display());
}
