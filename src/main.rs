//! The `lambert` command: parse arguments, call the library, print a summary, set the exit
//! code (0 success, 2 error).

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand, ValueEnum};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use lambert::error::Warning;
use lambert::pipeline::{BakeSettings, Observer, Quality};
use lambert::solve::SolverKind;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

#[derive(Parser)]
#[command(
    name = "lambert",
    version,
    about = "Radiosity-first lighting simulation for architecture: glTF in, baked glTF, sensor illuminance and reports out."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Solve the diffuse light of a glTF scene and write it back onto the geometry.
    #[command(after_help = "Examples:
  lambert bake ../shared/models/cornell-box/cornell_box.gltf -o cornell_baked.glb
  lambert bake office.gltf -o office_baked.glb --emissive-scale 179 --quality high --report office.json
  lambert bake room.glb -o room_baked.gltf --points desk.pts --points-out desk.csv --solver progressive

Units: metres, luminance cd/m2, illuminance lux, intensity cd. A points file has one sensor a
line, `x y z dx dy dz` (position, then the direction the sensor faces).
Exit status: 0 on success, 2 on bad input or a failed run.")]
    Bake(BakeArgs),
    /// Render images of a baked scene (or of a raw one, baked first) from any camera.
    #[command(after_help = "Examples:
  lambert render cornell_baked.glb -o cornell.png --look-from 0,1,3.9 --look-at 0,1,0 --fov 39
  lambert render office_baked.glb -o office.exr --camera 0 --layers illuminance,depth
  lambert render office_baked.glb -o office_lux.png --look-from 0.61,2.743,-2.057 --look-at 0.049,2.509,-1.263 --false-color lux --scale 10:2000:log
  lambert render scene.gltf -o view.png --specular --samples 16

PNG is tone-mapped: each channel x 2^EV (--exposure, or auto: 0.18 / log-average luminance),
then c/(1+c) and sRGB. EXR holds scene-referred luminance in cd/m2 (R, G, B), with optional
illuminance (lux) and Z (m) channels.")]
    Render(RenderArgs),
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
    Study(StudyArgs),
}

#[derive(clap::Args)]
struct StudyArgs {
    /// Study file (JSON); optional when --scene and --sky or --weather are given.
    study: Option<PathBuf>,
    /// The glTF scene (overrides the file's).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// One daylight-factor case under this sky instead of the file's cases.
    #[arg(long, value_parser = ["cie-overcast", "uniform"])]
    sky: Option<String>,
    /// An annual run over this EPW weather file (replaces the file's `annual` weather).
    #[arg(long)]
    weather: Option<PathBuf>,
    /// Local clock time YYYY-MM-DDTHH:MM for every case.
    #[arg(long)]
    time: Option<String>,
    /// Site latitude, degrees north.
    #[arg(long, allow_hyphen_values = true)]
    latitude: Option<f64>,
    /// Site longitude, degrees east.
    #[arg(long, allow_hyphen_values = true)]
    longitude: Option<f64>,
    /// Hours ahead of UTC of the clock times.
    #[arg(long, allow_hyphen_values = true)]
    time_zone: Option<f64>,
    /// True north, degrees from model -Z toward +X.
    #[arg(long, allow_hyphen_values = true)]
    north: Option<f64>,
    #[arg(long)]
    ground_reflectance: Option<f64>,
    /// A points file to add (`x y z dx dy dz` a line).
    #[arg(long)]
    points: Vec<PathBuf>,
    #[arg(long, value_enum)]
    quality: Option<QualityArg>,
    /// Output directory (default: the study's, or <study>_results beside it).
    #[arg(long)]
    out: Option<PathBuf>,
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long, short)]
    quiet: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// Baked scene from `lambert bake`, or a raw .gltf/.glb (baked first, at --quality).
    scene: PathBuf,
    /// Output image, .png or .exr.
    #[arg(short, long)]
    output: PathBuf,
    /// A camera of the glTF, by name or index (default: the first, unless --look-from is given).
    #[arg(long)]
    camera: Option<String>,
    /// Eye position X,Y,Z in metres.
    #[arg(long, value_parser = parse_vec3, requires = "look_at", allow_hyphen_values = true)]
    look_from: Option<[f64; 3]>,
    /// Point looked at X,Y,Z in metres.
    #[arg(long, value_parser = parse_vec3, requires = "look_from", allow_hyphen_values = true)]
    look_at: Option<[f64; 3]>,
    /// Up direction for --look-from.
    #[arg(long, value_parser = parse_vec3, default_value = "0,1,0", allow_hyphen_values = true)]
    up: [f64; 3],
    /// Vertical field of view for --look-from, degrees.
    #[arg(long, default_value_t = 50.0)]
    fov: f64,
    #[arg(long, default_value_t = 960)]
    width: u32,
    #[arg(long, default_value_t = 540)]
    height: u32,
    /// Samples per pixel (antialiasing, and the glossy lobe with --specular).
    #[arg(long, default_value_t = 4)]
    samples: u32,
    /// Ray-traced pass for metallic, glossy and transparent materials.
    #[arg(long)]
    specular: bool,
    /// Exposure in EV for PNG (scene luminance x 2^EV), or `auto`.
    #[arg(long, default_value = "auto", allow_hyphen_values = true)]
    exposure: String,
    /// False-colour PNG of illuminance (lux) or luminance (cd/m2), with a legend.
    #[arg(long, value_parser = ["lux", "cd/m2"])]
    false_color: Option<String>,
    /// False-colour scale MIN:MAX or MIN:MAX:log.
    #[arg(long, requires = "false_color")]
    scale: Option<String>,
    /// Extra EXR layers: illuminance, depth (comma-separated).
    #[arg(long, value_delimiter = ',')]
    layers: Vec<String>,
    /// For a raw scene: quality of the bake made first.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    quality: QualityArg,
    /// For a raw scene: multiply emission by this.
    #[arg(long, default_value_t = 1.0)]
    emissive_scale: f64,
    /// For a raw scene: treat every surface as double-sided.
    #[arg(long)]
    two_sided: bool,
    /// JSON report of the render: rays, time, rays per second, what was skipped.
    #[arg(long)]
    report: Option<PathBuf>,
    #[arg(long)]
    threads: Option<usize>,
    #[arg(long, short)]
    quiet: bool,
}

fn parse_vec3(s: &str) -> std::result::Result<[f64; 3], String> {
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

#[derive(clap::Args)]
struct BakeArgs {
    /// Input scene, .gltf or .glb.
    scene: PathBuf,
    /// Output baked scene, .glb or .gltf (a .gltf gets a .bin beside it).
    #[arg(short, long)]
    output: PathBuf,
    /// Speed against accuracy.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    quality: QualityArg,
    #[arg(long, value_enum, default_value_t = SolverArg::GaussSeidel)]
    solver: SolverArg,
    /// Relative residual at which the solver stops.
    #[arg(long, default_value_t = 1e-4)]
    tolerance: f64,
    /// Sensor points file (`x y z dx dy dz` a line).
    #[arg(long, requires = "points_out")]
    points: Option<PathBuf>,
    /// CSV of illuminance at the sensors, one line each, in order.
    #[arg(long, requires = "points")]
    points_out: Option<PathBuf>,
    /// JSON report: timings, counts, rays, memory, residuals, energy balance, warnings.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Multiply emission by this (Radiance W/sr/m2 to cd/m2: 179).
    #[arg(long, default_value_t = 1.0)]
    emissive_scale: f64,
    /// Treat every surface as double-sided.
    #[arg(long)]
    two_sided: bool,
    /// Daylight: a sky seen through the openings of the model (+Y up). The CSV then has a
    /// daylight factor column (illuminance / unobstructed horizontal illuminance x 100).
    #[arg(long, value_enum)]
    sky: Option<SkyArg>,
    /// Unobstructed horizontal illuminance of the sky, lux.
    #[arg(long, default_value_t = 10_000.0, requires = "sky")]
    sky_illuminance: f64,
    /// Reflectance of the ground below the horizon.
    #[arg(long, default_value_t = 0.2, requires = "sky")]
    ground_reflectance: f64,
    /// CIE standard general sky type, 1 (overcast) to 15 (clear, turbid).
    #[arg(long, requires = "sky")]
    sky_type: Option<u8>,
    /// Sun altitude above the horizon for --sky cie-general, degrees.
    #[arg(long, requires = "sky")]
    sun_altitude: Option<f64>,
    /// Sun azimuth from north toward east for --sky cie-general, degrees (model frame: north is
    /// -Z, east is +X, +Y up).
    #[arg(long, requires = "sky", allow_hyphen_values = true)]
    sun_azimuth: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bars.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum QualityArg {
    Draft,
    Medium,
    High,
}

#[derive(Clone, Copy, ValueEnum)]
enum SkyArg {
    /// Uniform luminance.
    Uniform,
    /// Traditional CIE overcast sky (Moon and Spencer): L = Lz (1 + 2 cos Z) / 3.
    CieOvercast,
    /// One of the 15 CIE standard general skies (--sky-type, --sun-altitude, --sun-azimuth).
    CieGeneral,
}

#[derive(Clone, Copy, ValueEnum)]
enum SolverArg {
    GaussSeidel,
    Progressive,
}

/// Progress bars on stderr, one per stage.
struct Bars {
    quiet: bool,
    bar: Mutex<Option<ProgressBar>>,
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
}

fn main() {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Bake(args) => bake(args),
        Command::Render(args) => render(args),
        Command::Study(args) => study(args),
    };
    if let Err(e) = result {
        eprintln!("error: {e:#}");
        std::process::exit(2);
    }
}

fn extension_is(path: &Path, options: &[&str]) -> bool {
    path.extension()
        .map(|e| options.iter().any(|o| e.eq_ignore_ascii_case(o)))
        .unwrap_or(false)
}

fn set_threads(threads: Option<usize>) -> Result<usize> {
    let threads = threads.unwrap_or(0);
    if threads > 0 {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build_global()
            .context("cannot start the worker threads")?;
    }
    Ok(threads)
}

fn quality(q: QualityArg) -> Quality {
    match q {
        QualityArg::Draft => Quality::Draft,
        QualityArg::Medium => Quality::Medium,
        QualityArg::High => Quality::High,
    }
}

fn render(args: RenderArgs) -> Result<()> {
    use lambert::render::{self, image, RenderScene, RenderSettings, View};
    let start = Instant::now();
    let png = extension_is(&args.output, &["png"]);
    if !png && !extension_is(&args.output, &["exr"]) {
        bail!(
            "{}: the output must end in .png or .exr",
            args.output.display()
        );
    }
    if args.false_color.is_some() && !png {
        bail!("{}: --false-color writes a PNG", args.output.display());
    }
    if args.width == 0 || args.height == 0 || args.width > 16384 || args.height > 16384 {
        bail!("--width and --height must be in 1..=16384");
    }
    for layer in &args.layers {
        if layer != "illuminance" && layer != "depth" {
            bail!("--layers: unknown layer '{layer}' (illuminance, depth)");
        }
    }
    let exposure: Option<f64> = match args.exposure.as_str() {
        "auto" => None,
        ev => Some(
            ev.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .with_context(|| format!("--exposure: '{ev}' is not a number or 'auto'"))?,
        ),
    };
    let scale = args.scale.as_deref().map(image::Scale::parse).transpose()?;
    let threads = set_threads(args.threads)?;
    let bars = Bars {
        quiet: args.quiet,
        bar: Mutex::new(None),
    };
    let scene = match RenderScene::from_baked_file(&args.scene)? {
        Some(s) => s,
        None => {
            let options = lambert::ImportOptions {
                emissive_scale: args.emissive_scale,
                two_sided: args.two_sided,
                require_light: true,
            };
            let imported = lambert::import(&args.scene, &options)?;
            let settings = BakeSettings::preset(quality(args.quality));
            let bake = lambert::run(&imported.scene, &settings, &[], threads, &bars)?;
            if !args.quiet {
                eprintln!(
                    "baked {} first: {} elements, residual {:.2e}",
                    args.scene.display(),
                    bake.report.counts.elements,
                    bake.solution.residual
                );
            }
            RenderScene::from_bake(&imported.scene, &bake)
        }
    };
    let camera = match (&args.look_from, &args.look_at) {
        (Some(from), Some(at)) => {
            let (from, at) = (
                lambert::math::DVec3::from(*from),
                lambert::math::DVec3::from(*at),
            );
            lambert::scene::Camera {
                name: "--look-from".into(),
                position: from,
                forward: (at - from).normalize_or_zero(),
                up: lambert::math::DVec3::from(args.up),
                projection: lambert::scene::Projection::Perspective {
                    yfov: args.fov.to_radians(),
                },
            }
        }
        _ => {
            let found = match &args.camera {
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
            match found {
                Some(i) => scene.cameras[i].clone(),
                None => {
                    let names: Vec<&str> = scene.cameras.iter().map(|c| c.name.as_str()).collect();
                    bail!(
                        "{}: {}; give --look-from X,Y,Z --look-at X,Y,Z",
                        args.scene.display(),
                        match &args.camera {
                            Some(key) => format!(
                                "no camera '{key}' (cameras: {})",
                                if names.is_empty() {
                                    "none".into()
                                } else {
                                    names.join(", ")
                                }
                            ),
                            None => "the scene has no camera".into(),
                        }
                    )
                }
            }
        }
    };
    let view = View::new(&camera)?;
    let vis = scene.visibility(threads)?;
    let settings = RenderSettings {
        width: args.width,
        height: args.height,
        samples: args.samples.max(1),
        specular: args.specular,
        ..Default::default()
    };
    bars.begin("render", args.height as u64);
    let image_out = render::render(&scene, &vis, &view, &settings, &|d| bars.advance(d));
    bars.end();
    let ev = exposure.unwrap_or_else(|| image::auto_exposure(&image_out.luminance));
    if png {
        let pixels = match (&args.false_color, scale) {
            (Some(unit), scale) => {
                let values: Vec<f64> = if unit == "lux" {
                    image_out.illuminance.iter().map(|&v| v as f64).collect()
                } else {
                    image_out
                        .luminance
                        .iter()
                        .map(|c| {
                            lambert::math::luminance(lambert::math::DVec3::new(
                                c[0] as f64,
                                c[1] as f64,
                                c[2] as f64,
                            ))
                        })
                        .collect()
                };
                let scale = scale.unwrap_or_else(|| {
                    let max = values.iter().cloned().fold(0.0, f64::max).max(1e-9);
                    image::Scale {
                        min: 0.0,
                        max,
                        log: false,
                    }
                });
                image::false_color(args.width, args.height, &values, &scale, unit)
            }
            (None, _) => image::tone_map(args.width, args.height, &image_out.luminance, ev),
        };
        pixels.write_png(&args.output)?;
    } else {
        let want = |l: &str| args.layers.iter().any(|x| x == l);
        image::write_exr(
            &args.output,
            args.width,
            args.height,
            &image_out.luminance,
            want("illuminance").then_some(&image_out.illuminance[..]),
            want("depth").then_some(&image_out.depth[..]),
        )?;
    }
    let stats = &image_out.stats;
    if let Some(path) = &args.report {
        let json = serde_json::json!({
            "input": args.scene.display().to_string(),
            "output": args.output.display().to_string(),
            "settings": settings,
            "exposure_ev": ev,
            "stats": stats,
            "total_seconds": start.elapsed().as_secs_f64(),
        });
        lambert::export::write_atomic(path, &serde_json::to_vec_pretty(&json)?)?;
    }
    println!(
        "rendered {} x {} x {} samples in {:.2} s: {} primary, {} secondary, {} shadow rays ({:.1} M rays/s){}",
        args.width,
        args.height,
        settings.samples,
        stats.seconds,
        stats.primary_rays,
        stats.secondary_rays,
        stats.shadow_rays,
        stats.rays_per_second / 1e6,
        stats.specular_skipped.as_ref().map(|s| format!("; no specular pass: {s}")).unwrap_or_default()
    );
    println!("wrote {} (exposure {:+.2} EV)", args.output.display(), ev);
    Ok(())
}

fn study(args: StudyArgs) -> Result<()> {
    use serde_json::{json, Value};
    let threads = set_threads(args.threads)?;
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let absolute = |p: &Path| cwd.join(p).display().to_string();
    let (mut value, path) = match &args.study {
        Some(p) => (lambert::study::read_json(p)?, p.clone()),
        None => {
            if args.scene.is_none() || (args.sky.is_none() && args.weather.is_none()) {
                bail!("give a study file, or --scene with --sky (a daylight-factor study) or --weather (an annual study)");
            }
            (json!({"cases": []}), cwd.join("study.json"))
        }
    };
    let Value::Object(map) = &mut value else {
        bail!("{}: the study must be a JSON object", path.display());
    };
    if let Some(scene) = &args.scene {
        map.insert("scene".into(), json!(absolute(scene)));
    }
    if let Some(sky) = &args.sky {
        map.insert(
            "cases".into(),
            json!([{"name": "daylight factor", "sky": {"model": sky}}]),
        );
    }
    if let Some(w) = &args.weather {
        let annual = map.entry("annual").or_insert_with(|| json!({}));
        annual["weather"] = json!(absolute(w));
    }
    if let Some(t) = &args.time {
        if let Some(Value::Array(cases)) = map.get_mut("cases") {
            for c in cases {
                if let Value::Object(c) = c {
                    c.insert("time".into(), json!(t));
                }
            }
        }
    }
    for (key, v) in [
        ("latitude", args.latitude),
        ("longitude", args.longitude),
        ("time_zone", args.time_zone),
    ] {
        if let Some(v) = v {
            let site = map
                .entry("site")
                .or_insert_with(|| json!({"latitude": 0.0, "longitude": 0.0, "time_zone": 0.0}));
            site[key] = json!(v);
        }
    }
    if let Some(n) = args.north {
        map.insert("north_deg".into(), json!(n));
    }
    if let Some(r) = args.ground_reflectance {
        map.insert("ground_reflectance".into(), json!(r));
    }
    if let Some(q) = args.quality {
        map.insert("quality".into(), serde_json::to_value(quality(q))?);
    }
    for p in &args.points {
        let name = p
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_default();
        let points = map.entry("points").or_insert_with(|| json!([]));
        if let Value::Array(list) = points {
            list.push(json!({"name": name, "file": absolute(p)}));
        }
    }
    let study = lambert::study::parse(value, &path)?;
    let bars = Bars {
        quiet: args.quiet,
        bar: Mutex::new(None),
    };
    let outcome = lambert::study::run(&study, &path, args.out.as_deref(), threads, &bars)?;
    for w in outcome.warnings.iter().take(12) {
        eprintln!("warning: {w}");
    }
    if outcome.warnings.len() > 12 {
        eprintln!(
            "warning: ... and {} more (see report.json)",
            outcome.warnings.len() - 12
        );
    }
    for case in outcome.report["cases"].as_array().into_iter().flatten() {
        let bake = &case["bake"];
        println!(
            "case '{}': {} elements, {:.1} s, energy balance error {:.3}%",
            case["name"].as_str().unwrap_or(""),
            bake["elements"],
            bake["total_seconds"].as_f64().unwrap_or(0.0),
            bake["energy_relative_error"].as_f64().unwrap_or(0.0) * 100.0
        );
        if let Some(sun) = case["sun"].as_object() {
            println!(
                "  sun at altitude {:.2}, azimuth {:.2} degrees, {:.0} lux direct normal",
                sun["altitude_deg"].as_f64().unwrap_or(0.0),
                sun["azimuth_deg"].as_f64().unwrap_or(0.0),
                sun["direct_normal_lux"].as_f64().unwrap_or(0.0)
            );
        }
        for g in case["grids"]
            .as_array()
            .into_iter()
            .flatten()
            .chain(case["points"].as_array().into_iter().flatten())
        {
            let e = &g["illuminance"];
            let mut line = format!(
                "  {}: {} points, average {:.1} lux (min {:.1}, max {:.1}, U0 {:.2})",
                g["name"].as_str().unwrap_or(""),
                g["points"],
                e["average"].as_f64().unwrap_or(0.0),
                e["minimum"].as_f64().unwrap_or(0.0),
                e["maximum"].as_f64().unwrap_or(0.0),
                e["uniformity_min_over_average"].as_f64().unwrap_or(0.0)
            );
            if let Some(df) = g["daylight_factor"].as_object() {
                line.push_str(&format!(
                    "; daylight factor average {:.2}%, median {:.2}%, min {:.2}%",
                    df["average"].as_f64().unwrap_or(0.0),
                    df["median"].as_f64().unwrap_or(0.0),
                    df["minimum"].as_f64().unwrap_or(0.0)
                ));
            }
            println!("{line}");
        }
        for m in case["museum"].as_array().into_iter().flatten() {
            println!(
                "  museum '{}' (limit {} lux): {} of {} points over, maximum {:.1} lux: {}",
                m["category"].as_str().unwrap_or(""),
                m["limit_lux"],
                m["points_over"],
                m["points_checked"],
                m["maximum_lux"].as_f64().unwrap_or(0.0),
                if m["passes"].as_bool().unwrap_or(false) {
                    "passes"
                } else {
                    "EXCEEDED"
                }
            );
        }
    }
    let annual = &outcome.report["annual"];
    if annual.is_object() {
        let w = &annual["weather"];
        println!(
            "annual: {} hours of {} ({} daylit), {:.1} s after the bake",
            w["records"],
            w["place"].as_str().unwrap_or(""),
            annual["stats"]["daylit_hours"],
            [
                "seconds_element_coefficients",
                "seconds_solve",
                "seconds_sensor_coefficients",
                "seconds_hours"
            ]
            .iter()
            .map(|k| annual["stats"][k].as_f64().unwrap_or(0.0))
            .sum::<f64>()
        );
        for g in annual["grids"].as_array().into_iter().flatten() {
            let s = &g["summary"];
            println!(
                "  {}: sDA {:.1}%, ASE {:.1}%, mean DA {:.1}%, UDI 100-3000 lux {:.1}%, exposure up to {:.0} lux h",
                g["name"].as_str().unwrap_or(""),
                s["sda_percent"].as_f64().unwrap_or(0.0),
                s["ase_percent"].as_f64().unwrap_or(0.0),
                s["mean_daylight_autonomy_percent"].as_f64().unwrap_or(0.0),
                s["mean_udi_percent"][1].as_f64().unwrap_or(0.0)
                    + s["mean_udi_percent"][2].as_f64().unwrap_or(0.0),
                s["max_exposure_lux_hours"].as_f64().unwrap_or(0.0)
            );
        }
        for m in annual["museum_exposure"].as_array().into_iter().flatten() {
            println!(
                "  museum '{}' (limit {} lux h a year): {} of {} points over, maximum {:.0} lux h: {}",
                m["category"].as_str().unwrap_or(""),
                m["limit_lux_hours_per_year"],
                m["points_over"],
                m["points_checked"],
                m["maximum_lux_hours"].as_f64().unwrap_or(0.0),
                if m["passes"].as_bool().unwrap_or(false) { "passes" } else { "EXCEEDED" }
            );
        }
    }
    println!(
        "wrote {} files to {} in {:.1} s",
        outcome.files.len(),
        outcome.directory.display(),
        outcome.report["total_seconds"].as_f64().unwrap_or(0.0)
    );
    Ok(())
}

fn bake(args: BakeArgs) -> Result<()> {
    let start = Instant::now();
    if !extension_is(&args.output, &["glb", "gltf"]) {
        bail!(
            "{}: the output must end in .glb or .gltf",
            args.output.display()
        );
    }
    if args.output == args.scene {
        bail!(
            "{}: the output would overwrite the input",
            args.output.display()
        );
    }
    let threads = set_threads(args.threads)?;
    let options = lambert::ImportOptions {
        emissive_scale: args.emissive_scale,
        two_sided: args.two_sided,
        require_light: args.sky.is_none(),
    };
    let import_start = Instant::now();
    let imported = lambert::import(&args.scene, &options)?;
    let import_seconds = import_start.elapsed().as_secs_f64();
    let sensors = match &args.points {
        Some(p) => lambert::sensors::read(p)?,
        None => Vec::new(),
    };
    let mut settings = BakeSettings::preset(quality(args.quality));
    settings.solver = match args.solver {
        SolverArg::GaussSeidel => SolverKind::GaussSeidel,
        SolverArg::Progressive => SolverKind::Progressive,
    };
    settings.solve.tolerance = args.tolerance;
    if let Some(model) = args.sky {
        if !(args.sky_illuminance.is_finite() && args.sky_illuminance > 0.0) {
            bail!(
                "--sky-illuminance must be a positive number of lux, got {}",
                args.sky_illuminance
            );
        }
        if !(0.0..1.0).contains(&args.ground_reflectance) {
            bail!(
                "--ground-reflectance must be in [0, 1), got {}",
                args.ground_reflectance
            );
        }
        let model = match model {
            SkyArg::Uniform => lambert::sky::SkyModel::Uniform,
            SkyArg::CieOvercast => lambert::sky::SkyModel::CieOvercast,
            SkyArg::CieGeneral => lambert::sky::SkyModel::CieGeneral {
                sky_type: args
                    .sky_type
                    .context("--sky cie-general needs --sky-type 1..15")?,
                sun_altitude_deg: args
                    .sun_altitude
                    .context("--sky cie-general needs --sun-altitude DEG")?,
                sun_azimuth_deg: args
                    .sun_azimuth
                    .context("--sky cie-general needs --sun-azimuth DEG")?,
            },
        };
        settings.sky = Some(
            lambert::sky::Sky::new(model, args.sky_illuminance, args.ground_reflectance)
                .map_err(|e| anyhow::anyhow!("--sky: {e}"))?,
        );
    }
    let bars = Bars {
        quiet: args.quiet,
        bar: Mutex::new(None),
    };
    let scene = &imported.scene;
    let mut result = lambert::run(scene, &settings, &sensors, threads, &bars)?;

    // Warnings: import's, then the solve's own.
    let mut warnings: Vec<Warning> = imported.warnings.clone();
    warnings.extend(result.report.warnings.iter().cloned());
    let energy = &result.report.energy;
    if energy.back_face_share > 0.01 {
        warnings.push(Warning::new(
            "energy",
            format!(
                "{:.1}% of the emitted flux reached the back of one-sided surfaces and was lost there; if the model's winding is inconsistent, bake with --two-sided",
                energy.back_face_share * 100.0
            ),
        ));
    }
    if !result.solution.converged {
        warnings.push(Warning::new(
            "solve",
            format!(
                "the solver stopped after {} iterations at residual {:.3e}, above the tolerance {:.1e}",
                result.solution.iterations, result.solution.residual, settings.solve.tolerance
            ),
        ));
    }
    let report = &mut result.report;
    report.input = args.scene.display().to_string();
    report.output = args.output.display().to_string();
    report.stages.insert(
        0,
        lambert::report::Stage {
            name: "import".into(),
            seconds: import_seconds,
            rays: 0,
        },
    );
    report.warning_count = warnings.len();
    report.warnings = warnings.clone();

    let (colors, exposure) = lambert::bake::display_colors(&result.baked);
    let extras = lambert::export::extras(
        &args.scene.display().to_string(),
        &settings,
        &result,
        exposure,
    );
    let write_start = Instant::now();
    lambert::export::write(
        &args.output,
        scene,
        &result.baked,
        &colors,
        extras,
        settings.sky.map(|s| s.horizontal_illuminance_lux),
    )?;
    if let (Some(out), false) = (&args.points_out, sensors.is_empty()) {
        let csv = lambert::sensors::to_csv(
            &sensors,
            &result.readings,
            settings.sky.map(|s| s.horizontal_illuminance_lux),
        );
        lambert::export::write_atomic(out, csv.as_bytes())?;
    } else if let Some(out) = &args.points_out {
        lambert::export::write_atomic(out, lambert::sensors::to_csv(&[], &[], None).as_bytes())?;
    }
    result.report.stages.push(lambert::report::Stage {
        name: "write outputs".into(),
        seconds: write_start.elapsed().as_secs_f64(),
        rays: 0,
    });
    result.report.total_seconds = start.elapsed().as_secs_f64();
    result.report.peak_memory_bytes = lambert::report::peak_memory_bytes();
    if let Some(path) = &args.report {
        let json = serde_json::to_vec_pretty(&result.report)?;
        lambert::export::write_atomic(path, &json)?;
    }

    for w in warnings.iter().take(12) {
        eprintln!("warning: {w}");
    }
    if warnings.len() > 12 {
        eprintln!(
            "warning: ... and {} more (see --report)",
            warnings.len() - 12
        );
    }
    let r = &result.report;
    println!(
        "baked {}: {} triangles, {} patches, {} elements, {} links ({} exact)",
        args.scene.display(),
        r.counts.triangles,
        r.counts.patches,
        r.counts.elements,
        r.counts.links,
        r.counts.exact_links
    );
    println!(
        "rays {} ({:.1} M/s); {} {} to residual {:.2e}{}; energy balance error {:.3}%",
        r.rays_total,
        r.rays_per_second / 1e6,
        r.solver.as_ref().map(|s| s.iterations).unwrap_or(0),
        match settings.solver {
            SolverKind::GaussSeidel => "Gauss-Seidel sweeps",
            SolverKind::Progressive => "progressive shots",
        },
        result.solution.residual,
        if result.solution.converged {
            ""
        } else {
            " (NOT converged)"
        },
        r.energy.relative_error * 100.0
    );
    println!(
        "mean illuminance {:.1} lux over {:.2} m2 (min {:.1}, max {:.1}); {} warnings",
        r.illuminance.mean_lux,
        r.illuminance.area_m2,
        r.illuminance.min_lux,
        r.illuminance.max_lux,
        r.warning_count
    );
    println!(
        "wrote {} in {:.2} s, peak memory {:.0} MB",
        args.output.display(),
        r.total_seconds,
        r.peak_memory_bytes as f64 / 1e6
    );
    if let Some(p) = &args.points_out {
        println!("wrote {} ({} sensors)", p.display(), sensors.len());
    }
    if let Some(p) = &args.report {
        println!("wrote {}", p.display());
    }
    Ok(())
}
