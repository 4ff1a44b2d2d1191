//! `lambert render`: the arguments, turned once into a `job::render::RenderJob`, and the line
//! printed from the render's report.

use super::{Bars, QualityArg};
use anyhow::{bail, Context, Result};
use lambert::io::image::Scale;
use lambert::job::render::{CameraChoice, FalseColor, ImageOutput, RenderJob, RenderReport};
use lambert::math::DVec3;
use lambert::render::RenderSettings;
use lambert::ImportOptions;
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct RenderArgs {
    /// Baked scene from `lambert bake`, or a raw .gltf/.glb (baked first, at --quality).
    pub scene: PathBuf,
    /// Output image: .png, .exr, or .hdr (a Radiance picture, its view in the header).
    #[arg(short, long)]
    pub output: PathBuf,
    /// A Radiance view, as rpict's options: "-vta -vp X Y Z -vd DX DY DZ -vu UX UY UZ -vh 180
    /// -vv 180" (types v, l, a, h); --width and --height are then the largest picture, fitted
    /// to the view's aspect.
    #[arg(long, value_name = "OPTIONS", allow_hyphen_values = true, conflicts_with_all = ["camera", "look_from", "vf"])]
    pub view: Option<String>,
    /// A Radiance view file (.vf), as --view.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["camera", "look_from"])]
    pub vf: Option<PathBuf>,
    /// A camera of the glTF, by name or index (default: the first, unless --look-from is given).
    #[arg(long)]
    pub camera: Option<String>,
    /// Eye position X,Y,Z in metres.
    #[arg(long, value_parser = super::parse_vec3, requires = "look_at", allow_hyphen_values = true)]
    pub look_from: Option<[f64; 3]>,
    /// Point looked at X,Y,Z in metres.
    #[arg(long, value_parser = super::parse_vec3, requires = "look_from", allow_hyphen_values = true)]
    pub look_at: Option<[f64; 3]>,
    /// Up direction for --look-from.
    #[arg(long, value_parser = super::parse_vec3, default_value = "0,1,0", allow_hyphen_values = true)]
    pub up: [f64; 3],
    /// Vertical field of view for --look-from, degrees.
    #[arg(long, default_value_t = 50.0)]
    pub fov: f64,
    /// Image width, pixels (1 to 16384; width x height at most 8192 x 8192).
    #[arg(long, default_value_t = 960)]
    pub width: u32,
    /// Image height, pixels (1 to 16384).
    #[arg(long, default_value_t = 540)]
    pub height: u32,
    /// Samples per pixel (antialiasing, and the glossy lobe with --specular).
    #[arg(long, default_value_t = 4)]
    pub samples: u32,
    /// Ray-traced pass for metallic, glossy and transparent materials.
    #[arg(long)]
    pub specular: bool,
    /// Exposure in EV for PNG (scene luminance x 2^EV), or `auto`.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    pub exposure: String,
    /// False-colour PNG of illuminance (lux) or luminance (cd/m2), with a legend.
    #[arg(long, value_parser = ["lux", "cd/m2"])]
    pub false_color: Option<String>,
    /// False-colour scale MIN:MAX or MIN:MAX:log.
    #[arg(long, requires = "false_color")]
    pub scale: Option<String>,
    /// Extra EXR layers: illuminance, depth (comma-separated).
    #[arg(long, value_delimiter = ',')]
    pub layers: Vec<String>,
    /// For a raw scene: quality of the bake made first.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    pub quality: QualityArg,
    /// For a raw scene: multiply emission by this.
    #[arg(long, default_value_t = 1.0)]
    pub emissive_scale: f64,
    /// For a raw scene: treat every surface as double-sided.
    #[arg(long)]
    pub two_sided: bool,
    /// JSON report of the render: rays, time, rays per second, what was skipped.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars and no summary: only errors and warnings, on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Samples per pixel at most: 4096 already resolves a glossy lobe to well under 1% noise.
const MAX_SAMPLES: u32 = 4096;

fn extension_is(path: &Path, options: &[&str]) -> bool {
    path.extension()
        .map(|e| options.iter().any(|o| e.eq_ignore_ascii_case(o)))
        .unwrap_or(false)
}

/// The job the arguments ask for.
fn job(args: &RenderArgs, threads: usize) -> Result<RenderJob> {
    let png = extension_is(&args.output, &["png"]);
    let hdr = extension_is(&args.output, &["hdr", "pic"]);
    if !png && !hdr && !extension_is(&args.output, &["exr"]) {
        bail!(
            "{}: the output must end in .png, .exr or .hdr",
            args.output.display()
        );
    }
    if args.false_color.is_some() && !png {
        bail!("{}: --false-color writes a PNG", args.output.display());
    }
    check_picture(args)?;
    let exposure_ev: Option<f64> = match args.exposure.as_str() {
        "auto" => None,
        ev => Some(
            ev.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("--exposure: '{ev}' is not a number or 'auto'"))?,
        ),
    };
    let image = image_output(args, png, hdr)?;
    let (camera, (width, height)) = camera_choice(args)?;
    Ok(RenderJob {
        scene: args.scene.clone(),
        output: args.output.clone(),
        image,
        camera,
        settings: RenderSettings {
            width,
            height,
            samples: args.samples.max(1),
            specular: args.specular,
            ..Default::default()
        },
        exposure_ev,
        raw_quality: args.quality.into(),
        raw_import: ImportOptions {
            emissive_scale: args.emissive_scale,
            two_sided: args.two_sided,
            require_light: true,
        },
        report: args.report.clone(),
        threads,
    })
}

/// The picture's size, samples, field of view and layers, each within what can be made.
fn check_picture(args: &RenderArgs) -> Result<()> {
    if args.width == 0 || args.height == 0 || args.width > 16384 || args.height > 16384 {
        bail!("--width and --height must be in 1..=16384");
    }
    // About 24 bytes a pixel are held (luminance, illuminance, depth, the 8-bit picture).
    const MAX_PIXELS: u64 = 1 << 26;
    if args.width as u64 * args.height as u64 > MAX_PIXELS {
        bail!(
            "--width {} x --height {} is {} pixels, more than {MAX_PIXELS} (8192 x 8192, about 1.6 GB held)",
            args.width,
            args.height,
            args.width as u64 * args.height as u64
        );
    }
    if args.samples == 0 || args.samples > MAX_SAMPLES {
        bail!(
            "--samples must be in 1..={MAX_SAMPLES}, got {}",
            args.samples
        );
    }
    if !(args.fov.is_finite() && args.fov > 0.0 && args.fov < 180.0) {
        bail!("--fov must be in (0, 180) degrees, got {}", args.fov);
    }
    for layer in &args.layers {
        if layer != "illuminance" && layer != "depth" {
            bail!("--layers: unknown layer '{layer}' (illuminance, depth)");
        }
    }
    Ok(())
}

/// What the output file holds: a Radiance picture, a PNG (tone-mapped or false colour) or an
/// EXR with the layers asked for.
fn image_output(args: &RenderArgs, png: bool, hdr: bool) -> Result<ImageOutput> {
    let scale = args.scale.as_deref().map(Scale::parse).transpose()?;
    Ok(if hdr {
        ImageOutput::Hdr
    } else if png {
        ImageOutput::Png {
            false_color: args.false_color.as_deref().map(|unit| {
                let what = if unit == "lux" {
                    FalseColor::Illuminance
                } else {
                    FalseColor::Luminance
                };
                (what, scale)
            }),
        }
    } else {
        let want = |l: &str| args.layers.iter().any(|x| x == l);
        ImageOutput::Exr {
            illuminance: want("illuminance"),
            depth: want("depth"),
        }
    })
}

/// The camera the arguments name (a Radiance view, a look-at, a camera of the file, or its
/// first) and the picture's size (a Radiance view fits its aspect within `--width` and
/// `--height`).
fn camera_choice(args: &RenderArgs) -> Result<(CameraChoice, (u32, u32))> {
    let radiance = match (&args.view, &args.vf) {
        (Some(text), _) => {
            Some(lambert::io::radiance::parse(text).map_err(|e| anyhow::anyhow!("--view: {e}"))?)
        }
        (None, Some(file)) => Some(lambert::io::radiance::read_view_file(file)?),
        _ => None,
    };
    let (width, height) = radiance.as_ref().map_or((args.width, args.height), |v| {
        v.fit(args.width, args.height)
    });
    let camera = match (&args.look_from, &args.look_at) {
        _ if radiance.is_some() => CameraChoice::Given(radiance.unwrap().camera),
        (Some(from), Some(at)) => CameraChoice::LookAt {
            from: DVec3::from(*from),
            at: DVec3::from(*at),
            up: DVec3::from(args.up),
            fov_deg: args.fov,
        },
        _ => match &args.camera {
            Some(key) => CameraChoice::Named(key.clone()),
            None => CameraChoice::First,
        },
    };
    Ok((camera, (width, height)))
}

/// Run `lambert render`.
pub fn run(args: RenderArgs) -> Result<()> {
    let job = job(&args, 0)?;
    let threads = super::set_threads(args.threads)?;
    let job = RenderJob { threads, ..job };
    let report = lambert::job::render::run(&job, &Bars::new(args.quiet, true))?;
    if !args.quiet && lambert::cluster::is_root() {
        print_summary(&report);
    }
    Ok(())
}

/// The image's size, the rays it took, and where it went.
fn print_summary(r: &RenderReport) {
    let (s, stats) = (&r.settings, &r.stats);
    println!(
        "rendered {} x {} x {} samples in {:.2} s: {} primary, {} secondary, {} shadow rays ({:.1} M rays/s){}",
        s.width,
        s.height,
        s.samples,
        stats.seconds,
        stats.primary_rays,
        stats.secondary_rays,
        stats.shadow_rays,
        stats.rays_per_second / 1e6,
        stats.specular_skipped.as_ref().map(|s| format!("; no specular pass: {s}")).unwrap_or_default()
    );
    println!("wrote {} (exposure {:+.2} EV)", r.output, r.exposure_ev);
}
