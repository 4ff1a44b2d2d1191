//! Daylight-factor studies: run time per stage, rays, memory and daylight-factor error per
//! quality, on the project's side-lit office and on the shared Radiance office (34k triangles,
//! a window of 0.81 transmittance behind blinds).
//!
//! `cargo bench --bench daylight` (both), or `cargo bench --bench daylight -- side-office`.
//! Each run is one `lambert study` process under the CIE overcast sky. The error is against the
//! `high` run of the same scene, over the work-plane grid: RMS of the differences over the mean
//! daylight factor, and the largest relative difference. Results go to stdout and
//! `target/bench/daylight.md`. The comparison with other programs is `benches/peer_radiance.py`
//! and `benches/peer_mitsuba.py` (docs/benchmarks.md has the figures).

#[path = "shared_scenes.rs"]
mod shared_scenes;

use serde_json::{json, Value};
use std::path::{Path, PathBuf};
use std::process::Command;

struct Case {
    name: &'static str,
    scene: &'static str,
    glazing: Value,
    grid: Value,
}

fn cases() -> Vec<Case> {
    vec![
        Case {
            name: "side-office",
            scene: "models/side_office.gltf",
            glazing: json!([]),
            grid: json!({"type": "horizontal", "name": "work plane", "surface": "Floor"}),
        },
        Case {
            name: "radiance-office",
            scene: "../shared/models/radiance-office/radiance_office.gltf",
            glazing: json!([{"material": "window_glass", "normal_transmittance": 0.81}]),
            // The floor is at y = 1.1811: a work plane 0.8 m above it, inside a 0.5 m border.
            grid: json!({"type": "horizontal", "name": "work plane",
                          "region": {"min": [-2.286, -2.286], "max": [2.286, 2.286], "floor": 1.1811}}),
        },
    ]
}

struct Run {
    quality: &'static str,
    report: Value,
    df: Vec<f64>,
    wall_seconds: f64,
    peak_mb: f64,
}

/// Run `lambert study` on a study of `case` with `extra` fields; its report, output directory
/// and wall time.
fn study(
    case: &Case,
    label: &str,
    quality: &str,
    extra: Value,
    dir: &Path,
) -> (Value, PathBuf, f64) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let out = dir.join(format!("{}-{label}-{quality}", case.name));
    let mut study = json!({
        "scene": root.join(case.scene).display().to_string(),
        "quality": quality,
        "glazing": case.glazing,
        "grids": [case.grid],
        "outputs": {"directory": out.display().to_string(), "pictures": false, "baked_gltf": false},
    });
    for (k, v) in extra.as_object().unwrap() {
        study[k] = v.clone();
    }
    let path = dir.join(format!("{}-{label}-{quality}.json", case.name));
    std::fs::write(&path, serde_json::to_vec_pretty(&study).unwrap()).unwrap();
    let start = std::time::Instant::now();
    let o = Command::new(env!("CARGO_BIN_EXE_lambert"))
        .args(["study", path.to_str().unwrap(), "-q"])
        .output()
        .expect("run lambert");
    let wall_seconds = start.elapsed().as_secs_f64();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value =
        serde_json::from_slice(&std::fs::read(out.join("report.json")).unwrap()).unwrap();
    (report, out, wall_seconds)
}

fn run(case: &Case, quality: &'static str, dir: &Path) -> Run {
    let (report, out, wall_seconds) = study(
        case,
        "df",
        quality,
        json!({"cases": [{"name": "df", "sky": {"model": "cie-overcast"}}]}),
        dir,
    );
    let csv = std::fs::read_to_string(out.join("df_work_plane.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let k = header
        .iter()
        .position(|h| *h == "daylight_factor_percent")
        .unwrap();
    let df = lines
        .map(|l| l.split(',').nth(k).unwrap().parse().unwrap())
        .collect();
    let peak_mb = report["cases"][0]["bake"]["peak_memory_bytes"]
        .as_f64()
        .unwrap_or(0.0)
        / 1e6;
    Run {
        quality,
        report,
        df,
        wall_seconds,
        peak_mb,
    }
}

fn main() {
    let filter: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| !a.starts_with('-'))
        .collect();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("target/bench/daylight");
    std::fs::create_dir_all(&dir).unwrap();
    let mut table = String::from(
        "| scene | quality | elements | direct s | form factors s | solve s | total s | rays | M rays/s | peak MB | mean DF % | DF RMS err | max err |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    // The shared Radiance office only where the shared scenes are beside this checkout.
    let cases: Vec<Case> = cases()
        .into_iter()
        .filter(|c| !c.scene.starts_with("../shared/") || shared_scenes::shared(c.scene).is_some())
        .collect();
    for case in &cases {
        if !filter.is_empty() && !filter.iter().any(|f| case.name.contains(f.as_str())) {
            continue;
        }
        let runs: Vec<Run> = ["draft", "medium", "high"]
            .iter()
            .map(|q| run(case, q, &dir))
            .collect();
        let reference = &runs[2].df;
        let mean_ref = reference.iter().sum::<f64>() / reference.len() as f64;
        for r in &runs {
            let bake = &r.report["cases"][0]["bake"];
            let stage = |prefix: &str| {
                bake["stages"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .filter(|s| s["name"].as_str().unwrap().starts_with(prefix))
                    .map(|s| s["seconds"].as_f64().unwrap())
                    .sum::<f64>()
            };
            let (err, worst) = if r.quality == "high" {
                ("(reference)".to_string(), String::new())
            } else {
                let sq: f64 =
                    r.df.iter()
                        .zip(reference)
                        .map(|(a, b)| (a - b).powi(2))
                        .sum();
                let worst =
                    r.df.iter()
                        .zip(reference)
                        .map(|(a, b)| (a - b).abs() / b)
                        .fold(0.0, f64::max);
                (
                    format!(
                        "{:.2}%",
                        100.0 * (sq / reference.len() as f64).sqrt() / mean_ref
                    ),
                    format!("{:.2}%", 100.0 * worst),
                )
            };
            let mean = r.df.iter().sum::<f64>() / r.df.len() as f64;
            let line = format!(
                "| {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {:.0} | {:.3} | {} | {} |\n",
                case.name,
                r.quality,
                bake["elements"],
                stage("direct light"),
                stage("form factors"),
                stage("solve"),
                r.wall_seconds,
                bake["rays"],
                bake["rays_per_second"].as_f64().unwrap_or(0.0) / 1e6,
                r.peak_mb,
                mean,
                err,
                worst
            );
            print!("{line}");
            table.push_str(&line);
        }
    }
    // A year of the synthetic weather file by daylight coefficients (the daylight-factor bake
    // that gives the mesh is part of the time), at the grid and at every baked vertex
    // (`annual.surfaces`, its own columns).
    let year = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/synthetic_year.epw");
    table.push_str("\n| scene | quality | sensors | hours | sources solved | bake s | element coefficients s | solve s | sensor coefficients s | hours s | surface vertices | surfaces s | surface rays | total s | rays | peak MB | sDA % | ASE % |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
    for case in &cases {
        if !filter.is_empty() && !filter.iter().any(|f| case.name.contains(f.as_str())) {
            continue;
        }
        for quality in ["draft", "medium"] {
            let (report, _, wall) = study(
                case,
                "annual",
                quality,
                json!({"annual": {"weather": year.display().to_string()}}),
                &dir,
            );
            let a = &report["annual"];
            let s = &a["stats"];
            let g = &a["grids"][0];
            let line = format!(
                "| {} | {quality} | {} | {} | {} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {} | {:.2} | {} | {wall:.2} | {} | {:.0} | {:.1} | {:.1} |\n",
                case.name,
                g["points"],
                s["records"],
                s["sources_solved"],
                a["bake"]["total_seconds"].as_f64().unwrap_or(0.0),
                s["seconds_element_coefficients"].as_f64().unwrap_or(0.0),
                s["seconds_solve"].as_f64().unwrap_or(0.0),
                s["seconds_sensor_coefficients"].as_f64().unwrap_or(0.0),
                s["seconds_hours"].as_f64().unwrap_or(0.0),
                s["surface_vertices"],
                s["seconds_surfaces"].as_f64().unwrap_or(0.0),
                s["surface_rays"],
                s["rays"],
                s["peak_memory_bytes"].as_f64().unwrap_or(0.0) / 1e6,
                g["summary"]["sda_percent"].as_f64().unwrap_or(0.0),
                g["summary"]["ase_percent"].as_f64().unwrap_or(0.0),
            );
            print!("{line}");
            table.push_str(&line);
        }
    }
    std::fs::write(dir.join("../daylight.md"), &table).unwrap();
}
