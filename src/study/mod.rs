//! Daylight and museum studies: a study file (`file.rs`; `docs/study.md` documents it, its
//! example `docs/study_example.json` is run by the tests) names a scene, a site, the sky
//! conditions to compute ("cases"), the sensor grids and points, the metrics and the outputs.
//!
//! A run is: the inputs, all checked before the first bake; then per case, its bake
//! (`pipeline::run` with the case's sky and sun, `case.rs`), the readings of its grids and
//! points, their metrics (`metrics.rs`: statistics, daylight factors, museum limits, per
//! material summaries), and its outputs (a CSV and a false-colour picture per grid, `plan.rs`,
//! and the baked glTF); then the year (`annual.rs`) if asked; then `report.json`, the typed
//! `StudyReport` serialised.
//!
//! Orientation: +Y is up; true north points `north_deg` degrees from model -Z toward +X
//! (0: north is -Z, east +X).

pub mod annual;
pub mod case;
pub mod file;
pub mod grid;
pub mod html;
pub mod metrics;
pub mod parts;
pub mod plan;
pub mod report;

pub use file::{Overrides, StudyFile};
pub use report::StudyReport;

use crate::error::{Error, Result, Warning};
use crate::io::baked::Extras;
use crate::io::image::Scale;
use crate::io::OutputDir;
use crate::math::{luminance, DVec3, Rgb};
use crate::pipeline::{Bake, BakeSettings, Observer};
use crate::radiosity::sensors::Sensor;
use crate::scene::Scene;
use case::CaseSetup;
use file::{beside, default_border, default_height, default_zone, CaseSpec, GridSpec};
use grid::{Area, Grid};
use report::{CaseBake, CaseReport, GridReport, MuseumReport, PointsReport, SurfaceReport, Units};
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What a study produced.
pub struct StudyOutcome {
    /// The whole report (also written as `report.json`).
    pub report: StudyReport,
    pub directory: PathBuf,
    pub files: Vec<PathBuf>,
    pub warnings: Vec<Warning>,
}

/// Run a study read from `path` (already parsed into `study`), writing into `out_dir` (or
/// the study's own output directory). `threads` 0: all cores.
///
/// # Errors
/// Bad input anywhere (named), a failed bake, or an output that cannot be written.
pub fn run(
    study: &StudyFile,
    path: &Path,
    out_dir: Option<&Path>,
    threads: usize,
    observer: &dyn Observer,
) -> Result<StudyOutcome> {
    let start = Instant::now();
    let prepared = (|| -> Result<(Input, OutputDir)> {
        let input = Input::prepare(study, path)?;
        let mut inputs = vec![path.to_path_buf()];
        inputs.extend(crate::io::gltf::files_of(&input.scene_path));
        inputs.extend(study.points.iter().map(|p| file::beside(path, &p.file)));
        inputs.extend(study.annual.iter().map(|a| file::beside(path, &a.weather)));
        inputs.extend(input.luminaire_files.iter().cloned());
        let out = OutputDir::create(output_directory(study, path, out_dir), &inputs)?;
        Ok((input, out))
    })();
    // Under MPI only rank 0 checks the outputs' places: every rank learns here whether any
    // rank failed, before the first bake (and the year's collectives).
    let (input, mut out) =
        crate::cluster::agree_with(prepared, |e| e.to_string(), Error::OtherRank)?;
    // Each warning reaches the observer once, as soon as it is known.
    let tell = |warnings: &[Warning]| {
        for w in warnings {
            observer.warn(w);
        }
    };
    tell(&input.warnings);
    let annual_context = annual::Context {
        study,
        path,
        scene: &input.scene,
        scene_path: &input.scene_path,
        grids: &input.grids,
        point_sets: &input.point_sets,
        sensors: &input.sensors,
        threads,
        observer,
    };
    let n = study.cases.len();
    // The year builds on the first daylight-factor case's bake (the same scene without lamps,
    // quality and sky) instead of baking it again.
    let shared = input.annual.as_ref().and_then(|_| {
        (0..n).find(|&k| annual::shares_bake(&study.cases[k], &input.setups[k]).is_some())
    });
    // Under MPI the other cases run side by side on parts of the ranks (`parts`); the shared
    // case and the year take all ranks together.
    let apart: Vec<usize> = (0..n).filter(|&k| Some(k) != shared).collect();
    let parts = parts::parts_for(apart.len());
    let one_case = |k: usize, out: &mut OutputDir| -> Result<(parts::CaseDone, Bake)> {
        observer.note(&format!("case {}/{n}: {}", k + 1, study.cases[k].name));
        let (case, setup) = (&study.cases[k], &input.setups[k]);
        let (report, bake, warnings) =
            run_case(study, case, setup, &input, out, threads, observer)?;
        tell(&warnings);
        let lux: Vec<f64> = bake.readings.iter().map(|r| r.illuminance_lux).collect();
        let viewer = html::viewer_of(
            &bake,
            &html::overlays(&input.grids, &lux, "illuminance", "lx"),
        );
        let done = parts::CaseDone {
            report,
            viewer,
            warnings,
        };
        Ok((done, bake))
    };
    let mut done: Vec<Option<parts::CaseDone>> = (0..n).map(|_| None).collect();
    let mut annual_report = None;
    let mut annual_warnings = Vec::new();
    for k in (0..n).filter(|&k| parts == 1 || Some(k) == shared) {
        let (case_done, bake) = one_case(k, &mut out)?;
        done[k] = Some(case_done);
        if let (Some(annual_input), true) = (&input.annual, Some(k) == shared) {
            let horizontal_lux = annual::shares_bake(&study.cases[k], &input.setups[k]);
            annual_report = Some(annual::run(
                annual_input,
                horizontal_lux.map(|horizontal_lux| annual::SharedBake {
                    bake: &bake,
                    case: &study.cases[k].name,
                    horizontal_lux,
                }),
                &annual_context,
                &mut out,
                &mut annual_warnings,
            )?);
            tell(&annual_warnings);
        }
    }
    if parts > 1 {
        let made = parts::run_apart(parts, &apart, &mut out, path, |k, out| {
            one_case(k, out).map(|(case_done, _)| case_done)
        })?;
        for (k, case_done) in made {
            done[k] = Some(case_done);
        }
    }
    let (annual_report, annual_viewer) = match (&input.annual, annual_report) {
        (_, Some((done, viewer))) => (Some(done), viewer),
        (Some(annual_input), None) => {
            let (done, viewer) = annual::run(
                annual_input,
                None,
                &annual_context,
                &mut out,
                &mut annual_warnings,
            )?;
            tell(&annual_warnings);
            (Some(done), viewer)
        }
        (None, None) => (None, None),
    };
    // The warnings in the single process's order: the input's, each case's, and the year's
    // after the case it builds on (or last). Ranks other than 0 hold only their own cases'.
    let mut warnings = input.warnings.clone();
    let mut cases = Vec::new();
    let mut viewers: Vec<Option<String>> = Vec::new();
    for (k, case_done) in done.into_iter().enumerate() {
        if let Some(d) = case_done {
            warnings.extend(d.warnings);
            cases.push(d.report);
            viewers.push(d.viewer);
        }
        if Some(k) == shared {
            warnings.append(&mut annual_warnings);
        }
    }
    warnings.append(&mut annual_warnings);
    let report = StudyReport {
        lambert_version: env!("CARGO_PKG_VERSION").into(),
        study: path.display().to_string(),
        scene: input.scene_path.display().to_string(),
        quality: study.quality,
        site: study.site,
        north_deg: study.north_deg,
        ground_reflectance: study.ground_reflectance,
        units: Units::default(),
        grids: input.grids.clone(),
        cases,
        annual: annual_report,
        warnings: warnings.clone(),
        total_seconds: start.elapsed().as_secs_f64(),
    };
    out.bytes(
        "report.json".into(),
        &serde_json::to_vec_pretty(&report).unwrap_or_default(),
    )?;
    let html_path = match &study.outputs.html {
        Some(h) => file::beside(path, h),
        None => out.directory.join("report.html"),
    };
    let page = html::page(&report, &viewers, annual_viewer.as_deref(), &|p: &Path| {
        out.kept(p).map(<[u8]>::to_vec)
    });
    out.stage_at(&html_path, page.as_bytes())?;
    let (directory, files) = out.commit()?;
    Ok(StudyOutcome {
        report,
        directory,
        files,
        warnings,
    })
}

/// One case: its bake, readings, metrics and files; its report, and the bake for the year to
/// build on.
#[allow(clippy::too_many_arguments)]
fn run_case(
    study: &StudyFile,
    case: &CaseSpec,
    setup: &CaseSetup,
    input: &Input,
    out: &mut OutputDir,
    threads: usize,
    observer: &dyn Observer,
) -> Result<(CaseReport, Bake, Vec<Warning>)> {
    let lit = case::case_scene(&input.scene, setup);
    let (bake, settings) = bake_case(study, case, setup, &lit, input, threads, observer)?;
    let warnings = bake
        .report
        .warnings
        .iter()
        .map(|w| {
            Warning::new(
                format!("case '{}': {}", case.name, w.place),
                w.message.clone(),
            )
        })
        .collect();
    let readings = CaseReadings::of(&bake, input, case::daylight_factor_base(case, setup));
    let mut report = case_report(study, case, setup, &bake, &readings, input);
    report.glare = glare(study, &lit, &bake, threads)?;
    write_case(
        out,
        study,
        case,
        &lit,
        &bake,
        &settings,
        &readings,
        input,
        &mut report,
    )?;
    Ok((report, bake, warnings))
}

/// Everything a study reads, checked before the first bake, so that a mistake in the last case
/// costs nothing.
struct Input<'a> {
    setups: Vec<CaseSetup>,
    scene_path: PathBuf,
    /// The luminaire schedule and the photometry files it read.
    luminaire_files: Vec<PathBuf>,
    /// The scene with the study's glazing applied.
    scene: Scene,
    grids: Vec<Grid>,
    point_sets: Vec<(String, Vec<Sensor>)>,
    /// The grids' sensors, then the points files', in order.
    sensors: Vec<Sensor>,
    annual: Option<annual::AnnualInput<'a>>,
    df_scale: Option<Scale>,
    lux_scale: Option<Scale>,
    /// From import and from checking the weather file.
    warnings: Vec<Warning>,
}

impl<'a> Input<'a> {
    fn prepare(study: &'a StudyFile, path: &Path) -> Result<Input<'a>> {
        let invalid = |place: &str, message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: place.into(),
            message,
        };
        check_study(study, path)?;
        let scale_of = |s: &Option<String>| s.as_deref().map(Scale::parse).transpose();
        let df_scale = scale_of(&study.outputs.daylight_factor_scale)?;
        let lux_scale = scale_of(&study.outputs.illuminance_scale)?;
        let setups: Vec<CaseSetup> = study
            .cases
            .iter()
            .map(|c| case::setup(study, c, path))
            .collect::<Result<_>>()?;
        let scene_file = study.scene.as_deref().ok_or_else(|| {
            invalid(
                "scene",
                "the study names no scene: give \"scene\" (relative to the study file) or --scene"
                    .into(),
            )
        })?;
        let scene_path = beside(path, scene_file);
        let imported = crate::io::gltf::import(
            &scene_path,
            &crate::io::gltf::ImportOptions {
                emissive_scale: study.emissive_scale,
                two_sided: study.two_sided,
                require_light: false,
            },
        )?;
        let mut scene = imported.scene;
        let mut luminaire_files = Vec::new();
        if let Some(schedule) = &study.luminaires {
            let (lights, files) = crate::io::luminaires::read(&beside(path, schedule))?;
            for (light, name) in lights {
                scene.push_light(light, name);
            }
            luminaire_files = files;
        }
        check_groups(study, &scene, path)?;
        apply_glazing(study, &mut scene, &scene_path, path)?;
        check_lit(study, &setups, &scene, path)?;
        let mut warnings = imported.warnings;
        let grids = grids(study, &scene, path)?;
        let mut point_sets: Vec<(String, Vec<Sensor>)> = Vec::new();
        for p in &study.points {
            point_sets.push((
                p.name.clone(),
                crate::io::points::read(&beside(path, &p.file))?,
            ));
        }
        check_museum_limits(study, &grids, path)?;
        let sensors: Vec<Sensor> = grids
            .iter()
            .flat_map(|g| g.sensors.iter().copied())
            .chain(point_sets.iter().flat_map(|(_, s)| s.iter().copied()))
            .collect();
        let annual = match &study.annual {
            Some(spec) => Some(annual::AnnualInput {
                spec,
                thresholds: annual::thresholds(spec, path)?,
                weather: annual::weather(spec, study, path, &mut warnings)?,
            }),
            None => None,
        };
        Ok(Input {
            setups,
            scene_path,
            luminaire_files,
            scene,
            grids,
            point_sets,
            sensors,
            annual,
            df_scale,
            lux_scale,
            warnings,
        })
    }
}

/// The study as a whole: something to compute, distinct case names, a north angle and a site
/// in range.
fn check_study(study: &StudyFile, path: &Path) -> Result<()> {
    let invalid = |place: &str, message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: place.into(),
        message,
    };
    for (k, g) in study.glare.iter().enumerate() {
        let [eye, view, up] = [g.observer, g.view, g.up].map(crate::math::DVec3::from_array);
        let sideways =
            (up - view.normalize_or_zero() * up.dot(view.normalize_or_zero())).try_normalize();
        if !(eye.is_finite() && view.try_normalize().is_some() && sideways.is_some()) {
            return Err(invalid(
                &format!("glare[{k}] ('{}')", g.name),
                "observer must be finite, view a direction, and up not along it".into(),
            ));
        }
        if !(1..=1 << 24).contains(&g.rays) || g.limit.is_some_and(|l| !l.is_finite()) {
            return Err(invalid(
                &format!("glare[{k}] ('{}')", g.name),
                "rays must be in 1..=16777216 and limit a number".into(),
            ));
        }
    }
    if study.cases.is_empty() && study.annual.is_none() {
        return Err(invalid(
            "cases",
            "the study has no cases and no \"annual\" run: nothing to compute".into(),
        ));
    }
    let mut names = std::collections::HashSet::new();
    for c in &study.cases {
        if !names.insert(slug(&c.name)) {
            return Err(invalid(
                &format!("case '{}'", c.name),
                "two cases have this name (or the same file name)".into(),
            ));
        }
    }
    if !(study.north_deg.is_finite()) {
        return Err(invalid("north_deg", "must be a number of degrees".into()));
    }
    if !(study.emissive_scale.is_finite() && study.emissive_scale >= 0.0) {
        return Err(invalid(
            "emissive_scale",
            format!("must be a finite number >= 0, got {}", study.emissive_scale),
        ));
    }
    if let Some(a) = study.sensor_reuse {
        if !(a.is_finite() && (0.0..1.0).contains(&a)) {
            return Err(invalid(
                "sensor_reuse",
                format!("must be in [0, 1) (Ward's accuracy; 0: off), got {a}"),
            ));
        }
    }
    if let Some(site) = &study.site {
        if !((-90.0..=90.0).contains(&site.latitude)
            && (-180.0..=180.0).contains(&site.longitude)
            && (-14.0..=14.0).contains(&site.time_zone))
        {
            return Err(invalid(
                "site",
                format!("latitude {} must be in [-90, 90], longitude {} in [-180, 180], time_zone {} in [-14, 14] hours", site.latitude, site.longitude, site.time_zone),
            ));
        }
    }
    Ok(())
}

/// Each case's dimmed groups must name light groups of the scene (`radiosity::groups`: its
/// luminaire groups, other lights by name, emissive materials), with factors in [0, 1].
fn check_groups(study: &StudyFile, scene: &crate::scene::Scene, path: &Path) -> Result<()> {
    let known: std::collections::BTreeSet<String> = crate::radiosity::groups::of(scene, false)
        .into_iter()
        .map(|g| g.name)
        .collect();
    for case in &study.cases {
        for (name, &f) in &case.groups {
            let place = format!("case '{}'.groups.{name}", case.name);
            if !known.contains(name.as_str()) {
                let names: Vec<&str> = known.iter().map(String::as_str).collect();
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    place,
                    message: format!(
                        "no light or emissive material is in this group (the groups: {})",
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                });
            }
            if !(0.0..=1.0).contains(&f) {
                return Err(Error::Invalid {
                    path: path.to_path_buf(),
                    place,
                    message: format!("must be a factor in [0, 1] (0: off), got {f}"),
                });
            }
        }
    }
    Ok(())
}

/// Mark the study's glazing materials as panes of the stated transmittance.
fn apply_glazing(
    study: &StudyFile,
    scene: &mut Scene,
    scene_path: &Path,
    path: &Path,
) -> Result<()> {
    for g in &study.glazing {
        let invalid = |message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: format!("glazing '{}'", g.material),
            message,
        };
        if let Some(t) = g.normal_transmittance {
            if !(t > 0.0 && t < 1.0) {
                return Err(invalid(format!(
                    "normal_transmittance {t} must be in (0, 1)"
                )));
            }
        }
        let ior = g.ior.unwrap_or(1.5);
        if !(ior > 1.0 && ior < 4.0) {
            return Err(invalid(format!("ior {ior} must be in (1, 4)")));
        }
        let mut found = false;
        for m in scene.materials.iter_mut().filter(|m| m.name == g.material) {
            m.transmission = 1.0;
            m.ior = ior;
            m.normal_transmittance = g.normal_transmittance;
            m.reflectance = Rgb::ZERO;
            found = true;
        }
        if !found {
            return Err(invalid(format!(
                "{} has no material called '{}'",
                scene_path.display(),
                g.material
            )));
        }
    }
    Ok(())
}

/// Museum limits: positive, and naming grids that exist.
fn check_museum_limits(study: &StudyFile, grids: &[Grid], path: &Path) -> Result<()> {
    let Some(museum) = &study.metrics.museum else {
        return Ok(());
    };
    for limit in &museum.limits {
        let invalid = |message: String| Error::Invalid {
            path: path.to_path_buf(),
            place: format!("museum limit '{}'", limit.category),
            message,
        };
        if !(limit.max_lux > 0.0 && limit.max_lux.is_finite()) {
            return Err(invalid(format!("max_lux {} must be > 0", limit.max_lux)));
        }
        if let Some(h) = limit.max_lux_hours_per_year {
            if !(h > 0.0 && h.is_finite()) {
                return Err(invalid(format!("max_lux_hours_per_year {h} must be > 0")));
            }
        }
        for g in limit.grids.iter().flatten() {
            if !grids.iter().any(|x| &x.name == g) {
                return Err(invalid(format!("no grid is called '{g}'")));
            }
        }
    }
    Ok(())
}

/// Every case has light: a sky, or a lamp or emissive material left on by its groups and its
/// `electric_light`. Checked here rather than when the case's bake starts, so that a dark last
/// case does not cost the bakes of the cases before it.
fn check_lit(study: &StudyFile, setups: &[CaseSetup], scene: &Scene, path: &Path) -> Result<()> {
    for (case, setup) in study.cases.iter().zip(setups) {
        if setup.sky.is_none() && !case::case_scene(scene, setup).has_light() {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                place: format!("case '{}'", case.name),
                message: "no sky and no light in the model: nothing lights this case".into(),
            });
        }
    }
    Ok(())
}

/// The results directory: as given, else the study's `outputs.directory`, else
/// `<study>_results` beside the study file.
fn output_directory(study: &StudyFile, path: &Path, out_dir: Option<&Path>) -> PathBuf {
    match out_dir {
        Some(d) => d.to_path_buf(),
        None => match &study.outputs.directory {
            Some(d) => beside(path, d),
            None => {
                let stem = path
                    .file_stem()
                    .map(|s| s.to_string_lossy().into_owned())
                    .unwrap_or_else(|| "study".into());
                beside(path, &format!("{stem}_results"))
            }
        },
    }
}

/// The bake of one case at the study's quality with the case's sky.
#[allow(clippy::too_many_arguments)]
fn bake_case(
    study: &StudyFile,
    case: &CaseSpec,
    setup: &CaseSetup,
    lit: &Scene,
    input: &Input,
    threads: usize,
    observer: &dyn Observer,
) -> Result<(Bake, BakeSettings)> {
    let mut settings = BakeSettings::preset(study.quality);
    settings.sky = setup.sky;
    settings.max_memory_bytes = study.max_memory_bytes;
    if let Some(a) = study.sensor_reuse {
        settings.sensor_reuse = a;
    }
    let bake = crate::pipeline::run(lit, &settings, &input.sensors, threads, observer)
        .map_err(|e| e.during(&format!("case '{}'", case.name)))?;
    Ok((bake, settings))
}

/// A case's illuminance at its sensors, split by grid and points file in the order they were
/// given, with the daylight factor's reference where the case has one.
struct CaseReadings {
    lux: Vec<f64>,
    /// Grids first, then points files.
    ranges: Vec<Range<usize>>,
    df_base: Option<f64>,
}

impl CaseReadings {
    fn of(bake: &Bake, input: &Input, df_base: Option<f64>) -> CaseReadings {
        let mut ranges = Vec::new();
        let mut offset = 0;
        let sizes = input
            .grids
            .iter()
            .map(|g| g.sensors.len())
            .chain(input.point_sets.iter().map(|(_, s)| s.len()));
        for n in sizes {
            ranges.push(offset..offset + n);
            offset += n;
        }
        CaseReadings {
            lux: bake.readings.iter().map(|r| r.illuminance_lux).collect(),
            ranges,
            df_base,
        }
    }

    /// Illuminance of set `k` (grids, then points files), lux.
    fn lux(&self, k: usize) -> &[f64] {
        &self.lux[self.ranges[k].clone()]
    }

    /// Daylight factor of set `k`, percent, where the case has one.
    fn daylight_factor(&self, k: usize) -> Option<Vec<f64>> {
        self.df_base
            .map(|e| self.lux(k).iter().map(|v| 100.0 * v / e).collect())
    }
}

/// A case's metrics: statistics per grid and points file, museum limits, per material
/// summaries (pictures are added as they are written).
fn case_report(
    study: &StudyFile,
    case: &CaseSpec,
    setup: &CaseSetup,
    bake: &Bake,
    readings: &CaseReadings,
    input: &Input,
) -> CaseReport {
    let m = &study.metrics;
    let df_stats = |df: Option<Vec<f64>>| {
        df.map(|df| metrics::stats(&df, "%", &m.daylight_factor_thresholds_percent))
    };
    let grids: Vec<GridReport> = input
        .grids
        .iter()
        .enumerate()
        .map(|(k, g)| GridReport {
            name: g.name.clone(),
            kind: g.kind,
            points: g.sensors.len(),
            columns: g.columns,
            rows: g.rows,
            spacing_m: [g.spacing_u_m, g.spacing_v_m],
            floor_area_m2: g.floor_area_m2,
            lighting_power_density_w_m2: g
                .floor_area_m2
                .filter(|a| *a > 0.0)
                .zip(bake.report.luminaire_watts)
                .map(|(a, w)| w / a),
            illuminance: metrics::stats(readings.lux(k), "lx", &m.illuminance_thresholds_lux),
            daylight_factor: df_stats(readings.daylight_factor(k)),
            targets: metrics::check_targets(
                &g.targets,
                readings.lux(k),
                readings.daylight_factor(k).as_deref(),
            ),
            picture: None,
        })
        .collect();
    let points: Vec<PointsReport> = input
        .point_sets
        .iter()
        .enumerate()
        .map(|(k, (name, s))| {
            let k = input.grids.len() + k;
            PointsReport {
                name: name.clone(),
                points: s.len(),
                illuminance: metrics::stats(readings.lux(k), "lx", &m.illuminance_thresholds_lux),
                daylight_factor: df_stats(readings.daylight_factor(k)),
            }
        })
        .collect();
    let df_base = readings.df_base;
    CaseReport {
        name: case.name.clone(),
        sky: case.sky.clone(),
        time: case.time.clone(),
        sun: setup.sun,
        perez: setup.perez,
        electric_light: setup.electric,
        unobstructed_sky_horizontal_lux: setup.sky.map(|s| s.horizontal_illuminance_lux),
        daylight_factor_reference_lux: df_base,
        grids,
        points,
        museum: museum_limits(study, &input.grids, readings),
        glare: Vec::new(),
        // Every surface has a value: area-weighted summaries per material from the solved
        // elements, inside faces apart from outside ones (those that see the open sky over more
        // than half of their hemisphere: the outer skin of double-sided walls and roofs).
        surfaces: surface_summaries(bake, df_base),
        bake: CaseBake::of(bake),
    }
}

/// The Unified Glare Rating at each of the study's observers, on the case's bake (none for a
/// case without luminaires with photometry).
fn glare(
    study: &StudyFile,
    lit: &Scene,
    bake: &Bake,
    threads: usize,
) -> Result<Vec<report::GlareReport>> {
    let luminaires = lit
        .lights
        .iter()
        .any(|l| matches!(l, crate::scene::light::Light::Goniometric { .. }));
    if study.glare.is_empty() || !luminaires {
        return Ok(Vec::new());
    }
    let scene = crate::render::RenderScene::from_bake(lit, bake);
    let vis = scene.visibility(threads)?;
    Ok(study
        .glare
        .iter()
        .map(|g| {
            let [eye, view, up] = [g.observer, g.view, g.up].map(crate::math::DVec3::from_array);
            let u = crate::render::glare::ugr(&scene, &vis, eye, view, up, g.rays);
            report::GlareReport {
                name: g.name.clone(),
                observer: g.observer,
                view: g.view,
                ugr: u.ugr,
                background_cd_m2: u.background_cd_m2,
                limit: g.limit,
                within_limit: g.limit.map(|l| u.ugr.is_none_or(|v| v <= l)),
                terms: u.terms,
            }
        })
        .collect())
}

/// Museum: vertical illuminance against conservation limits, every exceedance listed.
fn museum_limits(study: &StudyFile, grids: &[Grid], readings: &CaseReadings) -> Vec<MuseumReport> {
    let Some(spec) = &study.metrics.museum else {
        return Vec::new();
    };
    let mut museum = Vec::new();
    for limit in &spec.limits {
        let chosen: Vec<(&Grid, &[f64])> = grids
            .iter()
            .enumerate()
            .map(|(k, g)| (g, readings.lux(k)))
            .filter(|(g, _)| match &limit.grids {
                Some(list) => list.contains(&g.name),
                None => g.kind == grid::GridKind::Vertical,
            })
            .collect();
        let mut over = Vec::new();
        let mut checked = 0;
        let mut worst: f64 = 0.0;
        for (g, values) in &chosen {
            checked += values.len();
            worst = values.iter().cloned().fold(worst, f64::max);
            over.extend(metrics::exceedances(
                &g.name,
                &g.sensors,
                values,
                limit.max_lux,
            ));
        }
        over.sort_by(|a, b| b.ratio.total_cmp(&a.ratio));
        museum.push(MuseumReport {
            category: limit.category.clone(),
            limit_lux: limit.max_lux,
            grids: chosen.iter().map(|(g, _)| g.name.clone()).collect(),
            points_checked: checked,
            points_over: over.len(),
            share_over: if checked > 0 {
                over.len() as f64 / checked as f64
            } else {
                0.0
            },
            maximum_lux: worst,
            passes: over.is_empty(),
            exceedances: over,
        });
    }
    museum
}

/// A case's files: per grid a CSV and a false-colour picture (its path goes into the grid's
/// report), per points file a CSV, and the baked glTF.
#[allow(clippy::too_many_arguments)]
fn write_case(
    out: &mut OutputDir,
    study: &StudyFile,
    case: &CaseSpec,
    lit: &Scene,
    bake: &Bake,
    settings: &BakeSettings,
    readings: &CaseReadings,
    input: &Input,
    report: &mut CaseReport,
) -> Result<()> {
    let slug_case = slug(&case.name);
    let df_base = readings.df_base;
    for (k, g) in input.grids.iter().enumerate() {
        let stem = format!("{}_{}", slug_case, slug(&g.name));
        if study.outputs.csv {
            let csv = crate::io::points::to_csv(
                &g.sensors,
                &bake.readings[readings.ranges[k].clone()],
                df_base,
            );
            out.bytes(format!("{stem}.csv"), csv.as_bytes())?;
        }
        if study.outputs.pictures {
            let (values, unit, scale) = match readings.daylight_factor(k) {
                Some(df) => {
                    let scale = input.df_scale.unwrap_or_else(|| plan::auto_scale(&df));
                    (df, "DF %", scale)
                }
                None => {
                    let lux = readings.lux(k);
                    let scale = input.lux_scale.unwrap_or_else(|| plan::auto_scale(lux));
                    (lux.to_vec(), "lux", scale)
                }
            };
            let title = format!("{}: {} ({})", case.name, g.name, unit);
            let picture = plan::picture(g, &values, &scale, unit, &title, study.north_deg);
            let name = format!("{stem}.png");
            let png = picture.png(&out.directory.join(&name))?;
            let p = out.bytes_kept(name, &png)?;
            report.grids[k].picture = Some(p.display().to_string());
        }
    }
    for (k, (name, s)) in input.point_sets.iter().enumerate() {
        if study.outputs.csv {
            let range = readings.ranges[input.grids.len() + k].clone();
            let csv = crate::io::points::to_csv(s, &bake.readings[range], df_base);
            out.bytes(format!("{}_{}.csv", slug_case, slug(name)), csv.as_bytes())?;
        }
    }
    if study.outputs.baked_gltf {
        let mut extras = Extras::new(&input.scene_path.display().to_string(), settings, bake);
        extras.study_case = Some(case.name.clone());
        extras.daylight_factor_percent_per_lux = df_base.map(|e| 100.0 / e);
        let p = out.directory.join(format!("{slug_case}.glb"));
        for (file, bytes) in crate::io::baked::encode(&p, lit, &bake.baked, &extras, df_base)?.files
        {
            let name = file.file_name().map(|n| n.to_string_lossy().into_owned());
            out.bytes(name.unwrap_or_default(), &bytes)?;
        }
    }
    Ok(())
}

/// Per material and side (inside, outside), the area, mean, minimum and maximum of the
/// element-average illuminance (and the mean daylight factor against `df_base`).
fn surface_summaries(bake: &Bake, df_base: Option<f64>) -> Vec<SurfaceReport> {
    #[derive(Default)]
    struct Acc {
        area: f64,
        integral: f64,
        min: f64,
        max: f64,
    }
    let mut acc: std::collections::BTreeMap<(String, bool), Acc> = Default::default();
    for (i, e) in bake.mesh.elements.iter().enumerate() {
        let t = bake.mesh.faces[e.face as usize].triangle as usize;
        let material = bake.scene.material_of(t).name.clone();
        let outside = bake.sky_view.get(i).is_some_and(|&v| v > 0.5);
        let lux = luminance(bake.direct_illuminance[i] + bake.indirect_illuminance[i]);
        let a = acc.entry((material, outside)).or_insert(Acc {
            min: f64::INFINITY,
            max: f64::NEG_INFINITY,
            ..Default::default()
        });
        a.area += e.area_m2;
        a.integral += e.area_m2 * lux;
        a.min = a.min.min(lux);
        a.max = a.max.max(lux);
    }
    acc.into_iter()
        .map(|((material, outside), a)| {
            let mean = a.integral / a.area.max(f64::MIN_POSITIVE);
            SurfaceReport {
                material,
                side: if outside { "outside" } else { "inside" }.into(),
                area_m2: a.area,
                mean_lux: mean,
                min_lux: a.min,
                max_lux: a.max,
                mean_daylight_factor_percent: df_base.map(|e| 100.0 * mean / e),
            }
        })
        .collect()
}

/// Build the grids of a study.
///
/// # Errors
/// A grid that cannot be laid out, with its name.
pub fn grids(study: &StudyFile, scene: &Scene, path: &Path) -> Result<Vec<Grid>> {
    let zone = study
        .metrics
        .museum
        .as_ref()
        .map(|m| m.wall_zone)
        .unwrap_or_else(default_zone);
    let mut out: Vec<Grid> = Vec::new();
    if study.grids.is_empty() && study.points.is_empty() {
        // Nothing asked for: a work plane over the whole model's footprint.
        let (lo, hi) = (scene.bounds_min, scene.bounds_max);
        out.push(grid::horizontal(
            scene,
            "work plane",
            &Area::Region {
                min: [lo.x, lo.z],
                max: [hi.x, hi.z],
                floor: lo.y,
            },
            default_height(),
            default_border(),
            None,
            path,
        )?);
    }
    for spec in &study.grids {
        let g = match spec {
            GridSpec::Horizontal {
                name,
                surface,
                region,
                height,
                border,
                spacing,
                ..
            } => {
                let area = match (surface, region) {
                    (Some(s), None) => Area::Surface(s),
                    (None, Some(r)) => Area::Region {
                        min: r.min,
                        max: r.max,
                        floor: r.floor.unwrap_or(scene.bounds_min.y),
                    },
                    _ => {
                        return Err(Error::Invalid {
                            path: path.to_path_buf(),
                            place: format!("grid '{name}'"),
                            message: "give either \"surface\" or \"region\"".into(),
                        })
                    }
                };
                grid::horizontal(scene, name, &area, *height, *border, *spacing, path)?
            }
            GridSpec::Wall {
                name,
                surface,
                zone: z,
                floor,
                offset,
                facing,
                spacing,
                ..
            } => grid::wall(
                scene,
                name,
                surface,
                z.unwrap_or(zone),
                *floor,
                *offset,
                facing.map(DVec3::from),
                *spacing,
                path,
            )?,
        };
        let mut g = g;
        g.targets = spec.targets();
        if out.iter().any(|o| o.name == g.name) {
            return Err(Error::Invalid {
                path: path.to_path_buf(),
                place: format!("grid '{}'", g.name),
                message: "two grids have this name".into(),
            });
        }
        out.push(g);
    }
    Ok(out)
}

/// File-name-safe form of a name.
fn slug(name: &str) -> String {
    let s: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() {
                c.to_ascii_lowercase()
            } else {
                '_'
            }
        })
        .collect();
    let s = s.trim_matches('_').to_string();
    if s.is_empty() {
        "unnamed".into()
    } else {
        s
    }
}
