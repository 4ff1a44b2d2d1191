//! `lambert bake`: import a glTF, run the bake, and write the baked glTF, the sensors' CSV and
//! the JSON report. The report gains the import and output stages, so that its times cover the
//! whole command.

use super::require_extension;
use crate::error::{Error, Result};
use crate::io::baked::Extras;
use crate::io::gltf::ImportOptions;
use crate::pipeline::report::{Report, Stage};
use crate::pipeline::{BakeSettings, Observer};
use crate::radiosity::sensors::Sensor;
use std::path::PathBuf;
use std::time::Instant;

/// Everything `lambert bake` was asked to do.
#[derive(Debug, Clone)]
pub struct BakeJob {
    /// Input scene, `.gltf` or `.glb`.
    pub scene: PathBuf,
    /// Baked output, `.glb` or `.gltf` (with a `.bin` beside it).
    pub output: PathBuf,
    pub import: ImportOptions,
    pub settings: BakeSettings,
    /// Sensor points file and the CSV of their readings.
    pub points: Option<(PathBuf, PathBuf)>,
    /// JSON report.
    pub report: Option<PathBuf>,
    /// Worker threads the Embree scene is built for (0: all).
    pub threads: usize,
}

/// What the bake wrote and its report (also written as JSON when asked).
pub struct Baked {
    pub report: Report,
    pub sensors: usize,
}

/// Run the bake job.
///
/// # Errors
/// A bad output path, bad input (named), a failed bake, or an output that cannot be written.
pub fn run(job: &BakeJob, observer: &dyn Observer) -> Result<Baked> {
    let start = Instant::now();
    require_extension(&job.output, &["glb", "gltf"], ".glb or .gltf")?;
    if job.output == job.scene {
        return Err(Error::Unusable {
            path: job.output.clone(),
            message: "the output would overwrite the input".into(),
        });
    }
    let import_start = Instant::now();
    let imported = crate::io::gltf::import(&job.scene, &job.import)?;
    let import_seconds = import_start.elapsed().as_secs_f64();
    let import_memory = crate::pipeline::memory::resident_bytes();
    let sensors: Vec<Sensor> = match &job.points {
        Some((points, _)) => crate::io::points::read(points)?,
        None => Vec::new(),
    };
    let scene = &imported.scene;
    let bake = crate::pipeline::run(scene, &job.settings, &sensors, job.threads, observer)?;

    let write_start = Instant::now();
    let extras = Extras::new(&job.scene.display().to_string(), &job.settings, &bake);
    let daylight_reference = job.settings.sky.map(|s| s.horizontal_illuminance_lux);
    crate::io::baked::write(&job.output, scene, &bake, &extras, daylight_reference)?;
    if let Some((_, csv)) = &job.points {
        let text = crate::io::points::to_csv(&sensors, &bake.readings, daylight_reference);
        crate::io::write_atomic(csv, text.as_bytes())?;
    }
    let mut report = bake.report;
    let mut warnings = imported.warnings;
    warnings.append(&mut report.warnings);
    report.input = job.scene.display().to_string();
    report.output = job.output.display().to_string();
    report.stages.insert(
        0,
        Stage {
            name: "import".into(),
            seconds: import_seconds,
            rays: 0,
            memory_bytes: import_memory,
            embree_seconds: 0.0,
        },
    );
    report.warning_count = warnings.len();
    report.warnings = warnings;
    report.stages.push(Stage {
        name: "write outputs".into(),
        seconds: write_start.elapsed().as_secs_f64(),
        rays: 0,
        memory_bytes: crate::pipeline::memory::resident_bytes(),
        embree_seconds: 0.0,
    });
    report.total_seconds = start.elapsed().as_secs_f64();
    report.peak_memory_bytes = crate::pipeline::memory::peak_bytes();
    if let Some(path) = &job.report {
        let json = serde_json::to_vec_pretty(&report).unwrap_or_default();
        crate::io::write_atomic(path, &json)?;
    }
    Ok(Baked {
        report,
        sensors: sensors.len(),
    })
}
