//! The command line, one module per command: each turns its clap arguments into the library's
//! typed settings once, calls the library, and prints from the typed result. This module holds
//! what the commands share: the progress bars and the warnings as they come (`Bars`), the
//! thread pool, and the quality choice.

pub mod bake;
pub mod glare;
pub mod relight;
pub mod render;
pub mod study;
pub mod view;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lambert::error::Warning;
use lambert::pipeline::{Observer, Quality};
use std::sync::Mutex;

#[derive(Parser)]
#[command(
    name = "lambert",
    version,
    about = "Radiosity-first lighting simulation for architecture: glTF in, baked glTF, sensor illuminance and reports out."
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
    /// Solve the diffuse light of a glTF scene and write it back onto the geometry.
    #[command(after_help = "Examples:
  lambert bake models/cornell_box.gltf -o cornell_baked.glb
  lambert bake office.gltf -o office_baked.glb --emissive-scale 179 --quality high --report office.json
  lambert bake room.glb -o room_baked.gltf --points desk.pts --points-out desk.csv --solver progressive

Units: metres, luminance cd/m2, illuminance lux, intensity cd. A points file has one sensor a
line, `x y z dx dy dz` (position, then the direction the sensor faces).
Exit status: 0 on success, 2 on bad input or a failed run.")]
    Bake(bake::BakeArgs),
    /// Render images of a baked scene (or of a raw one, baked first) from any camera.
    #[command(after_help = "Examples:
  lambert render cornell_baked.glb -o cornell.png --look-from 0,1,3.9 --look-at 0,1,0 --fov 39
  lambert render office_baked.glb -o office.exr --camera 0 --layers illuminance,depth
  lambert render office_baked.glb -o office_lux.png --look-from 0.61,2.743,-2.057 --look-at 0.049,2.509,-1.263 --false-color lux --scale 10:2000:log
  lambert render scene.gltf -o view.png --specular --samples 16

PNG is tone-mapped: each channel x 2^EV (--exposure, or auto: 0.18 / log-average luminance),
then c/(1+c) and sRGB. EXR holds scene-referred luminance in cd/m2 (R, G, B), with optional
illuminance (lux) and Z (m) channels.")]
    Render(render::RenderArgs),
    /// Daylight and museum studies: skies, sun, sensor grids, metrics, reports and pictures.
    #[command(after_help = "Examples:
  lambert study docs/study_example.json
  lambert study office_study.json --time 2026-03-21T09:00 --out results
  lambert study --scene models/side_office.gltf --sky cie-overcast --out df
  lambert study --scene models/side_office.gltf --weather site.epw --out year

The study file (JSON; // comments allowed) is documented in docs/study.md. Flags override the
file: --sky replaces its cases by one daylight-factor case, --weather runs (or re-points) the
annual part over an EPW file, --time sets every case's time,
--points adds a points file. Without grids or points, a work plane 0.8 m above the floor of
the whole model, inside a 0.5 m border, is used. Results go to DIR/report.json, one CSV and
one PNG per grid and case, and one baked .glb per case.")]
    Study(study::StudyArgs),
    /// Discomfort glare: the Unified Glare Rating (CIE 117) of a baked scene's luminaires.
    #[command(after_help = "Example:
  lambert glare room_baked.glb --observer 2.5,1.2,3.5 --view 0,0,-1

UGR = 8 log10(0.25 / L_b sum(L^2 omega / p^2)) over the luminaires with photometry that the
eye sees unblocked in front of it: L their luminance toward the eye (intensity over the
projected luminous area), omega that area's solid angle, p the Guth position index; L_b the
background luminance, the bake's mean luminance over the eye's hemisphere (docs/luminaires.md).")]
    Glare(glare::GlareArgs),
    /// Dim or switch a baked file's light groups without solving again.
    #[command(after_help = "Examples:
  lambert relight room_baked.glb --list
  lambert relight room_baked.glb -o evening.glb --group downlights=0.3 --group daylight=0

A bake keeps each light group's part of the light (a luminaire group, each other glTF light by
its name, each emissive material, the daylight) when it has two groups or more. The factors
multiply the light as baked (groups not named keep 1; 0 is off); the result equals a bake of
the dimmed scene within 0.5% (docs/luminaires.md).")]
    Relight(relight::RelightArgs),
    /// A baked file as one self-contained HTML page to orbit, read and share.
    #[command(after_help = "Example:
  lambert view room_baked.glb -o room.html

The page needs no network and no server: open it from the disk. Drag to orbit, right-drag or
shift-drag to pan, wheel to zoom; the glTF's cameras are buttons; show display colour or false
colour of illuminance (lx) or luminance (cd/m2), linear or log; click a surface to read its
illuminance and luminance as the bake stores them.")]
    View(view::ViewArgs),
}

/// Speed against accuracy.
#[derive(Clone, Copy, ValueEnum)]
pub enum QualityArg {
    Draft,
    Medium,
    High,
}

impl From<QualityArg> for Quality {
    fn from(q: QualityArg) -> Quality {
        match q {
            QualityArg::Draft => Quality::Draft,
            QualityArg::Medium => Quality::Medium,
            QualityArg::High => Quality::High,
        }
    }
}

/// Start the global thread pool with `threads` workers (none given or 0: all cores); returns
/// the count for the Embree scene (0: all).
pub fn set_threads(threads: Option<usize>) -> Result<usize> {
    if let Some(t) = threads {
        if t == 0 || t > 4096 {
            anyhow::bail!("--threads must be in 1..=4096, got {t} (leave it out for all cores)");
        }
    }
    // Ranks of an MPI run that share a machine share its cores: each takes its part unless
    // `--threads` says otherwise.
    let threads = threads.unwrap_or_else(lambert::cluster::threads_per_rank);
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .context("cannot start the worker threads")?;
    }
    Ok(threads)
}

/// `X,Y,Z` as three finite numbers.
pub fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
    let v: Vec<f64> = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<f64>()
                .map_err(|_| format!("'{p}' is not a number"))
        })
        .collect::<std::result::Result<_, _>>()?;
    if v.len() != 3 || v.iter().any(|x| !x.is_finite()) {
        return Err(format!("expected X,Y,Z, got '{s}'"));
    }
    Ok([v[0], v[1], v[2]])
}

/// Progress bars on stderr, one per stage, and the warnings as they come (the first dozen).
pub struct Bars {
    quiet: bool,
    warnings: bool,
    bar: Mutex<Option<ProgressBar>>,
    warned: std::sync::atomic::AtomicUsize,
}

impl Bars {
    /// Bars unless `quiet`; warnings printed when `warnings`. Ranks of an MPI run other than
    /// 0 stay silent: rank 0 speaks for the run.
    pub fn new(quiet: bool, warnings: bool) -> Bars {
        let root = lambert::cluster::is_root();
        Bars {
            quiet: quiet || !root,
            warnings: warnings && root,
            bar: Mutex::new(None),
            warned: std::sync::atomic::AtomicUsize::new(0),
        }
    }
}

impl Observer for Bars {
    fn begin(&self, stage: &str, total: u64) {
        if self.quiet {
            return;
        }
        let bar = if total > 0 {
            let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{msg:40} [{bar:30}] {pos}/{len} {elapsed_precise} eta {eta}",
                )
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
            );
            b
        } else {
            let b = ProgressBar::with_draw_target(None, ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template("{spinner} {msg:40} {elapsed_precise}")
                    .unwrap_or_else(|_| ProgressStyle::default_spinner()),
            );
            b.enable_steady_tick(std::time::Duration::from_millis(200));
            b
        };
        bar.set_message(stage.to_string());
        *self.bar.lock().unwrap_or_else(|p| p.into_inner()) = Some(bar);
    }

    fn advance(&self, done: u64) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|p| p.into_inner()).as_ref() {
            b.set_position(done);
        }
    }

    fn end(&self) {
        if let Some(b) = self.bar.lock().unwrap_or_else(|p| p.into_inner()).take() {
            b.finish_and_clear();
        }
    }

    fn note(&self, text: &str) {
        if !self.quiet {
            eprintln!("{text}");
        }
    }

    fn warn(&self, warning: &Warning) {
        if !self.warnings {
            return;
        }
        let k = self
            .warned
            .fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let bar = self.bar.lock().unwrap_or_else(|p| p.into_inner());
        let line = match k {
            0..12 => format!("warning: {warning}"),
            12 => "warning: ... more warnings not shown (the report lists them all)".into(),
            _ => return,
        };
        match bar.as_ref() {
            Some(b) => b.suspend(|| eprintln!("{line}")),
            None => eprintln!("{line}"),
        }
    }
}
