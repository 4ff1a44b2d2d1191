//! `lambert bake`: import a glTF, run the bake, and write the baked glTF, the sensors' CSV and
//! the JSON report. The report gains the import and output stages, so that its times cover the
//! whole command.

use super::require_extension;
use crate::daylight::sky::Sky;
use crate::error::{Error, Result};
use crate::io::baked::Extras;
use crate::io::gltf::ImportOptions;
use crate::io::Outputs;
use crate::pipeline::report::{Report, Stage};
use crate::pipeline::{BakeSettings, Observer, Preview};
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
    /// How the scene is read.
    pub import: ImportOptions,
    /// The bake's settings.
    pub settings: BakeSettings,
    /// The daylight the scene is given (`--sky`): `None` for its own lights alone.
    pub sky: Option<Sky>,
    /// Sensor points file and the CSV of their readings.
    pub points: Option<(PathBuf, PathBuf)>,
    /// A luminaire schedule (`io::luminaires`) adding luminaires to the scene's lights.
    pub luminaires: Option<PathBuf>,
    /// JSON report.
    pub report: Option<PathBuf>,
    /// Worker threads the Embree scene is built for (0: all).
    pub threads: usize,
    /// Write the state so far to `output` (atomically) at most this often while the bake runs,
    /// seconds (`--preview-every`): the direct light first, then the solve's sweeps or shots.
    pub preview_every: Option<f64>,
}

/// An observer that forwards to `inner` and writes previews to the output path.
struct PreviewWriter<'a> {
    inner: &'a dyn Observer,
    job: &'a BakeJob,
    every: std::time::Duration,
    last: std::sync::Mutex<Instant>,
    /// The first error of a preview write: the bake goes on, and the error is the command's.
    failed: std::sync::Mutex<Option<Error>>,
}

impl Observer for PreviewWriter<'_> {
    fn begin(&self, stage: &str, total: u64) {
        self.inner.begin(stage, total)
    }
    fn advance(&self, done: u64) {
        self.inner.advance(done)
    }
    fn end(&self) {
        self.inner.end()
    }
    fn note(&self, text: &str) {
        self.inner.note(text)
    }
    fn warn(&self, warning: &crate::error::Warning) {
        self.inner.warn(warning)
    }
    fn preview_due(&self) -> bool {
        let last = self.last.lock().unwrap_or_else(|p| p.into_inner());
        last.elapsed() >= self.every && self.failed.lock().map(|f| f.is_none()).unwrap_or(false)
    }
    fn preview(&self, preview: &Preview) {
        let source = self.job.scene.display().to_string();
        let extras = Extras::preview(&source, &self.job.settings, preview);
        let daylight_reference = self.job.sky.map(|s| s.horizontal_illuminance_lux);
        let written = crate::io::baked::write(
            &self.job.output,
            preview.scene,
            preview.baked,
            &extras,
            daylight_reference,
        );
        match written {
            Ok(()) => self.inner.note(&format!(
                "preview: wrote {} ({})",
                self.job.output.display(),
                preview.state
            )),
            Err(e) => {
                if let Ok(mut f) = self.failed.lock() {
                    f.get_or_insert(e);
                }
            }
        }
        *self.last.lock().unwrap_or_else(|p| p.into_inner()) = Instant::now();
    }
}

/// What the bake wrote and its report (also written as JSON when asked).
pub struct Baked {
    /// The bake's report, with import and output stages.
    pub report: Report,
    /// Sensors read.
    pub sensors: usize,
}

/// Run the bake job.
///
/// # Errors
/// A bad output path, bad input (named), a failed bake, or an output that cannot be written.
// Long: the job's steps in order (plan, import, bake, write), each timed for the report.
pub fn run(job: &BakeJob, observer: &dyn Observer) -> Result<Baked> {
    let start = Instant::now();
    let (mut outputs, scheduled) = plan(job)?;
    let import_start = Instant::now();
    let mut import = job.import.clone();
    import.require_light &= scheduled.is_empty();
    let mut imported = crate::io::gltf::import(&job.scene, &import)?;
    for (light, name) in scheduled {
        imported.scene.push_light(light, name);
    }
    let import_stage = Stage {
        name: "import".into(),
        seconds: import_start.elapsed().as_secs_f64(),
        rays: 0,
        memory_bytes: crate::pipeline::memory::resident_bytes(),
        peak_bytes: crate::pipeline::memory::peak_bytes(),
        embree_seconds: 0.0,
    };
    let sensors: Vec<Sensor> = match &job.points {
        Some((points, _)) => crate::io::points::read(points)?,
        None => Vec::new(),
    };
    let mut import_warnings = imported.warnings.clone();
    for w in &import_warnings {
        observer.warn(w);
    }
    let scene = &lit_scene(job, imported.scene, observer, &mut import_warnings);
    let bake = bake_observed(job, scene, &sensors, observer)?;

    let write_start = Instant::now();
    let extras = Extras::new(&job.scene.display().to_string(), &job.settings, &bake);
    let daylight_reference = job.sky.map(|s| s.horizontal_illuminance_lux);
    let baked_files =
        crate::io::baked::encode(&job.output, scene, &bake.baked, &extras, daylight_reference)?;
    baked_files.stage(&mut outputs)?;
    if let Some((_, csv)) = &job.points {
        let text = crate::io::points::to_csv(&sensors, &bake.readings, daylight_reference);
        outputs.stage(csv, text.as_bytes())?;
    }
    let mut report = bake.report;
    for w in &report.warnings {
        observer.warn(w);
    }
    let mut warnings = import_warnings;
    warnings.append(&mut report.warnings);
    report.input = job.scene.display().to_string();
    report.output = job.output.display().to_string();
    report.stages.insert(0, import_stage);
    report.warning_count = warnings.len();
    report.warnings = warnings;
    report.stages.push(Stage {
        name: "write outputs".into(),
        seconds: write_start.elapsed().as_secs_f64(),
        rays: 0,
        memory_bytes: crate::pipeline::memory::resident_bytes(),
        peak_bytes: crate::pipeline::memory::peak_bytes(),
        embree_seconds: 0.0,
    });
    report.total_seconds = start.elapsed().as_secs_f64();
    report.peak_memory_bytes = crate::pipeline::memory::peak_bytes();
    if let Some(path) = &job.report {
        let json = serde_json::to_vec_pretty(&report).unwrap_or_default();
        outputs.stage(path, &json)?;
    }
    outputs.commit()?;
    baked_files.remove_replaced();
    Ok(Baked {
        report,
        sensors: sensors.len(),
    })
}

/// The job's outputs, each checked against its inputs (the scene's files, the points, the
/// luminaire schedule's photometry) before any work, and the schedule's luminaires.
fn plan(job: &BakeJob) -> Result<(Outputs, Vec<(crate::scene::light::Light, String)>)> {
    require_extension(&job.output, &["glb", "gltf"], ".glb or .gltf")?;
    let mut inputs = crate::io::gltf::files_of(&job.scene);
    let mut targets = vec![&job.output];
    if let Some((points, csv)) = &job.points {
        inputs.push(points.clone());
        targets.push(csv);
    }
    targets.extend(&job.report);
    let scheduled = match &job.luminaires {
        Some(schedule) => {
            let (lights, files) = crate::io::luminaires::read(schedule)?;
            inputs.extend(files);
            lights
        }
        None => Vec::new(),
    };
    Ok((Outputs::plan(&inputs, &targets)?, scheduled))
}

/// The scene as the job lights it, given its sky. Under a sky the readings are daylight
/// factors, which are daylight alone: the model's lamps are switched off, as in a study's
/// daylight-factor case, and the user is told.
fn lit_scene(
    job: &BakeJob,
    imported: crate::scene::Scene,
    observer: &dyn Observer,
    warnings: &mut Vec<crate::error::Warning>,
) -> crate::scene::Scene {
    let mut scene = if job.sky.is_some() && imported.has_light() {
        let off = crate::error::Warning::new(
            "--sky",
            "the model's lamps and emissive surfaces are off: the bake and its daylight factors are daylight alone (bake without --sky for electric light, or use a study case for both)",
        );
        observer.warn(&off);
        warnings.push(off);
        imported.daylight_only()
    } else {
        imported
    };
    scene.sky = job.sky;
    scene
}

/// The bake, with previews written to the output while it runs when the job asks for them
/// (a preview that could not be written fails the job once the bake ends).
fn bake_observed(
    job: &BakeJob,
    scene: &crate::scene::Scene,
    sensors: &[Sensor],
    observer: &dyn Observer,
) -> Result<crate::pipeline::Bake> {
    let writer = job.preview_every.map(|every| PreviewWriter {
        inner: observer,
        job,
        // Clamped: a duration past about 1.8e19 s would panic, and 1e9 s is never reached.
        every: std::time::Duration::from_secs_f64(every.clamp(0.0, 1e9)),
        last: std::sync::Mutex::new(Instant::now()),
        failed: std::sync::Mutex::new(None),
    });
    let observing: &dyn Observer = match &writer {
        Some(w) => w,
        None => observer,
    };
    let bake = crate::pipeline::run(scene, &job.settings, sensors, job.threads, observing)?;
    if let Some(e) = writer.and_then(|w| w.failed.into_inner().ok().flatten()) {
        return Err(e);
    }
    Ok(bake)
}
