//! `lambert study`: the arguments, turned once into typed `study::Overrides` of the study file,
//! and the summary printed from the typed `StudyReport`.

use super::{Bars, QualityArg};
use anyhow::{bail, Context, Result};
use lambert::study::file::SkySpec;
use lambert::study::report::{AnnualReport, CaseReport};
use lambert::study::{Overrides, StudyFile, StudyReport};
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(allow_negative_numbers = true)]
pub struct StudyArgs {
    /// Study file (JSON); optional when --scene and --sky or --weather are given.
    pub study: Option<PathBuf>,
    /// The glTF scene (overrides the file's).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// One daylight-factor case under this sky instead of the file's cases.
    #[arg(long, value_parser = ["cie-overcast", "uniform"])]
    pub sky: Option<String>,
    /// An annual run over this EPW weather file (replaces the file's `annual` weather).
    #[arg(long)]
    pub weather: Option<PathBuf>,
    /// Local clock time YYYY-MM-DDTHH:MM for every case.
    #[arg(long)]
    pub time: Option<String>,
    /// Site latitude, degrees north.
    #[arg(long, allow_hyphen_values = true)]
    pub latitude: Option<f64>,
    /// Site longitude, degrees east.
    #[arg(long, allow_hyphen_values = true)]
    pub longitude: Option<f64>,
    /// Hours ahead of UTC of the clock times.
    #[arg(long, allow_hyphen_values = true)]
    pub time_zone: Option<f64>,
    /// True north, degrees from model -Z toward +X.
    #[arg(long, allow_hyphen_values = true)]
    pub north: Option<f64>,
    /// Reflectance of the ground below the horizon, 0 to 1 (overrides the file's).
    #[arg(long)]
    pub ground_reflectance: Option<f64>,
    /// A points file to add (`x y z dx dy dz` a line).
    #[arg(long)]
    pub points: Vec<PathBuf>,
    /// Speed against accuracy (overrides the file's).
    #[arg(long, value_enum)]
    pub quality: Option<QualityArg>,
    /// Output directory (default: the study's, or <study>_results beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The self-contained HTML report (default: report.html in the results).
    #[arg(long, value_name = "REPORT.html")]
    pub html: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Resident memory each bake may use (8G, 1500M, bytes); as `lambert bake --max-memory`.
    #[arg(long, value_parser = lambert::pipeline::memory::parse_size)]
    pub max_memory: Option<u64>,
    /// No progress bars and no summary: only errors and warnings, on stderr.
    #[arg(long, short)]
    pub quiet: bool,
    /// Do not print warnings (the report still lists them).
    #[arg(long)]
    pub no_warnings: bool,
}

/// The overrides the flags ask for.
fn overrides(args: &StudyArgs) -> Overrides {
    Overrides {
        scene: args.scene.clone(),
        sky: args.sky.as_deref().map(|sky| match sky {
            "uniform" => SkySpec::Uniform {
                horizontal_illuminance: 10_000.0,
            },
            _ => SkySpec::CieOvercast {
                horizontal_illuminance: 10_000.0,
            },
        }),
        weather: args.weather.clone(),
        time: args.time.clone(),
        latitude: args.latitude,
        longitude: args.longitude,
        time_zone: args.time_zone,
        north_deg: args.north,
        ground_reflectance: args.ground_reflectance,
        quality: args.quality.map(Into::into),
        points: args.points.clone(),
        max_memory_bytes: args.max_memory,
        html: args.html.clone(),
    }
}

/// Run `lambert study`.
pub fn run(args: StudyArgs) -> Result<()> {
    let threads = super::set_threads(args.threads)?;
    let cwd = std::env::current_dir().context("cannot read the current directory")?;
    let (study, path) = match &args.study {
        Some(p) => (lambert::study::file::read(p)?, p.clone()),
        None => {
            if args.scene.is_none() || (args.sky.is_none() && args.weather.is_none()) {
                bail!("give a study file, or --scene with --sky (a daylight-factor study) or --weather (an annual study)");
            }
            (StudyFile::empty(), cwd.join("study.json"))
        }
    };
    let study = study.apply(&overrides(&args), &cwd);
    let outcome = lambert::study::run(
        &study,
        &path,
        args.out.as_deref(),
        threads,
        &Bars::new(args.quiet, !args.no_warnings),
    )?;
    if !args.quiet && lambert::cluster::is_root() {
        print_summary(&outcome.report);
        println!(
            "wrote {} files to {} in {:.1} s",
            outcome.files.len(),
            outcome.directory.display(),
            outcome.report.total_seconds
        );
    }
    Ok(())
}

fn pass(passes: bool) -> &'static str {
    if passes {
        "passes"
    } else {
        "EXCEEDED"
    }
}

/// Per case its bake, sun, grids and museum limits; then the year.
fn print_summary(report: &StudyReport) {
    for case in &report.cases {
        print_case(case);
    }
    if let Some(annual) = &report.annual {
        print_annual(annual);
    }
}

// Long: one case's lines in the order a user reads them, one field each.
fn print_case(case: &CaseReport) {
    let bake = &case.bake;
    println!(
        "case '{}': {} elements, {:.1} s, energy balance error {:.3}%",
        case.name,
        bake.elements,
        bake.total_seconds,
        bake.energy_relative_error * 100.0
    );
    if let Some(sun) = &case.sun {
        println!(
            "  sun at altitude {:.2}, azimuth {:.2} degrees, {:.0} lux direct normal",
            sun.altitude_deg, sun.azimuth_deg, sun.direct_normal_lux
        );
    }
    let sets = case
        .grids
        .iter()
        .map(|g| (&g.name, g.points, &g.illuminance, &g.daylight_factor))
        .chain(
            case.points
                .iter()
                .map(|p| (&p.name, p.points, &p.illuminance, &p.daylight_factor)),
        );
    for (name, points, e, df) in sets {
        let mut line = format!(
            "  {}: {} points, average {:.1} lux (min {:.1}, max {:.1}, U0 {:.2})",
            name, points, e.average, e.minimum, e.maximum, e.uniformity_min_over_average
        );
        if let Some(df) = df {
            line.push_str(&format!(
                "; daylight factor average {:.2}%, median {:.2}%, min {:.2}%",
                df.average, df.median, df.minimum
            ));
        }
        println!("{line}");
    }
    for m in &case.museum {
        println!(
            "  museum '{}' (limit {:?} lux): {} of {} points over, maximum {:.1} lux: {}",
            m.category,
            m.limit_lux,
            m.points_over,
            m.points_checked,
            m.maximum_lux,
            pass(m.passes)
        );
    }
    for g in &case.glare {
        let rating = g.ugr.map_or("no glare from luminaires".to_string(), |u| {
            format!("UGR {u:.1}")
        });
        let verdict = match (g.limit, g.within_limit) {
            (Some(l), Some(ok)) => format!(" (limit {l}): {}", pass(ok)),
            _ => String::new(),
        };
        println!(
            "  glare '{}': {rating}, background {:.1} cd/m2{verdict}",
            g.name, g.background_cd_m2
        );
    }
}

fn print_annual(annual: &AnnualReport) {
    let s = &annual.stats;
    println!(
        "annual: {} hours of {} ({} daylit), {:.1} s after the bake",
        annual.weather.records,
        annual.weather.place,
        s.daylit_hours,
        s.seconds_element_coefficients
            + s.seconds_solve
            + s.seconds_sensor_coefficients
            + s.seconds_hours
    );
    for g in &annual.grids {
        let s = &g.summary;
        println!(
            "  {}: sDA {:.1}%, ASE {:.1}%, mean DA {:.1}%, UDI 100-3000 lux {:.1}%, exposure up to {:.0} lux h",
            g.name,
            s.sda_percent,
            s.ase_percent,
            s.mean_daylight_autonomy_percent,
            s.mean_udi_percent[1] + s.mean_udi_percent[2],
            s.max_exposure_lux_hours
        );
    }
    for m in &annual.museum_exposure {
        println!(
            "  museum '{}' (limit {:?} lux h a year): {} of {} points over, maximum {:.0} lux h: {}",
            m.category,
            m.limit_lux_hours_per_year,
            m.points_over,
            m.points_checked,
            m.maximum_lux_hours,
            pass(m.passes)
        );
    }
}
