//! Sensor readings at scale (issue 13 asks for 1M sensors on the simple room in under a
//! minute): N seeded work-plane sensors 0.8 m over the floor of `models/simple_room.gltf`,
//! baked by the CLI at each quality with `--report`. The table gives the sensors stage's
//! time, sensors per second, rays per sensor and rays per second, and the bake's reading noise
//! (the viewer error's mean relative standard error of exact readings, which use the same
//! gather), so that a change to the sensors is judged by time and noise together.
//!
//! `cargo bench --bench sensors` (100,000 sensors at draft and medium);
//! `LAMBERT_BENCH_SENSORS=1000000 LAMBERT_BENCH_QUALITY=draft cargo bench --bench sensors`.

use serde_json::Value;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::Command;

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_lambert"));
    let out = root.join("target/bench");
    std::fs::create_dir_all(&out).expect("target/bench");
    let count: usize = std::env::var("LAMBERT_BENCH_SENSORS")
        .ok()
        .map(|v| v.parse().expect("LAMBERT_BENCH_SENSORS: a number"))
        .unwrap_or(100_000);
    let qualities =
        std::env::var("LAMBERT_BENCH_QUALITY").unwrap_or_else(|_| "draft,medium".into());
    // The room is 5 x 4 m; sensors 0.1 m clear of the walls, on a seeded random scatter.
    let points = out.join(format!("simple_room_{count}.pts"));
    let mut text = String::with_capacity(count * 24);
    let mut state = 0x9E37_79B9_7F4A_7C15u64;
    let mut uniform = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..count {
        let (x, z) = (0.1 + 4.8 * uniform(), 0.1 + 3.8 * uniform());
        writeln!(text, "{x:.4} 0.8 {z:.4} 0 1 0").unwrap();
    }
    std::fs::write(&points, text).expect("points file");
    let mut md = String::from(
        "| quality | sensors | sensors s | sensors/s | rays/sensor | M rays/s | reading noise |\n|---|---:|---:|---:|---:|---:|---:|\n",
    );
    for quality in qualities.split(',') {
        let report = out.join(format!("sensors_{count}_{quality}.json"));
        let status = Command::new(&exe)
            .current_dir(&root)
            .args(["bake", "models/simple_room.gltf", "-o"])
            .arg(out.join("sensors_room.glb"))
            .arg("--points")
            .arg(&points)
            .arg("--points-out")
            .arg(out.join(format!("sensors_{count}_{quality}.csv")))
            .arg("--report")
            .arg(&report)
            .args(["--quality", quality, "-q"])
            .status()
            .expect("run lambert");
        assert!(status.success(), "bake failed");
        let r: Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        let stage = r["stages"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == "sensors")
            .expect("a sensors stage");
        let seconds = stage["seconds"].as_f64().unwrap();
        let rays = stage["rays"].as_f64().unwrap();
        let noise = r["viewer_error"]["reading_noise"]
            .as_f64()
            .unwrap_or(f64::NAN);
        let row = format!(
            "| {quality} | {count} | {seconds:.1} | {:.0} | {:.0} | {:.1} | {:.1}% |\n",
            count as f64 / seconds,
            rays / count as f64,
            rays / seconds / 1e6,
            100.0 * noise
        );
        print!("{row}");
        md.push_str(&row);
    }
    std::fs::write(out.join("sensors.md"), &md).expect("target/bench/sensors.md");
    println!("{md}");
}
