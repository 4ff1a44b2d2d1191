//! Sensor readings at scale (issue 13 asks for 1M sensors on the simple room in under a
//! minute): seeded work-plane sensors 0.8 m over the floor of `models/simple_room.gltf`,
//! baked by the CLI with `--report`.
//!
//! Two tables:
//! - **time**: N sensors (default 1,000,000) at each quality with its default sharing
//!   (`radiosity::sensors::reuse`): the sensors stage's time, sensors per second, the sensors that cast
//!   their own gather, rays per sensor and rays per second.
//! - **accuracy**: 10,000 sensors, each reading against a reference, the mean of K more
//!   gathers at the same point with other rays (K = 8 at draft, 4 at medium: the points file
//!   repeated, each copy a sensor of its own seed), in the simple room (a lamp) at each
//!   quality and in `models/side_office.gltf` under the CIE overcast sky at draft (sky light
//!   is shared too). "own" is each sensor's own gather (sharing off), "shared" the default.
//!   The error against the truth is estimated by taking the reference's noise (one gather's
//!   over sqrt(K)) out in quadrature. RMS in per cent of the mean, of the total and of the
//!   inter-reflected part.
//!
//! `cargo bench --bench sensors`; `LAMBERT_BENCH_SENSORS=100000 LAMBERT_BENCH_QUALITY=draft
//! cargo bench --bench sensors`; `LAMBERT_BENCH_ACCURACY=0` skips the accuracy table.

use serde_json::Value;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Up-facing sensors 0.8 m over a floor `[x0, x1] x [z0, z1]`, on a seeded random scatter,
/// the scatter written `copies` times over.
fn points_over(path: &Path, count: usize, copies: usize, (x0, x1, z0, z1): (f64, f64, f64, f64)) {
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut one = String::with_capacity(count * 24);
    for _ in 0..count {
        let (x, z) = (x0 + (x1 - x0) * uniform(), z0 + (z1 - z0) * uniform());
        writeln!(one, "{x:.4} 0.8 {z:.4} 0 1 0").unwrap();
    }
    std::fs::write(path, one.repeat(copies)).expect("points file");
}

/// The simple room's 5 x 4 m floor, 0.1 m clear of the walls.
const ROOM: (f64, f64, f64, f64) = (0.1, 4.9, 0.1, 3.9);
/// The side office's 4 x 6 m floor, 0.3 m clear of the walls (the window at z = 6).
const SIDE_OFFICE: (f64, f64, f64, f64) = (0.3, 3.7, 0.3, 5.7);

fn points(path: &Path, count: usize, copies: usize) {
    points_over(path, count, copies, ROOM);
}

/// Bake `scene` with `points`, and return the report and the CSV's (total, indirect) lux.
#[allow(clippy::too_many_arguments)]
fn bake(
    root: &Path,
    scene: &str,
    out: &Path,
    name: &str,
    points: &Path,
    quality: &str,
    extra: &[&str],
) -> (Value, Vec<(f64, f64)>) {
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_lambert"));
    let (csv, report) = (
        out.join(format!("{name}.csv")),
        out.join(format!("{name}.json")),
    );
    let status = Command::new(exe)
        .current_dir(root)
        .args(["bake", scene, "-o"])
        .arg(out.join("sensors_room.glb"))
        .arg("--points")
        .arg(points)
        .arg("--points-out")
        .arg(&csv)
        .arg("--report")
        .arg(&report)
        .args(["--quality", quality, "-q"])
        .args(extra)
        .status()
        .expect("run lambert");
    assert!(status.success(), "bake failed");
    let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let text = std::fs::read_to_string(&csv).unwrap();
    let values = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').take(3).map(|v| v.parse().unwrap()).collect();
            (f[0], f[2])
        })
        .collect();
    (r, values)
}

fn stage<'a>(r: &'a Value, name: &str) -> &'a Value {
    r["stages"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["name"] == name)
        .expect("a sensors stage")
}

/// RMS of `a - b` in per cent of the mean of `b`, for the total and the indirect part.
fn rms_percent(a: &[(f64, f64)], b: &[(f64, f64)]) -> (f64, f64) {
    let n = b.len() as f64;
    let mean = |k: usize| {
        b.iter()
            .map(|v| if k == 0 { v.0 } else { v.1 })
            .sum::<f64>()
            / n
    };
    let rms = |k: usize| {
        let s: f64 = a
            .iter()
            .zip(b)
            .map(|(x, y)| if k == 0 { x.0 - y.0 } else { x.1 - y.1 })
            .map(|d| d * d)
            .sum();
        100.0 * (s / n).sqrt() / mean(k)
    };
    (rms(0), rms(1))
}

/// One accuracy case of the table: its name, quality, reference label, sensors, the errors
/// measured (own, shared, and each against the truth), and its notes.
type SensorCase<'a> = (
    String,
    &'a str,
    &'a str,
    usize,
    (f64, f64, f64, f64),
    Vec<&'a str>,
);

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = root.join("target/bench");
    std::fs::create_dir_all(&out).expect("target/bench");
    let count: usize = std::env::var("LAMBERT_BENCH_SENSORS")
        .ok()
        .map(|v| v.parse().expect("LAMBERT_BENCH_SENSORS: a number"))
        .unwrap_or(1_000_000);
    let qualities =
        std::env::var("LAMBERT_BENCH_QUALITY").unwrap_or_else(|_| "draft,medium".into());
    let accuracy = std::env::var("LAMBERT_BENCH_ACCURACY").map_or(true, |v| v != "0");

    let mut md = String::from(
        "| quality | sensors | sensors s | sensors/s | gathered | rays/sensor | M rays/s |\n\
         |---|---:|---:|---:|---:|---:|---:|\n",
    );
    let many = out.join(format!("simple_room_{count}.pts"));
    points(&many, count, 1);
    for quality in qualities.split(',') {
        let (r, _) = bake(
            &root,
            "models/simple_room.gltf",
            &out,
            &format!("sensors_{count}_{quality}"),
            &many,
            quality,
            &[],
        );
        let s = stage(&r, "sensors");
        let (seconds, rays) = (s["seconds"].as_f64().unwrap(), s["rays"].as_f64().unwrap());
        let row = format!(
            "| {quality} | {count} | {seconds:.1} | {:.0} | {} | {:.0} | {:.1} |\n",
            count as f64 / seconds,
            r["sensors_gathered"],
            rays / count as f64,
            rays / seconds / 1e6,
        );
        print!("{row}");
        md.push_str(&row);
    }

    if accuracy {
        md.push_str(
            "\n| case | quality | K | own s | shared s | gathered | own RMS total | shared RMS \
             total | own RMS indirect | shared RMS indirect | own total vs truth | shared total \
             vs truth |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
        );
        let n = 10_000;
        let mut cases: Vec<SensorCase> = Vec::new();
        for quality in qualities.split(',') {
            let k = if quality == "draft" { 8 } else { 4 };
            let lamp = ("simple room, lamp".to_string(), "models/simple_room.gltf");
            cases.push((lamp.0, lamp.1, quality, k, ROOM, vec![]));
        }
        cases.push((
            "side office, CIE overcast sky".into(),
            "models/side_office.gltf",
            "draft",
            4,
            SIDE_OFFICE,
            vec!["--sky", "cie-overcast"],
        ));
        for (case, scene, quality, k, floor, extra) in &cases {
            let (quality, k) = (*quality, *k);
            let tag = format!(
                "{}_{quality}",
                scene
                    .trim_start_matches("models/")
                    .trim_end_matches(".gltf")
            );
            let few = out.join(format!("{tag}_10000.pts"));
            points_over(&few, n, 1, *floor);
            let repeated = out.join(format!("{tag}_10000x{}.pts", k + 1));
            points_over(&repeated, n, k + 1, *floor);
            let mut exact = extra.clone();
            exact.extend(["--sensor-reuse", "0"]);
            let (r_own, all) = bake(
                &root,
                scene,
                &out,
                &format!("sensors_exact_{tag}"),
                &repeated,
                quality,
                &exact,
            );
            let (r_shared, shared) = bake(
                &root,
                scene,
                &out,
                &format!("sensors_shared_{tag}"),
                &few,
                quality,
                extra,
            );
            // Copy 0 has the shared run's seeds (sensor s's key is its index): it is "own";
            // copies 1..=K are the reference.
            let own = &all[..n];
            let reference: Vec<(f64, f64)> = (0..n)
                .map(|s| {
                    let sum = (1..=k).fold((0.0, 0.0), |a, c| {
                        (a.0 + all[c * n + s].0, a.1 + all[c * n + s].1)
                    });
                    (sum.0 / k as f64, sum.1 / k as f64)
                })
                .collect();
            let (own_t, own_i) = rms_percent(own, &reference);
            let (sh_t, sh_i) = rms_percent(&shared, &reference);
            // own - reference has variance s^2 (1 + 1/K): one gather's noise s, and the
            // reference's s^2 / K taken out of either in quadrature.
            let truth = |x: f64, own: f64| {
                let one = own / (1.0 + 1.0 / k as f64).sqrt();
                (x * x - one * one / k as f64).max(0.0).sqrt()
            };
            let own_seconds =
                stage(&r_own, "sensors")["seconds"].as_f64().unwrap() / (k + 1) as f64;
            let row = format!(
                "| {case} | {quality} | {k} | {own_seconds:.1} | {:.2} | {} | {own_t:.2}% | \
                 {sh_t:.2}% | {own_i:.2}% | {sh_i:.2}% | {:.2}% | {:.2}% |\n",
                stage(&r_shared, "sensors")["seconds"].as_f64().unwrap(),
                r_shared["sensors_gathered"],
                truth(own_t, own_t),
                truth(sh_t, own_t),
            );
            print!("{row}");
            md.push_str(&row);
        }
    }
    std::fs::write(out.join("sensors.md"), &md).expect("target/bench/sensors.md");
    println!("{md}");
}
