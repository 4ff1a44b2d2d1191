//! `lambert glare`: the Unified Glare Rating of a baked scene's luminaires at an observer.

use anyhow::{Context, Result};
use clap::Args;
use lambert::math::DVec3;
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
    if let Some(path) = &args.json {
        let text = serde_json::to_string_pretty(&r)?;
        let mut outputs =
            lambert::io::Outputs::plan(&lambert::io::gltf::files_of(&args.baked), &[path])?;
        outputs.stage(path, text.as_bytes())?;
        outputs.commit()?;
    }
    Ok(())
}
