//! How a bake grows with the scene: blocks of 1, 2, 4 and 8 closed copies of the shared
//! Radiance office (`models/make_models.py block`, glTF node instances over the office's own
//! buffers, written to target/bench), each baked by the CLI with `--report`. The table gives
//! elements (and per room), links, rays, time, peak memory and the report's measured bytes per
//! element and per link (the peak's growth while the links are built, 0 when something else
//! set the peak; and what the finished operator holds), then the exponents of time, links and memory against the element
//! count, fitted by least squares on the logarithms (issue 12 asks for no more than n^1.1).
//!
//! `cargo bench --bench scale` (draft); `LAMBERT_BENCH_QUALITY=medium cargo bench --bench scale`
//! for another quality, `LAMBERT_BENCH_COPIES=1,2,4,8,16` for other blocks.

mod shared_scenes;

use serde_json::Value;
use std::path::PathBuf;
use std::process::Command;

const OFFICE: &str = "../shared/models/radiance-office/radiance_office.gltf";

/// The least-squares slope of `ln y` against `ln x`.
fn exponent(x: &[f64], y: &[f64]) -> f64 {
    let (lx, ly): (Vec<f64>, Vec<f64>) = x.iter().zip(y).map(|(a, b)| (a.ln(), b.ln())).unzip();
    let n = lx.len() as f64;
    let (mx, my) = (lx.iter().sum::<f64>() / n, ly.iter().sum::<f64>() / n);
    let sxy: f64 = lx.iter().zip(&ly).map(|(a, b)| (a - mx) * (b - my)).sum();
    let sxx: f64 = lx.iter().map(|a| (a - mx) * (a - mx)).sum();
    sxy / sxx
}

fn main() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    if shared_scenes::shared(OFFICE).is_none() {
        return;
    }
    let quality = std::env::var("LAMBERT_BENCH_QUALITY").unwrap_or_else(|_| "draft".into());
    let copies: Vec<usize> = std::env::var("LAMBERT_BENCH_COPIES")
        .unwrap_or_else(|_| "1,2,4,8".into())
        .split(',')
        .map(|c| c.trim().parse().expect("LAMBERT_BENCH_COPIES: numbers"))
        .collect();
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_lambert"));
    let out = root.join("target/bench");
    std::fs::create_dir_all(&out).expect("target/bench");
    let mut md = String::from(
        "| copies | triangles | elements | per room | links | rays | bake s | peak MB | B/element | B/link at the peak | B/link held | energy err |\n|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n",
    );
    let (mut n, mut t, mut l, mut m) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for &k in &copies {
        // Copies in a row along x (nx = k, nz = 1): closed rooms, so each room's light is the
        // single office's.
        let block = out.join(format!("office_block_{k}.gltf"));
        let status = Command::new("python3")
            .current_dir(&root)
            .args(["models/make_models.py", "block", OFFICE])
            .arg(&block)
            .args(["--nx", &k.to_string(), "--nz", "1"])
            .status()
            .expect("python3 models/make_models.py");
        assert!(status.success(), "make_models.py block failed");
        let report = out.join(format!("office_block_{k}_{quality}.json"));
        let status = Command::new(&exe)
            .current_dir(&root)
            .arg("bake")
            .arg(&block)
            .arg("-o")
            .arg(out.join("office_block.glb"))
            .args(["--emissive-scale", "179", "--quiet", "--quality", &quality])
            .args(["--viewer-points", "0", "--report"])
            .arg(&report)
            .status()
            .expect("lambert bake");
        assert!(status.success(), "lambert bake of {k} copies failed");
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&report).expect("report"))
            .expect("report JSON");
        let c = &r["counts"];
        let elements = c["elements"].as_f64().unwrap();
        let links = c["links"].as_f64().unwrap();
        let seconds = r["total_seconds"].as_f64().unwrap();
        let peak = r["peak_memory_bytes"].as_f64().unwrap();
        md += &format!(
            "| {k} | {} | {elements} | {:.0} | {links} | {} | {seconds:.1} | {:.0} | {:.0} | {:.1} | {:.1} | {:.3}% |\n",
            c["triangles"],
            elements / k as f64,
            r["rays_total"],
            peak / 1e6,
            r["memory"]["per_element_bytes"].as_f64().unwrap_or(0.0),
            r["memory"]["per_link_bytes"].as_f64().unwrap_or(0.0),
            r["memory"]["held_bytes_per_link"].as_f64().unwrap_or(0.0),
            100.0 * r["energy"]["relative_error"].as_f64().unwrap_or(f64::NAN),
        );
        n.push(elements);
        t.push(seconds);
        l.push(links);
        m.push(peak);
    }
    if n.len() >= 2 {
        md += &format!(
            "\nFitted exponents against the element count ({quality}): time {:.2}, links {:.2}, peak memory {:.2}.\n",
            exponent(&n, &t),
            exponent(&n, &l),
            exponent(&n, &m)
        );
    }
    println!("{md}");
    std::fs::write(out.join(format!("scale_{quality}.md")), md).expect("write the table");
}
