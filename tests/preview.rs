//! `--preview-every`: while a bake runs, its state so far is handed out as a per-vertex bake
//! (the direct light alone, then each sweep of the solve) and written to the output path;
//! the finished bake replaces it. The previews must be what they say: the direct-only preview
//! is the finished bake without its inter-reflection, the solve's previews approach the
//! finished bake as their residual falls, and a written preview is a baked file that reads back.

mod common;
use common::*;
use lambert::pipeline::{run, BakeSettings, Observer, Preview, Quality};
use lambert::radiosity::bake::Baked;
use std::sync::Mutex;

/// Area-weighted mean illuminance of a per-vertex bake, lux.
fn mean_lux(baked: &Baked) -> f64 {
    baked.summary().mean_lux
}

/// Keeps every preview's state, residual and mean illuminance; writes the first solve preview.
struct Recorder {
    seen: Mutex<Vec<(String, f64, f64)>>,
    written: std::path::PathBuf,
}

impl Observer for Recorder {
    fn preview_due(&self) -> bool {
        true
    }
    fn preview(&self, p: &Preview) {
        let mut seen = self.seen.lock().unwrap();
        if p.state.starts_with("solve") && !self.written.exists() {
            let settings = BakeSettings::preset(Quality::Draft);
            let extras = lambert::io::baked::Extras::preview("test", &settings, p);
            lambert::io::baked::write(&self.written, p.scene, p.baked, &extras, None).unwrap();
        }
        seen.push((p.state.clone(), p.residual, mean_lux(p.baked)));
    }
}

#[test]
fn previews_show_the_direct_light_then_each_sweep_of_the_solve() {
    // The furnished office (walls 0.6, ceiling 0.8): inter-reflection is a large share of the
    // light, so the direct-only preview and the sweeps differ visibly.
    let scene = furnished_office();
    let dir = std::env::temp_dir().join(format!("lambert-preview-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = dir.join("preview.glb");
    let _ = std::fs::remove_file(&written);
    let recorder = Recorder {
        seen: Mutex::new(Vec::new()),
        written: written.clone(),
    };
    let bake = run(
        &scene,
        &BakeSettings::preset(Quality::Draft),
        &[],
        0,
        &recorder,
    )
    .unwrap();
    let seen = recorder.seen.into_inner().unwrap();
    let last = mean_lux(&bake.baked);
    assert!(seen.len() >= 3, "{seen:?}");
    // First the direct light alone: the finished bake less what its elements gather.
    let (state, _, direct) = &seen[0];
    assert!(state.starts_with("direct light only"), "{state}");
    let direct_share = bake
        .mesh
        .elements
        .iter()
        .zip(&bake.direct_illuminance)
        .map(|(e, d)| e.area_m2 * lambert::math::luminance(*d))
        .sum::<f64>()
        / bake
            .mesh
            .elements
            .iter()
            .zip(
                bake.direct_illuminance
                    .iter()
                    .zip(&bake.indirect_illuminance),
            )
            .map(|(e, (d, i))| e.area_m2 * lambert::math::luminance(*d + *i))
            .sum::<f64>();
    assert!(
        (direct / last / direct_share - 1.0).abs() < 0.02,
        "direct-only preview {direct:.1} lux, finished {last:.1} lux, direct share {direct_share:.3}"
    );
    // Then the sweeps: residuals fall, and the light rises to the finished bake's.
    let sweeps: Vec<_> = seen[1..].iter().collect();
    assert!(
        sweeps.iter().all(|s| s.0.starts_with("solve: sweep")),
        "{sweeps:?}"
    );
    for w in sweeps.windows(2) {
        assert!(w[1].1 <= w[0].1 && w[1].2 >= w[0].2 * 0.999, "{w:?}");
    }
    let (_, residual, final_preview) = sweeps.last().unwrap();
    assert!(*residual <= 1e-4, "{residual}");
    assert!(
        (final_preview / last - 1.0).abs() < 1e-3,
        "{final_preview} against {last}"
    );
    // The written preview reads back as a baked file and says it is a preview.
    let read = lambert::io::baked::read(&written)
        .unwrap()
        .expect("a baked file");
    assert_eq!(
        read.triangles.len(),
        bake.baked
            .groups
            .iter()
            .map(|g| g.indices.len() / 3)
            .sum::<usize>()
    );
    let text = String::from_utf8_lossy(&std::fs::read(&written).unwrap()).to_string();
    assert!(
        text.contains("\"preview\":\"solve: sweep 1"),
        "no preview state in the extras"
    );
}
