//! `lambert render`: read a baked glTF (or bake a raw one first), render it from a camera, and
//! write a PNG (tone-mapped or false colour), an OpenEXR image or a Radiance picture, and
//! optionally a JSON report.

use super::require_extension;
use crate::error::{Error, Result};
use crate::io::gltf::ImportOptions;
use crate::io::image::{self, Scale};
use crate::math::{luminance, DVec3};
use crate::pipeline::{BakeSettings, Choices, Observer, Quality};
use crate::render::{self, RenderScene, RenderSettings, RenderStats, View};
use crate::scene::{Camera, Projection};
use serde::Serialize;
use std::path::PathBuf;
use std::time::Instant;

/// Which camera to render from.
#[derive(Debug, Clone)]
pub enum CameraChoice {
    /// The file's first camera.
    First,
    /// A camera of the file, by name or index.
    Named(String),
    /// A camera given whole (a Radiance view, `-vf`).
    Given(Camera),
    /// An eye at `from` looking at `at`, `up` up, with a vertical field of view in degrees.
    LookAt {
        /// The eye, metres.
        from: DVec3,
        /// The point looked at, metres.
        at: DVec3,
        /// Which way is up.
        up: DVec3,
        /// Vertical field of view, degrees.
        fov_deg: f64,
    },
}

/// What a false-colour image shows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FalseColor {
    /// Illuminance on the surface seen, lux.
    Illuminance,
    /// Luminance seen, cd/m2.
    Luminance,
}

impl FalseColor {
    fn unit(self) -> &'static str {
        match self {
            FalseColor::Illuminance => "lux",
            FalseColor::Luminance => "cd/m2",
        }
    }
}

/// The image to write.
#[derive(Debug, Clone)]
pub enum ImageOutput {
    /// Tone-mapped PNG, or false colour on `scale` (default: 0 to the largest value).
    Png {
        /// False colour of a quantity on a scale, instead of the tone-mapped picture.
        false_color: Option<(FalseColor, Option<Scale>)>,
    },
    /// Scene-referred OpenEXR with optional illuminance and depth layers.
    Exr {
        /// With the illuminance layer.
        illuminance: bool,
        /// With the depth layer.
        depth: bool,
    },
    /// Radiance RGBE picture, with its view in the header.
    Hdr,
}

/// Everything `lambert render` was asked to do.
#[derive(Debug, Clone)]
pub struct RenderJob {
    /// A baked file, or a raw scene baked first with `raw_quality` and `raw_import`.
    pub scene: PathBuf,
    /// The image to write (`.png`, `.exr`, `.hdr`).
    pub output: PathBuf,
    /// What the image holds.
    pub image: ImageOutput,
    /// Which camera.
    pub camera: CameraChoice,
    /// Size, samples, the specular pass.
    pub settings: RenderSettings,
    /// PNG exposure in EV (luminance x 2^EV); `None`: automatic.
    pub exposure_ev: Option<f64>,
    /// The quality a raw scene is baked at first.
    pub raw_quality: Quality,
    /// How a raw scene is read.
    pub raw_import: ImportOptions,
    /// Where the JSON report goes, if anywhere.
    pub report: Option<PathBuf>,
    /// Worker threads (0: all).
    pub threads: usize,
}

/// The render's report: what was rendered, how, and what it cost.
#[derive(Debug, Clone, Serialize)]
pub struct RenderReport {
    /// The scene file.
    pub input: String,
    /// The image written.
    pub output: String,
    /// How it was rendered.
    pub settings: RenderSettings,
    /// The exposure used, EV.
    pub exposure_ev: f64,
    /// Rays and time.
    pub stats: RenderStats,
    /// Wall seconds of the whole job.
    pub total_seconds: f64,
}

/// Run the render job.
///
/// # Errors
/// A bad output path, an unreadable scene, no such camera, or an image that cannot be written.
pub fn run(job: &RenderJob, observer: &dyn Observer) -> Result<RenderReport> {
    let start = Instant::now();
    match job.image {
        ImageOutput::Png { .. } => require_extension(&job.output, &["png"], ".png")?,
        ImageOutput::Exr { .. } => require_extension(&job.output, &["exr"], ".exr")?,
        ImageOutput::Hdr => require_extension(&job.output, &["hdr", "pic"], ".hdr or .pic")?,
    }
    let mut targets = vec![&job.output];
    targets.extend(&job.report);
    let mut outputs = crate::io::Outputs::plan(&crate::io::gltf::files_of(&job.scene), &targets)?;
    let scene = scene(job, observer)?;
    let view = View::new(&camera(job, &scene)?)?;
    let vis = scene.visibility(job.threads)?;
    observer.begin("render", job.settings.height as u64);
    let rendered = render::render(&scene, &vis, &view, &job.settings, &|d| observer.advance(d));
    observer.end();
    let ev = job
        .exposure_ev
        .unwrap_or_else(|| image::auto_exposure(&rendered.luminance));
    outputs.stage(&job.output, &image_bytes(job, &rendered, &view, ev)?)?;
    let report = RenderReport {
        input: job.scene.display().to_string(),
        output: job.output.display().to_string(),
        settings: job.settings,
        exposure_ev: ev,
        stats: rendered.stats,
        total_seconds: start.elapsed().as_secs_f64(),
    };
    if let Some(path) = &job.report {
        let json = serde_json::to_vec_pretty(&report).unwrap_or_default();
        outputs.stage(path, &json)?;
    }
    outputs.commit()?;
    Ok(report)
}

/// The baked file as a scene to render, or a raw scene baked first.
fn scene(job: &RenderJob, observer: &dyn Observer) -> Result<RenderScene> {
    if let Some(s) = crate::io::baked::read(&job.scene)? {
        return Ok(s);
    }
    let imported = crate::io::gltf::import(&job.scene, &job.raw_import)?;
    let settings = BakeSettings::chosen(&Choices::preset(job.raw_quality));
    let bake = crate::pipeline::run(&imported.scene, &settings, &[], job.threads, observer)?;
    observer.note(&format!(
        "baked {} first: {} elements, residual {:.2e}",
        job.scene.display(),
        bake.report.counts.elements,
        bake.solution.residual
    ));
    Ok(RenderScene::from_bake(&imported.scene, &bake))
}

/// The camera the job asks for.
fn camera(job: &RenderJob, scene: &RenderScene) -> Result<Camera> {
    let key = match &job.camera {
        CameraChoice::LookAt {
            from,
            at,
            up,
            fov_deg,
        } => {
            return Ok(Camera {
                name: "--look-from".into(),
                position: *from,
                forward: (*at - *from).normalize_or_zero(),
                up: *up,
                projection: Projection::Perspective {
                    yfov: fov_deg.to_radians(),
                },
            })
        }
        CameraChoice::Given(camera) => return Ok(camera.clone()),
        CameraChoice::First => None,
        CameraChoice::Named(key) => Some(key),
    };
    let found = match key {
        Some(key) => scene
            .cameras
            .iter()
            .position(|c| &c.name == key)
            .or_else(|| {
                key.parse::<usize>()
                    .ok()
                    .filter(|&i| i < scene.cameras.len())
            }),
        None => (!scene.cameras.is_empty()).then_some(0),
    };
    if let Some(i) = found {
        return Ok(scene.cameras[i].clone());
    }
    let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
    let what = match key {
        Some(key) => format!(
            "no camera '{key}' (cameras: {})",
            if names.is_empty() {
                "none".into()
            } else {
                names.join(", ")
            }
        ),
        None => "the scene has no camera".into(),
    };
    Err(Error::Unusable {
        path: job.scene.clone(),
        message: format!("{what}; give --look-from X,Y,Z --look-at X,Y,Z"),
    })
}

/// The image's bytes: tone-mapped or false-colour PNG, or EXR with its layers.
fn image_bytes(
    job: &RenderJob,
    rendered: &render::Rendered,
    view: &View,
    ev: f64,
) -> Result<Vec<u8>> {
    let (w, h) = (job.settings.width, job.settings.height);
    match &job.image {
        ImageOutput::Hdr => Ok(image::hdr(
            w,
            h,
            &rendered.luminance,
            Some(&view.radiance(w as f64 / h as f64)),
        )),
        ImageOutput::Png {
            false_color: Some((what, scale)),
        } => {
            let values: Vec<f64> = match what {
                FalseColor::Illuminance => rendered.illuminance.iter().map(|&v| v as f64).collect(),
                FalseColor::Luminance => rendered
                    .luminance
                    .iter()
                    .map(|c| luminance(DVec3::new(c[0] as f64, c[1] as f64, c[2] as f64)))
                    .collect(),
            };
            let scale = scale.unwrap_or_else(|| {
                let max = values.iter().cloned().fold(0.0, f64::max).max(1e-9);
                Scale {
                    min: 0.0,
                    max,
                    log: false,
                }
            });
            image::false_color(w, h, &values, &scale, what.unit()).png(&job.output)
        }
        ImageOutput::Png { false_color: None } => {
            image::tone_map(w, h, &rendered.luminance, ev).png(&job.output)
        }
        ImageOutput::Exr { illuminance, depth } => image::exr(
            &job.output,
            w,
            h,
            &rendered.luminance,
            illuminance.then_some(&rendered.illuminance[..]),
            depth.then_some(&rendered.depth[..]),
        ),
    }
}
