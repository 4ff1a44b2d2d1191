//! The annual part of a study: a weather file's year at the study's grids and points by
//! daylight coefficients (`crate::annual`), with IES LM-83 spatial daylight autonomy and annual
//! sunlight exposure, useful daylight illuminance, and museum exposure in lux hours.

use super::grid::Grid;
use super::{beside, daylight_scene, plan, slug, StudyFile, Written};
use crate::annual::{self, AnnualSettings, PointMetrics, Thresholds};
use crate::error::{Error, Result, Warning};
use crate::pipeline::{BakeSettings, Observer};
use crate::scene::Scene;
use crate::sensors::Sensor;
use crate::sky::{Sky, SkyModel};
use crate::sun::Site;
use crate::weather::Weather;
use serde::Deserialize;
use serde_json::{json, Value};
use std::path::Path;

/// `annual` in the study file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AnnualSpec {
    /// EnergyPlus weather file (EPW), relative to the study file. Its LOCATION gives the site.
    pub weather: String,
    /// Occupied hours, local standard time `[from, to)` (IES LM-83: 8 to 18).
    #[serde(default = "default_occupied")]
    pub occupied_hours: [f64; 2],
    #[serde(default = "default_da")]
    pub daylight_autonomy_lux: f64,
    /// Share of occupied hours for spatial daylight autonomy (0.5).
    #[serde(default = "default_share")]
    pub sda_share: f64,
    #[serde(default = "default_ase_lux")]
    pub ase_lux: f64,
    #[serde(default = "default_ase_hours")]
    pub ase_hours: f64,
    /// UDI band limits, lux (100, 300, 3000).
    #[serde(default = "default_udi")]
    pub udi_lux: [f64; 3],
    /// Museum exposure over every hour of the file (true) or the occupied hours only.
    #[serde(default = "super::default_true")]
    pub exposure_all_hours: bool,
    /// Clock-time rules for `occupied_hours`: `none` (standard time), `eu` or `us`.
    #[serde(default)]
    pub daylight_saving: annual::DaylightSaving,
    /// Also write every hour's illuminance per sensor (`annual_<grid>_hourly.csv`, one row per
    /// record), for metrics of one's own.
    #[serde(default)]
    pub hourly_csv: bool,
}

fn default_occupied() -> [f64; 2] {
    [8.0, 18.0]
}
fn default_da() -> f64 {
    300.0
}
fn default_share() -> f64 {
    0.5
}
fn default_ase_lux() -> f64 {
    1000.0
}
fn default_ase_hours() -> f64 {
    250.0
}
fn default_udi() -> [f64; 3] {
    [100.0, 300.0, 3000.0]
}

/// The thresholds, checked; errors name the field.
pub fn thresholds(spec: &AnnualSpec, path: &Path) -> Result<Thresholds> {
    let invalid = |field: &str, message: String| Error::Invalid {
        path: path.to_path_buf(),
        place: format!("annual.{field}"),
        message,
    };
    let [from, to] = spec.occupied_hours;
    if !(0.0..24.0).contains(&from) || !(from < to && to <= 24.0) {
        return Err(invalid(
            "occupied_hours",
            format!("[{from}, {to}]: two clock hours with 0 <= from < to <= 24"),
        ));
    }
    for (field, v) in [
        ("daylight_autonomy_lux", spec.daylight_autonomy_lux),
        ("ase_lux", spec.ase_lux),
        ("ase_hours", spec.ase_hours),
    ] {
        if !(v > 0.0 && v.is_finite()) {
            return Err(invalid(field, format!("{v} must be > 0")));
        }
    }
    if !(spec.sda_share > 0.0 && spec.sda_share <= 1.0) {
        return Err(invalid(
            "sda_share",
            format!("{} must be in (0, 1]", spec.sda_share),
        ));
    }
    let u = spec.udi_lux;
    if !(u[0] > 0.0 && u[0] < u[1] && u[1] < u[2] && u[2].is_finite()) {
        return Err(invalid(
            "udi_lux",
            format!("{u:?}: three increasing illuminances > 0"),
        ));
    }
    Ok(Thresholds {
        occupied_from_hours: from,
        occupied_to_hours: to,
        da_lux: spec.daylight_autonomy_lux,
        sda_share: spec.sda_share,
        ase_lux: spec.ase_lux,
        ase_hours: spec.ase_hours,
        udi_lux: u,
        exposure_all_hours: spec.exposure_all_hours,
    })
}

/// Read the weather file and check it fits the study (before any bake).
pub fn weather(
    spec: &AnnualSpec,
    study: &StudyFile,
    path: &Path,
    warnings: &mut Vec<Warning>,
) -> Result<Weather> {
    let w = crate::weather::read_epw(&beside(path, &spec.weather))?;
    if let Some(site) = &study.site {
        if (site.latitude - w.latitude_deg).abs() > 0.5
            || (site.longitude - w.longitude_deg).abs() > 0.5
            || site.time_zone != w.time_zone_hours
        {
            warnings.push(Warning::new(
                "annual",
                format!(
                    "the study's site ({}, {}, UTC{:+}) differs from the weather file's ({}, {}, UTC{:+}); the annual run uses the weather file's",
                    site.latitude, site.longitude, site.time_zone, w.latitude_deg, w.longitude_deg, w.time_zone_hours
                ),
            ));
        }
    }
    if !(8760..=8784).contains(&w.hours.len()) {
        warnings.push(Warning::new(
            "annual",
            format!(
                "the weather file has {} hourly records, not a year: exposures are over its period",
                w.hours.len()
            ),
        ));
    }
    Ok(w)
}

/// Everything the annual run needs from the study, already checked.
pub struct AnnualInput<'a> {
    pub spec: &'a AnnualSpec,
    pub thresholds: Thresholds,
    pub weather: Weather,
}

/// A daylight bake to build the year on: the study's own daylight-factor case (same scene
/// without lamps, same quality, CIE overcast sky), by name, with its sky's horizontal
/// illuminance.
pub(super) struct SharedBake<'a> {
    pub bake: &'a crate::Bake,
    pub case: &'a str,
    pub horizontal_lux: f64,
}

/// What the year is run over: the study, its scene and sensors.
pub(super) struct Context<'a> {
    pub study: &'a StudyFile,
    pub path: &'a Path,
    pub scene: &'a Scene,
    pub grids: &'a [Grid],
    pub point_sets: &'a [(String, Vec<Sensor>)],
    pub sensors: &'a [Sensor],
    pub threads: usize,
    pub observer: &'a dyn Observer,
}

/// Run the year and write its CSVs and pictures; returns the report's `annual` entry.
pub(super) fn run(
    input: &AnnualInput,
    shared: Option<SharedBake>,
    context: &Context,
    out: &mut Written,
    warnings: &mut Vec<Warning>,
) -> Result<Value> {
    let Context {
        study,
        path,
        scene,
        grids,
        point_sets,
        sensors,
        threads,
        observer,
    } = *context;
    let w = &input.weather;
    let t = &input.thresholds;
    observer.note(&format!(
        "annual: {} hours of {} by daylight coefficients",
        w.hours.len(),
        if w.place.is_empty() {
            "the weather file"
        } else {
            &w.place
        }
    ));
    // The mesh and form factors of a daylight bake under the CIE overcast sky (its daylight
    // factors come with it): the study's daylight-factor case's, or one of its own.
    let lit = daylight_scene(scene);
    let mut settings = BakeSettings::preset(study.quality);
    let (own, reference_lux, shared_case) = match shared {
        Some(s) => (None, s.horizontal_lux, Some(s)),
        None => {
            let reference_lux = 10_000.0;
            settings.sky = Some(
                Sky::new(
                    SkyModel::CieOvercast,
                    reference_lux,
                    study.ground_reflectance,
                )
                .map_err(|m| Error::Invalid {
                    path: path.to_path_buf(),
                    place: "ground_reflectance".into(),
                    message: m,
                })?,
            );
            let bake = crate::run(&lit, &settings, sensors, threads, observer)?;
            warnings.extend(
                bake.report
                    .warnings
                    .iter()
                    .map(|x| Warning::new(format!("annual: {}", x.place), x.message.clone())),
            );
            (Some(bake), reference_lux, None)
        }
    };
    let bake = match (&own, &shared_case) {
        (Some(b), _) => b,
        (None, Some(s)) => s.bake,
        (None, None) => unreachable!("a bake is made or shared"),
    };
    let glazing = crate::pipeline::glazing_faces(&lit, &bake.mesh);
    let run_settings = AnnualSettings::new(
        Site {
            latitude_deg: w.latitude_deg,
            longitude_deg: w.longitude_deg,
            time_zone_hours: w.time_zone_hours,
        },
        study.north_deg,
        study.ground_reflectance,
        &settings,
        input.spec.daylight_saving,
    );
    let a = annual::simulate(&bake, &glazing, sensors, w, &run_settings);
    if !a.stats.solve_converged {
        warnings.push(Warning::new(
            "annual",
            "the multi-source solve stopped at its sweep limit before the tolerance".to_string(),
        ));
    }
    let metrics: Vec<PointMetrics> = (0..sensors.len())
        .map(|s| annual::point_metrics(a.at(s), a.sun_at(s), &a.hours, t))
        .collect();
    let df: Vec<f64> = bake
        .readings
        .iter()
        .map(|r| 100.0 * r.illuminance_lux / reference_lux)
        .collect();

    let mut offset = 0;
    let mut grid_reports = Vec::new();
    let mut sets: Vec<(&str, &[Sensor], std::ops::Range<usize>, Option<&Grid>)> = Vec::new();
    for g in grids {
        sets.push((
            &g.name,
            &g.sensors,
            offset..offset + g.sensors.len(),
            Some(g),
        ));
        offset += g.sensors.len();
    }
    for (name, s) in point_sets {
        sets.push((name, s, offset..offset + s.len(), None));
        offset += s.len();
    }
    for (name, s, range, grid) in &sets {
        let m = &metrics[range.clone()];
        let summary = annual::grid_metrics(m, &a.hours, t);
        let stem = format!("annual_{}", slug(name));
        let mut entry = json!({
            "name": name,
            "points": s.len(),
            "summary": summary,
            "daylight_factor": super::metrics::stats(&df[range.clone()], "%", &study.metrics.daylight_factor_thresholds_percent),
        });
        if study.outputs.csv {
            let mut csv = String::from("daylight_autonomy_percent,udi_fell_short_percent,udi_supplementary_percent,udi_autonomous_percent,udi_exceeded_percent,direct_sun_hours,exposure_lux_hours,mean_occupied_lux,daylight_factor_percent,x,y,z,dx,dy,dz\n");
            for ((p, sensor), d) in m.iter().zip(s.iter()).zip(&df[range.clone()]) {
                let (x, n) = (sensor.position, sensor.direction);
                csv.push_str(&format!(
                    "{:.2},{:.2},{:.2},{:.2},{:.2},{},{:.0},{:.1},{:.3},{},{},{},{},{},{}\n",
                    p.daylight_autonomy_percent,
                    p.udi_percent[0],
                    p.udi_percent[1],
                    p.udi_percent[2],
                    p.udi_percent[3],
                    p.direct_sun_hours,
                    p.exposure_lux_hours,
                    p.mean_occupied_lux,
                    d,
                    x.x,
                    x.y,
                    x.z,
                    n.x,
                    n.y,
                    n.z
                ));
            }
            out.bytes(format!("{stem}.csv"), csv.as_bytes())?;
        }
        if input.spec.hourly_csv {
            let mut csv = String::from("month,day,hour");
            for k in 0..s.len() {
                csv.push_str(&format!(",sensor_{k}_lux"));
            }
            csv.push('\n');
            for (h, rec) in w.hours.iter().enumerate() {
                csv.push_str(&format!("{},{},{}", rec.month, rec.day, rec.hour));
                for k in range.clone() {
                    csv.push_str(&format!(",{:.1}", a.at(k)[h]));
                }
                csv.push('\n');
            }
            out.bytes(format!("{stem}_hourly.csv"), csv.as_bytes())?;
        }
        if let (true, Some(g)) = (study.outputs.pictures, grid) {
            let values: Vec<f64> = m.iter().map(|p| p.daylight_autonomy_percent).collect();
            let scale = crate::render::image::Scale {
                min: 0.0,
                max: 100.0,
                log: false,
            };
            let title = format!(
                "annual: {} (daylight autonomy {} lx, % of occupied hours)",
                g.name, t.da_lux
            );
            let picture = plan::picture(g, &values, &scale, "DA %", &title, study.north_deg);
            let p = out.path(format!("{stem}.png"));
            picture.write_png(&p)?;
            entry["picture"] = json!(p.display().to_string());
        }
        grid_reports.push(entry);
    }

    // Museum: annual exposure against each category's lux-hour limit.
    let mut museum = Vec::new();
    if let Some(spec) = &study.metrics.museum {
        for limit in spec.limits.iter() {
            let Some(max) = limit.max_lux_hours_per_year else {
                continue;
            };
            let mut over = Vec::new();
            let mut checked = 0;
            let mut worst: f64 = 0.0;
            let mut names = Vec::new();
            for (name, s, range, grid) in &sets {
                let Some(g) = grid else { continue };
                let applies = match &limit.grids {
                    Some(list) => list.iter().any(|x| x == name),
                    None => g.kind == super::grid::GridKind::Vertical,
                };
                if !applies {
                    continue;
                }
                names.push(name.to_string());
                for (sensor, p) in s.iter().zip(&metrics[range.clone()]) {
                    checked += 1;
                    worst = worst.max(p.exposure_lux_hours);
                    if p.exposure_lux_hours > max {
                        over.push(json!({
                            "grid": name,
                            "position_m": sensor.position.to_array(),
                            "exposure_lux_hours": p.exposure_lux_hours,
                            "limit_lux_hours": max,
                            "ratio": p.exposure_lux_hours / max,
                        }));
                    }
                }
            }
            let ratio = |v: &Value| v["ratio"].as_f64().unwrap_or(0.0);
            over.sort_by(|a, b| ratio(b).total_cmp(&ratio(a)));
            museum.push(json!({
                "category": limit.category,
                "limit_lux_hours_per_year": max,
                "grids": names,
                "points_checked": checked,
                "points_over": over.len(),
                "maximum_lux_hours": worst,
                "passes": over.is_empty(),
                "exceedances": over,
            }));
        }
    }
    let r = &bake.report;
    Ok(json!({
        "weather": {
            "file": input.spec.weather,
            "place": w.place,
            "latitude": w.latitude_deg,
            "longitude": w.longitude_deg,
            "time_zone": w.time_zone_hours,
            "records": w.hours.len(),
        },
        "method": "daylight coefficients: 145 Tregenza sky patches, the ground and the sun's bins as sources of one radiosity solve (photometric); Perez all-weather sky per hour (irradiance with the Perez 1990 efficacies); the sun's direct light traced per hour",
        "thresholds": t,
        "daylight_saving": input.spec.daylight_saving,
        "stats": a.stats,
        "grids": grid_reports,
        "museum_exposure": museum,
        "bake": {
            "sky": "CIE overcast (mesh refinement and daylight factors)",
            "shared_with_case": shared_case.as_ref().map(|s| s.case),
            "elements": r.counts.elements,
            "links": r.counts.links,
            "total_seconds": r.total_seconds,
            "rays": r.rays_total,
            "peak_memory_bytes": r.peak_memory_bytes,
        },
    }))
}
