//! `lambert bake`: the arguments, turned once into a `job::bake::BakeJob`, and the summary
//! printed from the job's report.

use super::{Bars, QualityArg};
use anyhow::{bail, Context, Result};
use clap::ValueEnum;
use lambert::daylight::sky::{Sky, SkyModel};
use lambert::job::bake::{BakeJob, Baked};
use lambert::pipeline::{BakeSettings, Choices};
use lambert::radiosity::solve::SolverKind;
use lambert::ImportOptions;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct BakeArgs {
    /// Input scene, .gltf or .glb.
    pub scene: PathBuf,
    /// Output baked scene, .glb or .gltf (a .gltf gets a .bin beside it).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Speed against accuracy.
    #[arg(long, value_enum, default_value_t = QualityArg::Medium)]
    pub quality: QualityArg,
    /// Gauss-Seidel sweeps, or progressive refinement (shooting the most unshot flux first).
    #[arg(long, value_enum, default_value_t = SolverArg::GaussSeidel)]
    pub solver: SolverArg,
    /// Relative residual at which the solver stops.
    #[arg(long, default_value_t = 1e-4)]
    pub tolerance: f64,
    /// Gaps narrower than this share of the scene's typical scale (the extent its surfaces
    /// see, about a room's diagonal) are contacts, along which the mesh is split (0: no
    /// conforming split).
    #[arg(long, default_value_t = 5e-4)]
    pub contact_tolerance: f64,
    /// Readings (sensors and the viewer-error check) take the light at the hit point of gather
    /// rays nearer than this many element sizes, not the element's mean (0: off).
    #[arg(long, default_value_t = 3.0)]
    pub final_gather: f64,
    /// Resident memory the bake may use (8G, 1500M, bytes). A bake that would need more is
    /// refused before it allocates, naming the stage; refinement stops at it with a warning.
    /// Default: 90% of the memory available when the bake starts.
    #[arg(long, value_parser = lambert::pipeline::memory::parse_size)]
    pub max_memory: Option<u64>,
    /// Write the state so far to the output at most every SECONDS while the bake runs (the
    /// direct light once it is found, then the solve's sweeps or shots), each write atomic;
    /// the finished bake replaces it. Its asset extras say `preview`.
    #[arg(long, value_name = "SECONDS")]
    pub preview_every: Option<f64>,
    /// Random surface points (seeded) at which the bake measures what a viewer of the output
    /// sees against exact readings: the summary's and the report's viewer error (0: not
    /// measured; it costs about 5% of a medium bake at 200).
    #[arg(long, default_value_t = 200)]
    pub viewer_points: u32,
    /// A luminaire schedule (JSON: each luminaire's IES or EULUMDAT file, position, aim, spin,
    /// dimming, maintenance factor and group; docs/luminaires.md), added to the scene's
    /// lights.
    #[arg(long, value_name = "SCHEDULE")]
    pub luminaires: Option<PathBuf>,
    /// Sensor points file (`x y z dx dy dz` a line).
    #[arg(long, requires = "points_out")]
    pub points: Option<PathBuf>,
    /// CSV of illuminance at the sensors, one line each, in order.
    #[arg(long, requires = "points")]
    pub points_out: Option<PathBuf>,
    /// Nearby sensors share their inter-reflected light where Ward's error estimate (distance
    /// over the gather's harmonic mean distance, plus the turn between the facings) stays
    /// below this; each sensor's direct light stays its own (0: every sensor gathers; default
    /// by quality: draft and medium 0.2, high 0.1).
    #[arg(long, value_name = "ACCURACY")]
    pub sensor_reuse: Option<f64>,
    /// The baked file's fidelity: an edge of the display mesh splits where a point reading at
    /// its midpoint differs from what a viewer interpolates there by more than this share
    /// (plus the reading's noise); 0 reads every vertex and refines nothing (default by
    /// quality: draft 0.1, medium 0.03, high 0.02).
    #[arg(long, value_name = "SHARE")]
    pub display_tolerance: Option<f64>,
    /// The most vertices the display mesh may have, as a multiple of the element mesh's; the
    /// summary says when it stopped the refinement (default by quality: draft 1.5, medium 2,
    /// high 3).
    #[arg(long, value_name = "TIMES")]
    pub vertex_budget: Option<f64>,
    /// Do not solve each light group apart: the baked file then cannot be relit
    /// (`lambert relight`), and the bake is faster by the groups' solve and smaller by their
    /// channels.
    #[arg(long)]
    pub no_light_groups: bool,
    /// JSON report: timings, counts, rays, memory, residuals, energy balance, warnings.
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Multiply emission by this (Radiance W/sr/m2 to cd/m2: 179).
    #[arg(long, default_value_t = 1.0)]
    pub emissive_scale: f64,
    /// Treat every surface as double-sided.
    #[arg(long)]
    pub two_sided: bool,
    /// Daylight: a sky seen through the openings of the model (+Y up). The CSV then has a
    /// daylight factor column (illuminance / unobstructed horizontal illuminance x 100).
    #[arg(long, value_enum)]
    pub sky: Option<SkyArg>,
    /// Unobstructed horizontal illuminance of the sky, lux.
    #[arg(long, default_value_t = 10_000.0, requires = "sky")]
    pub sky_illuminance: f64,
    /// Reflectance of the ground below the horizon.
    #[arg(long, default_value_t = 0.2, requires = "sky")]
    pub ground_reflectance: f64,
    /// CIE standard general sky type, 1 (overcast) to 15 (clear, turbid).
    #[arg(long, requires = "sky")]
    pub sky_type: Option<u8>,
    /// Sun altitude above the horizon for --sky cie-general, degrees.
    #[arg(long, requires = "sky")]
    pub sun_altitude: Option<f64>,
    /// Sun azimuth from north toward east for --sky cie-general, degrees (model frame: north is
    /// -Z, east is +X, +Y up).
    #[arg(long, requires = "sky", allow_hyphen_values = true)]
    pub sun_azimuth: Option<f64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// No progress bars and no summary: only errors and warnings, on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not print warnings (the report still lists them).
    #[arg(long)]
    pub no_warnings: bool,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SkyArg {
    /// Uniform luminance.
    Uniform,
    /// Traditional CIE overcast sky (Moon and Spencer): L = Lz (1 + 2 cos Z) / 3.
    CieOvercast,
    /// One of the 15 CIE standard general skies (--sky-type, --sun-altitude, --sun-azimuth).
    CieGeneral,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum SolverArg {
    GaussSeidel,
    Progressive,
}

/// The job the arguments ask for.
fn job(args: &BakeArgs, threads: usize) -> Result<BakeJob> {
    let settings = BakeSettings::chosen(&Choices {
        quality: args.quality.into(),
        solver: Some(match args.solver {
            SolverArg::GaussSeidel => SolverKind::GaussSeidel,
            SolverArg::Progressive => SolverKind::Progressive,
        }),
        tolerance: Some(args.tolerance),
        contact_tolerance_share: Some(args.contact_tolerance),
        max_memory_bytes: args.max_memory,
        final_gather_near: Some(args.final_gather),
        viewer_points: Some(args.viewer_points),
        light_groups: Some(!args.no_light_groups),
        sensor_reuse: args.sensor_reuse,
        display_tolerance: args.display_tolerance,
        vertex_budget: args.vertex_budget,
    });
    let sky = args.sky.map(|model| sky(args, model)).transpose()?;
    Ok(BakeJob {
        scene: args.scene.clone(),
        output: args.output.clone(),
        import: ImportOptions {
            emissive_scale: args.emissive_scale,
            two_sided: args.two_sided,
            require_light: args.sky.is_none(),
        },
        settings,
        sky,
        points: args.points.clone().zip(args.points_out.clone()),
        luminaires: args.luminaires.clone(),
        report: args.report.clone(),
        threads,
        preview_every: match args.preview_every {
            Some(s) if !(s.is_finite() && s >= 0.0) => {
                bail!("--preview-every must be a number of seconds, 0 or more, got {s}")
            }
            other => other,
        },
    })
}

/// The sky of `--sky`, from its flags.
fn sky(args: &BakeArgs, model: SkyArg) -> Result<Sky> {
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
        SkyArg::Uniform => SkyModel::Uniform,
        SkyArg::CieOvercast => SkyModel::CieOvercast,
        SkyArg::CieGeneral => SkyModel::CieGeneral {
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
    Sky::new(model, args.sky_illuminance, args.ground_reflectance)
        .map_err(|e| anyhow::anyhow!("--sky: {e}"))
}

/// Run `lambert bake`.
pub fn run(args: BakeArgs) -> Result<()> {
    let threads = super::set_threads(args.threads)?;
    let job = job(&args, threads)?;
    let done = lambert::job::bake::run(&job, &Bars::new(args.quiet, !args.no_warnings))?;
    if !args.quiet && lambert::cluster::is_root() {
        print_summary(&job, &done);
    }
    Ok(())
}

/// What was baked, how it converged, where the light went and what was written.
// Long: the summary's lines in the order a user reads them, one field each.
fn print_summary(job: &BakeJob, done: &Baked) {
    let r = &done.report;
    println!(
        "baked {}: {} triangles, {} patches, {} elements, {} links ({} to or from {} clusters)",
        job.scene.display(),
        r.counts.triangles,
        r.counts.patches,
        r.counts.elements,
        r.counts.links,
        r.counts.cluster_links,
        r.counts.clusters
    );
    let (iterations, residual, converged) = r
        .solver
        .as_ref()
        .map(|s| (s.iterations, s.residual, s.converged))
        .unwrap_or((0, 0.0, false));
    println!(
        "rays {} ({:.1} M/s, {:.0}% of the thread time inside Embree); {} {} to residual {:.2e}{}; energy balance error {:.3}%",
        r.rays_total,
        r.rays_per_second / 1e6,
        100.0 * r.embree_share,
        iterations,
        match job.settings.solver {
            SolverKind::GaussSeidel => "Gauss-Seidel sweeps",
            SolverKind::Progressive => "progressive shots",
        },
        residual,
        if converged { "" } else { " (NOT converged)" },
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
    if let Some(d) = r.display.as_ref().filter(|d| d.readings > 0) {
        println!(
            "display mesh: {} vertices from the elements' {} (budget {}), {} of {} tested edges split in {} passes to {:.1}%: {}",
            d.vertices,
            d.base_vertices,
            d.vertex_budget,
            d.split_edges,
            d.tested_edges,
            d.passes,
            100.0 * d.tolerance,
            d.stopped
        );
    }
    if let Some(v) = &r.viewer_error {
        println!(
            "viewer error at {} surface points: RMS {:.1}%, P95 {:.1}%, max {:.1}% (interpolated bake against exact readings; their noise {:.1}%)",
            v.points,
            100.0 * v.rms,
            100.0 * v.p95,
            100.0 * v.max,
            100.0 * v.reading_noise
        );
    }
    println!(
        "wrote {} in {:.2} s, peak memory {:.0} MB",
        job.output.display(),
        r.total_seconds,
        r.peak_memory_bytes as f64 / 1e6
    );
    if let Some((_, csv)) = &job.points {
        println!("wrote {} ({} sensors)", csv.display(), done.sensors);
    }
    if let Some(p) = &job.report {
        println!("wrote {}", p.display());
    }
}
