//! `lambert glare`: the Unified Glare Rating of a baked scene's luminaires at an observer, and
//! with `--dgp` the daylight glare probability of a fisheye rendered there.

use anyhow::{Context, Result};
use clap::Args;
use lambert::math::DVec3;
use lambert::render::glare::{dgp, Threshold};
use std::path::PathBuf;

#[derive(Args)]
pub struct GlareArgs {
    /// A baked glTF (`lambert bake`'s output) whose luminaires have photometry.
    pub baked: PathBuf,
    /// The eye, metres (x,y,z).
    #[arg(long, value_parser = super::parse_vec3, allow_hyphen_values = true)]
    pub observer: [f64; 3],
    /// The line of sight (dx,dy,dz).
    #[arg(long, value_parser = super::parse_vec3, allow_hyphen_values = true)]
    pub view: [f64; 3],
    /// Which way is up for the position index (x,y,z).
    #[arg(long, value_parser = super::parse_vec3, default_value = "0,1,0", allow_hyphen_values = true)]
    pub up: [f64; 3],
    /// Rays for the background luminance at the eye.
    #[arg(long, default_value_t = 16384)]
    pub rays: u32,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Write the rating and each luminaire's term as JSON.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Also the daylight glare probability (Wienold and Christoffersen 2006), from an angular
    /// fisheye (180 degrees) rendered at the eye with the specular pass.
    #[arg(long)]
    pub dgp: bool,
    /// Pixels across the fisheye for --dgp.
    #[arg(long, default_value_t = 800, requires = "dgp")]
    pub resolution: u32,
    /// Write the --dgp fisheye as a Radiance picture (for evalglare).
    #[arg(long, value_name = "FILE.hdr", requires = "dgp")]
    pub fisheye: Option<PathBuf>,
    /// Glare source threshold for --dgp: a luminance in cd/m2, or KX for K times the view's
    /// mean luminance.
    #[arg(long, default_value = "5x", requires = "dgp")]
    pub threshold: String,
}

/// Run `lambert glare`.
pub fn run(args: GlareArgs) -> Result<()> {
    let threads = super::set_threads(args.threads)?;
    let (eye, view, up) = (
        DVec3::from_array(args.observer),
        DVec3::from_array(args.view),
        DVec3::from_array(args.up),
    );
    let (Some(_), Some(_)) = (
        view.try_normalize(),
        (up - view * up.dot(view)).try_normalize(),
    ) else {
        anyhow::bail!("--view must be a direction, and --up not along it");
    };
    if !(1..=1 << 24).contains(&args.rays) {
        anyhow::bail!("--rays must be in 1..=16777216, got {}", args.rays);
    }
    let scene = lambert::io::baked::read(&args.baked)?.with_context(|| {
        format!(
            "{}: not a baked file (no _LUMINANCE): bake it first with `lambert bake`",
            args.baked.display()
        )
    })?;
    let vis = scene.visibility(threads)?;
    let r = lambert::render::glare::ugr(&scene, &vis, eye, view, up, args.rays);
    print_ugr(&r, &args);
    let mut json = serde_json::to_value(&r)?;
    let mut targets: Vec<&PathBuf> = args.json.iter().collect();
    targets.extend(&args.fisheye);
    let mut outputs =
        lambert::io::Outputs::plan(&lambert::io::gltf::files_of(&args.baked), &targets)?;
    if args.dgp {
        json["dgp"] = daylight_glare(&args, &scene, &vis, &mut outputs)?;
    }
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&json)?;
        outputs.stage(path, text.as_bytes())?;
    }
    outputs.commit()?;
    Ok(())
}

/// The rating and each luminaire's term, as the command prints them.
fn print_ugr(r: &lambert::render::glare::Ugr, args: &GlareArgs) {
    match r.ugr {
        Some(u) => println!(
            "UGR {u:.1} at {:?} looking {:?}; background luminance {:.2} cd/m2",
            args.observer, args.view, r.background_cd_m2
        ),
        None => println!(
            "no luminaire adds glare at {:?} looking {:?} (background {:.2} cd/m2)",
            args.observer, args.view, r.background_cd_m2
        ),
    }
    println!("  luminaire, position m: L cd/m2, omega sr, position index p, L^2 omega / p^2");
    for t in &r.terms {
        let [x, y, z] = t.position_m;
        let at = format!("({x:.3}, {y:.3}, {z:.3})");
        let name = std::path::Path::new(&t.luminaire)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        match &t.left_out {
            Some(why) => println!("  {name} at {at}: left out, {why}"),
            None => println!(
                "  {name} at {at}: {:.4e}, {:.4e}, {:.3}, {:.4e}",
                t.luminance_cd_m2, t.solid_angle_sr, t.position_index, t.term
            ),
        }
    }
}

/// `--dgp`: the daylight glare probability of an angular fisheye rendered at the eye with the
/// specular pass, printed with its sources, the fisheye staged when `--fisheye` asks; its JSON.
// Long: the fisheye's checks, render, DGP and printout in order; each part is a few lines.
fn daylight_glare(
    args: &GlareArgs,
    scene: &lambert::render::RenderScene,
    vis: &lambert::radiosity::visibility::Visibility,
    outputs: &mut lambert::io::Outputs,
) -> Result<serde_json::Value> {
    let (eye, view, up) = (
        DVec3::from_array(args.observer),
        DVec3::from_array(args.view),
        DVec3::from_array(args.up),
    );
    let threshold = match args.threshold.strip_suffix(['x', 'X']) {
        Some(k) => k.parse::<f64>().ok().map(Threshold::TimesMean),
        None => args.threshold.parse::<f64>().ok().map(Threshold::Luminance),
    }
    .filter(|t| matches!(*t, Threshold::TimesMean(v) | Threshold::Luminance(v) if v > 0.0 && v.is_finite()))
    .with_context(|| format!("--threshold '{}': a luminance > 0, or K x the mean as KX", args.threshold))?;
    if !(16..=8192).contains(&args.resolution) {
        anyhow::bail!("--resolution must be in 16..=8192, got {}", args.resolution);
    }
    let camera = lambert::scene::Camera {
        name: "--dgp fisheye".into(),
        position: eye,
        forward: view,
        up,
        projection: lambert::scene::Projection::Angular {
            fov: std::f64::consts::PI,
        },
    };
    let view_of = lambert::render::View::new(&camera)?;
    let settings = lambert::render::RenderSettings {
        width: args.resolution,
        height: args.resolution,
        specular: true,
        ..Default::default()
    };
    let picture = lambert::render::render(scene, vis, &view_of, &settings, &|_| {});
    let d = dgp(
        args.resolution,
        args.resolution,
        &picture.luminance,
        std::f64::consts::PI,
        threshold,
    );
    println!(
        "DGP {:.3}: eye illuminance {:.0} lux, {} glare sources over {:.0} cd/m2 (view mean {:.1} cd/m2)",
        d.dgp,
        d.eye_illuminance_lux,
        d.sources.len(),
        d.threshold_cd_m2,
        d.mean_cd_m2
    );
    println!("  source: L cd/m2, omega sr, angle from the line of sight, position index P");
    for (k, s) in d.sources.iter().enumerate() {
        println!(
            "  {}: {:.4e}, {:.4e}, {:.1} deg, {:.3}",
            k + 1,
            s.luminance_cd_m2,
            s.solid_angle_sr,
            s.angle_deg,
            s.position_index
        );
    }
    if let Some(path) = &args.fisheye {
        let line = view_of.radiance(1.0);
        outputs.stage(
            path,
            &lambert::io::image::hdr(
                args.resolution,
                args.resolution,
                &picture.luminance,
                Some(&line),
            ),
        )?;
    }
    Ok(serde_json::to_value(&d)?)
}
