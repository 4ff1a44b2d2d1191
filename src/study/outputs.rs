//! What a case writes and reports: readings per grid, statistics, museum exceedances, glare, the
//! CSV and plan files.

use super::case::CaseSetup;
use super::file::{beside, slug, CaseSpec, StudyFile};
use super::grid::{self, Grid};
use super::input::Input;
use super::report::{CaseBake, CaseReport, GridReport, MuseumReport, PointsReport, SurfaceReport};
use super::{metrics, plan, report};
use crate::error::Result;
use crate::io::baked::Extras;
use crate::io::OutputDir;
use crate::math::luminance;
use crate::pipeline::{Bake, BakeSettings};
use crate::scene::Scene;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// The results directory: as given, else the study's `outputs.directory`, else
/// `<study>_results` beside the study file.
pub(super) fn output_directory(study: &StudyFile, path: &Path, out_dir: Option<&Path>) -> PathBuf {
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

/// A case's illuminance at its sensors, split by grid and points file in the order they were
/// given, with the daylight factor's reference where the case has one.
pub(super) struct CaseReadings {
    pub(super) lux: Vec<f64>,
    /// Grids first, then points files.
    pub(super) ranges: Vec<Range<usize>>,
    pub(super) df_base: Option<f64>,
}

impl CaseReadings {
    pub(super) fn of(bake: &Bake, input: &Input, df_base: Option<f64>) -> CaseReadings {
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
    pub(super) fn lux(&self, k: usize) -> &[f64] {
        &self.lux[self.ranges[k].clone()]
    }

    /// Daylight factor of set `k`, percent, where the case has one.
    pub(super) fn daylight_factor(&self, k: usize) -> Option<Vec<f64>> {
        self.df_base
            .map(|e| self.lux(k).iter().map(|v| 100.0 * v / e).collect())
    }
}

/// A case's metrics: statistics per grid and points file, museum limits, per material
/// summaries (pictures are added as they are written).
// Long: one report field a line, in the order the report lists them.
pub(super) fn case_report(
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
pub(super) fn glare(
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
pub(super) fn museum_limits(
    study: &StudyFile,
    grids: &[Grid],
    readings: &CaseReadings,
) -> Vec<MuseumReport> {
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

/// A case baked and read: what its files are written from.
#[derive(Clone, Copy)]
pub(super) struct CaseMade<'a> {
    pub(super) study: &'a StudyFile,
    pub(super) case: &'a CaseSpec,
    /// The case's scene (its lights and sky).
    pub(super) lit: &'a Scene,
    pub(super) bake: &'a Bake,
    pub(super) settings: &'a BakeSettings,
    pub(super) readings: &'a CaseReadings,
    pub(super) input: &'a Input<'a>,
}

/// A case's files: per grid a CSV and a false-colour picture (its path goes into the grid's
/// report), per points file a CSV, and the baked glTF.
// Long: each output of a case (CSV, picture, points, baked file) in the order they are listed.
pub(super) fn write_case(
    out: &mut OutputDir,
    made: &CaseMade,
    report: &mut CaseReport,
) -> Result<()> {
    let CaseMade {
        study,
        case,
        lit,
        bake,
        settings,
        readings,
        input,
    } = *made;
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
pub(super) fn surface_summaries(bake: &Bake, df_base: Option<f64>) -> Vec<SurfaceReport> {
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
