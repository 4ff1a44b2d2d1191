//! Relighting against baking again (issue 14: at least 100 times faster, within 0.5%).
//!
//! Per scene, through the CLI: the bake with its light groups, the same bake without them
//! (`--no-light-groups`: what the groups cost), and `lambert relight` of the first with a
//! group dimmed, each timed as a whole process (wall clock, so the relight's time includes
//! starting the program and reading and writing the file). For the simple room with
//! docs/luminaires_example.json the relit file is also checked against a bake of the dimmed
//! state (the downlights' schedule entries at dimming 0.3): each surface's area-weighted mean
//! illuminance.
//!
//! Scenes: `models/simple_room.gltf` with the documented schedule at medium, and, where
//! `../shared/models` is at hand, the Radiance office (emissive materials, `--emissive-scale
//! 179`) at draft. `cargo bench --bench relight`; writes `target/bench/relight.md`.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

fn lambert(args: &[&str]) -> f64 {
    let t0 = Instant::now();
    let out = Command::new(env!("CARGO_BIN_EXE_lambert"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("run lambert");
    assert!(
        out.status.success(),
        "lambert {}: {}",
        args.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    t0.elapsed().as_secs_f64()
}

/// Area-weighted mean illuminance of each surface of a baked file, lux.
fn means(path: &Path) -> Vec<(String, f64)> {
    lambert::io::baked::read(path)
        .unwrap()
        .unwrap()
        .mean_illuminance_by_surface()
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let dir = root.join("target/bench/relight");
    std::fs::create_dir_all(&dir).unwrap();
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let mut table = String::from(
        "| scene | quality | groups | bake with groups s | bake without s | relight s | bake / relight |\n|---|---|---:|---:|---:|---:|---:|\n",
    );
    let mut cases: Vec<(&str, Vec<String>, &str, &str)> = vec![(
        "simple room, documented schedule",
        vec![
            "models/simple_room.gltf".into(),
            "--luminaires".into(),
            "docs/luminaires_example.json".into(),
        ],
        "medium",
        "downlights=0.3",
    )];
    let office = root.join("../shared/models/radiance-office/radiance_office.gltf");
    if office.exists() {
        cases.push((
            "Radiance office",
            vec![
                office.to_string_lossy().into_owned(),
                "--emissive-scale".into(),
                "179".into(),
            ],
            "draft",
            "",
        ));
    }
    for (k, (name, scene, quality, dim)) in cases.iter().enumerate() {
        let baked = p(&format!("scene{k}.glb"));
        let report = p(&format!("scene{k}.json"));
        let mut args: Vec<&str> = vec!["bake"];
        args.extend(scene.iter().map(String::as_str));
        args.extend([
            "-o",
            &baked,
            "--quality",
            quality,
            "--report",
            &report,
            "-q",
        ]);
        let with = lambert(&args);
        let r: serde_json::Value =
            serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
        let groups: Vec<String> = r["light_groups"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| g["name"].as_str().unwrap().to_string())
            .collect();
        let plain = p(&format!("scene{k}_plain.glb"));
        let mut args: Vec<&str> = vec!["bake"];
        args.extend(scene.iter().map(String::as_str));
        args.extend([
            "-o",
            &plain,
            "--quality",
            quality,
            "--no-light-groups",
            "-q",
        ]);
        let without = lambert(&args);
        if groups.len() < 2 {
            writeln!(
                table,
                "| {name} | {quality} | {} | {with:.2} | {without:.2} | (one group: not relit) | |",
                groups.len()
            )
            .unwrap();
            continue;
        }
        let dim = if dim.is_empty() {
            format!("{}=0.3", groups[0])
        } else {
            dim.to_string()
        };
        let relit = p(&format!("scene{k}_relit.glb"));
        // The best of three: a relight is short enough for the page cache to matter.
        let relight = (0..3)
            .map(|_| lambert(&["relight", &baked, "-o", &relit, "--group", &dim]))
            .fold(f64::INFINITY, f64::min);
        writeln!(
            table,
            "| {name} | {quality} | {} | {with:.2} | {without:.2} | {relight:.3} | {:.0} |",
            groups.len(),
            with / relight
        )
        .unwrap();
    }
    // Accuracy: the simple room relit (downlights 0.3) against a bake of that state.
    let schedule: serde_json::Value =
        serde_json::from_slice(&std::fs::read(root.join("docs/luminaires_example.json")).unwrap())
            .unwrap();
    let mut dimmed = schedule.clone();
    for e in dimmed["luminaires"].as_array_mut().unwrap() {
        e["file"] = serde_json::json!(root
            .join("docs")
            .join(e["file"].as_str().unwrap())
            .to_string_lossy());
        if e["group"] == "downlights" {
            e["dimming"] = serde_json::json!(0.3);
        }
    }
    let dimmed_schedule = p("dimmed.json");
    std::fs::write(&dimmed_schedule, dimmed.to_string()).unwrap();
    let dimmed_bake = p("dimmed.glb");
    lambert(&[
        "bake",
        "models/simple_room.gltf",
        "--luminaires",
        &dimmed_schedule,
        "-o",
        &dimmed_bake,
        "--quality",
        "medium",
        "-q",
    ]);
    let mut accuracy = String::from(
        "| surface | relit lx | bake of the dimmed state lx | difference |\n|---|---:|---:|---:|\n",
    );
    for ((s, a), (_, b)) in means(&dir.join("scene0_relit.glb"))
        .iter()
        .zip(means(Path::new(&dimmed_bake)))
    {
        writeln!(
            accuracy,
            "| {s} | {a:.3} | {b:.3} | {:+.3}% |",
            100.0 * (a / b - 1.0)
        )
        .unwrap();
    }
    let text = format!(
        "## Relighting against baking again\n\n{table}\nSimple room at medium, downlights at 0.3: each surface's mean illuminance\n\n{accuracy}"
    );
    println!("{text}");
    std::fs::write(root.join("target/bench/relight.md"), text).unwrap();
}
