//! Annual climate-based daylight by daylight coefficients (Tregenza and Waters 1983) on the
//! radiosity solution.
//!
//! The light at a sensor is linear in the luminance of the sky, the ground and the sun. The sky
//! is cut into Tregenza's 145 patches, the ground (a Lambertian plane below the horizon) is one
//! more, and the sun's positions over the year are grouped into bins by the patch they fall in.
//! Each of these sources gets one right-hand side of the radiosity system (its direct light on
//! every element, from the same unbiased sky samples as a point-in-time bake, binned by the
//! patch each sample looks into), all solved together, and each sensor gathers its coefficient
//! per source: lux per cd/m2 of patch luminance, or per lux of direct normal illuminance. An
//! hour of the weather file is then a dot product: `E = sum_p C_p L_p + E_n (S_direct + S_bin)`.
//!
//! The sun's direct light at sensors is traced per hour at its true position (disk, shadows,
//! glazing); only its inter-reflected part uses the bin's mean direction. The mesh is the one
//! refined under the CIE overcast sky. Inter-reflection is solved per colour channel, as in a
//! bake: daylight is white, but a coloured room's bounces are not (solving with the photometric
//! reflectance alone read 3.5% low in a room with warm walls, `tests/annual.rs`).

use crate::daylight::sky::{PerezSky, Radiometry, Sky, SkyModel};
use crate::daylight::sun::{self, Atmosphere, LocalTime, Site};
use crate::daylight::weather::Weather;
use crate::math::{luminance, DVec3, Rgb};
use crate::pipeline::Bake;
use crate::radiosity::direct::{DirectLight, DirectSettings};
use crate::radiosity::sensors::Sensor;
use crate::radiosity::solve::block;
use crate::scene::light::Light;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// Patches per altitude band of 12 degrees (Tregenza 1987), the last the polar cap above 84.
const BAND_COUNTS: [usize; 8] = [30, 30, 24, 24, 18, 12, 6, 1];
/// Sky patches; index `GROUND` is the ground.
pub const SKY_PATCHES: usize = 145;
pub const GROUND: usize = 145;
pub const PATCHES: usize = 146;

/// One sky patch, in the model frame (+Y up, azimuth from -Z toward +X).
#[derive(Debug, Clone, Copy)]
pub struct Patch {
    pub centre: DVec3,
    /// `int cos Z d omega` over the patch, sr: its share of horizontal illuminance per cd/m2.
    pub cos_weight: f64,
}

fn band_of(altitude: f64) -> usize {
    ((altitude.to_degrees() / 12.0).floor().max(0.0) as usize).min(7)
}

/// Tregenza's 145 patches.
pub fn patches() -> Vec<Patch> {
    let mut out = Vec::with_capacity(SKY_PATCHES);
    for (b, &count) in BAND_COUNTS.iter().enumerate() {
        let lo = (12.0 * b as f64).to_radians();
        let hi = if b == 7 {
            PI / 2.0
        } else {
            (12.0 * (b + 1) as f64).to_radians()
        };
        let width = 2.0 * PI / count as f64;
        let centre_alt = if b == 7 { PI / 2.0 } else { 0.5 * (lo + hi) };
        for k in 0..count {
            let az = (k as f64 + 0.5) * width;
            out.push(Patch {
                centre: DVec3::new(
                    az.sin() * centre_alt.cos(),
                    centre_alt.sin(),
                    -az.cos() * centre_alt.cos(),
                ),
                cos_weight: width * (hi.sin().powi(2) - lo.sin().powi(2)) / 2.0,
            });
        }
    }
    out
}

/// The patch a unit direction looks into (model frame): `GROUND` below the horizon.
pub fn patch_of(d: DVec3) -> usize {
    if d.y <= 0.0 {
        return GROUND;
    }
    let band = band_of(d.y.clamp(0.0, 1.0).asin());
    let start: usize = BAND_COUNTS[..band].iter().sum();
    let count = BAND_COUNTS[band];
    let az = d.x.atan2(-d.z).rem_euclid(2.0 * PI);
    start + ((az / (2.0 * PI) * count as f64) as usize).min(count - 1)
}

/// One record of the weather file as simulated.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct HourState {
    /// Sun above the horizon and diffuse light: the hour has daylight.
    pub daylit: bool,
    pub sun_altitude_deg: f64,
    /// Diffuse horizontal and direct normal illuminance (Perez et al. 1990 efficacies), lux.
    pub diffuse_horizontal_lux: f64,
    pub direct_normal_lux: f64,
    /// Local standard time at the middle of the hour, hours after midnight.
    pub mid_hours: f64,
    /// Local clock time then (standard time plus daylight saving): what occupancy counts.
    pub clock_hours: f64,
}

/// Daylight-saving rules for occupied hours given in clock time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum DaylightSaving {
    /// Clock time is standard time all year.
    #[default]
    None,
    /// European Union: from the last Sunday of March to the last Sunday of October, changing
    /// at 01:00 UTC (Directive 2000/84/EC).
    Eu,
    /// United States (since 2007): from the second Sunday of March, 02:00, to the first
    /// Sunday of November, 02:00 daylight time.
    Us,
}

/// Day of the week of a date, 0 for Sunday.
fn weekday(year: i32, month: u32, day: u32) -> u32 {
    ((sun::julian_day(year, month, day, 0.0) + 1.5).floor() as i64).rem_euclid(7) as u32
}

/// Day of the month of the `n`-th (1-based) Sunday of a month, or its last with `n = 0`.
fn sunday(year: i32, month: u32, n: u32) -> u32 {
    if n == 0 {
        let days = [31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31][month as usize - 1];
        let last =
            days + (month == 2 && year % 4 == 0 && (year % 100 != 0 || year % 400 == 0)) as u32;
        last - weekday(year, month, last)
    } else {
        1 + (7 - weekday(year, month, 1)) % 7 + 7 * (n - 1)
    }
}

impl DaylightSaving {
    /// Hours the clock is ahead of standard time at standard time `hours` on a date, at a
    /// site `time_zone_hours` ahead of UTC.
    pub fn offset(self, year: i32, month: u32, day: u32, hours: f64, time_zone_hours: f64) -> f64 {
        // Moments as (day of year, standard hours), compared as day + hours / 24.
        let at = |m: u32, d: u32, h: f64| sun::day_of_year(year, m, d) as f64 + h / 24.0;
        let now = at(month, day, hours);
        let (start, end) = match self {
            DaylightSaving::None => return 0.0,
            DaylightSaving::Eu => (
                at(3, sunday(year, 3, 0), 1.0 + time_zone_hours),
                at(10, sunday(year, 10, 0), 1.0 + time_zone_hours),
            ),
            DaylightSaving::Us => (
                at(3, sunday(year, 3, 2), 2.0),
                at(11, sunday(year, 11, 1), 1.0),
            ),
        };
        if (start..end).contains(&now) {
            1.0
        } else {
            0.0
        }
    }
}

/// What the annual simulation computed and what it cost.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AnnualStats {
    pub records: usize,
    pub daylit_hours: usize,
    /// Hours with diffuse light in the file while the sun is below the horizon (twilight):
    /// counted as dark.
    pub twilight_hours_counted_dark: usize,
    /// Sun bins (Tregenza patches the sun passes through with direct light).
    pub sun_bins: usize,
    /// Sources that reach no element (patches hidden behind walls): skipped in the solve.
    pub sources_skipped: usize,
    pub sources_solved: usize,
    pub solve_sweeps_max: u64,
    pub solve_converged: bool,
    pub rays: u64,
    pub seconds_element_coefficients: f64,
    pub seconds_solve: f64,
    pub seconds_sensor_coefficients: f64,
    pub seconds_hours: f64,
    /// Peak resident memory of the process at the end of the run, bytes.
    pub peak_memory_bytes: u64,
}

/// Hourly illuminance at every sensor over the weather file.
pub struct Annual {
    pub hours: Vec<HourState>,
    /// Total illuminance, lux, sensor-major: `[sensor * records + hour]`.
    pub illuminance: Vec<f32>,
    /// The sun's direct part alone (no sky, no reflections), lux, same layout.
    pub direct_sun: Vec<f32>,
    pub stats: AnnualStats,
}

impl Annual {
    pub fn records(&self) -> usize {
        self.hours.len()
    }

    /// Sensor `s`'s hourly illuminance, lux.
    pub fn at(&self, s: usize) -> &[f32] {
        let n = self.records();
        &self.illuminance[s * n..(s + 1) * n]
    }

    pub fn sun_at(&self, s: usize) -> &[f32] {
        let n = self.records();
        &self.direct_sun[s * n..(s + 1) * n]
    }
}

/// How the annual run treats the site.
#[derive(Debug, Clone, Copy)]
pub struct AnnualSettings {
    pub site: Site,
    /// True north, degrees from model -Z toward +X.
    pub north_deg: f64,
    pub ground_reflectance: f64,
    /// Direct light settings of the bake (rays per point).
    pub direct: DirectSettings,
    /// Hemisphere rays per sensor for reflected light.
    pub sensor_rays: u32,
    pub sensor_emitter_rays: u32,
    /// Relative change per sweep at which the multi-source solve stops.
    pub tolerance: f64,
    /// Clock-time rules for occupancy (the calendar year of the file's first record).
    pub daylight_saving: DaylightSaving,
}

impl AnnualSettings {
    /// The run for `site` with the rays and tolerance of the bake it builds on.
    pub fn new(
        site: Site,
        north_deg: f64,
        ground_reflectance: f64,
        bake: &crate::pipeline::BakeSettings,
        daylight_saving: DaylightSaving,
    ) -> AnnualSettings {
        AnnualSettings {
            site,
            north_deg,
            ground_reflectance,
            direct: bake.direct,
            sensor_rays: bake.sensor_rays,
            sensor_emitter_rays: bake.sensor_emitter_rays,
            tolerance: bake.solve.tolerance,
            daylight_saving,
        }
    }
}

/// The sun, its sky and its ground for one record, or `None` for a dark hour.
struct HourSky {
    state: HourState,
    /// Toward the sun, model frame.
    to_sun: DVec3,
    patch_luminance: [f64; PATCHES],
}

fn hour_sky(
    h: &crate::daylight::weather::Hour,
    settings: &AnnualSettings,
    patches: &[Patch],
    calendar_year: i32,
) -> (HourState, Option<HourSky>) {
    // Weather files of "typical years" mix years month by month; the sun's place is the same
    // to a small fraction of a degree in any year of the span sun.rs covers.
    let year = if (1900..=2100).contains(&h.year) {
        h.year
    } else {
        2001
    };
    let time = LocalTime {
        year,
        month: h.month,
        day: h.day,
        hours: h.mid_hours(),
    };
    let p = sun::position(&settings.site, &time, &Atmosphere::default());
    let mut state = HourState {
        sun_altitude_deg: p.altitude_deg,
        mid_hours: h.mid_hours(),
        clock_hours: h.mid_hours()
            + settings.daylight_saving.offset(
                calendar_year,
                h.month,
                h.day,
                h.mid_hours(),
                settings.site.time_zone_hours,
            ),
        ..Default::default()
    };
    if p.altitude_deg <= 0.0 || h.diffuse_horizontal <= 0.0 {
        return (state, None);
    }
    let Ok(perez) = PerezSky::new(
        h.direct_normal,
        h.diffuse_horizontal,
        Radiometry::Irradiance,
        90.0 - p.altitude_deg,
        sun::day_of_year(year, h.month, h.day),
        h.dew_point_c,
    ) else {
        return (state, None);
    };
    let shape = Sky::shape(SkyModel::Perez {
        epsilon: perez.epsilon,
        delta: perez.delta,
        sun_altitude_deg: p.altitude_deg,
        sun_azimuth_deg: p.azimuth_deg + settings.north_deg,
    });
    // Normalised on the patches themselves, so that the discretised sky gives exactly the
    // diffuse horizontal illuminance of the record.
    let mut patch_luminance = [0.0; PATCHES];
    let mut norm = 0.0;
    for (k, patch) in patches.iter().enumerate() {
        patch_luminance[k] = shape.relative(patch.centre);
        norm += patch_luminance[k] * patch.cos_weight;
    }
    if norm <= 0.0 {
        return (state, None);
    }
    for l in &mut patch_luminance[..SKY_PATCHES] {
        *l *= perez.diffuse_horizontal_lux / norm;
    }
    let to_sun = sun::model_direction(p.altitude_deg, p.azimuth_deg, settings.north_deg);
    patch_luminance[GROUND] = settings.ground_reflectance
        * (perez.diffuse_horizontal_lux + perez.direct_normal_lux * to_sun.y.max(0.0))
        / PI;
    state.daylit = true;
    state.diffuse_horizontal_lux = perez.diffuse_horizontal_lux;
    state.direct_normal_lux = perez.direct_normal_lux;
    (
        state,
        Some(HourSky {
            state,
            to_sun,
            patch_luminance,
        }),
    )
}

fn sun_light(to_sun: DVec3) -> Light {
    Light::Directional {
        direction: -to_sun,
        illuminance_lux: Rgb::ONE,
        angular_radius: sun::SUN_ANGULAR_RADIUS_DEG.to_radians(),
    }
}

/// Daylight coefficients at sensors, with what computing them cost.
pub struct Coefficients {
    /// Per sensor: `PATCHES` values, lux per cd/m2 of each sky patch and of the ground (direct
    /// and inter-reflected), then one per sun bin, inter-reflected lux per lux of direct normal
    /// sun from that bin (the sun's direct light is traced hour by hour, not kept here).
    pub per_sensor: Vec<Vec<f64>>,
    pub sources_solved: usize,
    pub sources_skipped: usize,
    pub sweeps_max: u64,
    pub converged: bool,
    pub rays: u64,
    pub seconds_elements: f64,
    pub seconds_solve: f64,
    pub seconds_sensors: f64,
}

/// The daylight coefficients of `sensors` on the mesh, form factors and visibility of `bake`,
/// for the sky patches, the ground and suns from `sun_bins` (unit directions toward the sun,
/// model frame).
pub fn coefficients(
    bake: &Bake,
    glazing_face: &[bool],
    sensors: &[Sensor],
    sun_bins: &[DVec3],
    settings: &AnnualSettings,
) -> Coefficients {
    let mesh = &bake.mesh;
    let vis = &bake.visibility;
    let columns = PATCHES + sun_bins.len();
    let mut rays = 0u64;
    let t0 = Instant::now();
    // Direct light of every source on every element (per unit patch luminance, per lux of
    // direct normal sun), at the element's centroid: it feeds only the inter-reflected part,
    // a smoothing integral.
    let n = mesh.elements.len();
    let suns: Vec<DirectLight> = sun_bins
        .iter()
        .map(|&d| DirectLight::lights_only(&[sun_light(d)], settings.direct))
        .collect();
    let per_element: Vec<(Vec<f32>, u64)> = (0..n)
        .into_par_iter()
        .map(|i| {
            let e = &mesh.elements[i];
            let mut row = vec![0.0f32; columns];
            if glazing_face[e.face as usize] {
                // Panes keep no outside light (see pipeline::evaluate_direct).
                return (row, 0);
            }
            let key = 0xA11_0000_0000 ^ i as u64;
            let mut sky = [0.0f64; PATCHES];
            let mut r = bake
                .direct
                .sky_coefficients(vis, e.centroid, e.normal, key, &patch_of, &mut sky);
            for (k, v) in sky.iter().enumerate() {
                row[k] = *v as f32;
            }
            for (b, sun) in suns.iter().enumerate() {
                if sun_bins[b].dot(e.normal) <= 0.0 {
                    continue;
                }
                let (sample, rr) = sun.sample(vis, e.centroid, e.normal, key ^ (b as u64) << 48);
                r += rr;
                row[PATCHES + b] = sample.beam.x as f32;
            }
            (row, r)
        })
        .collect();
    let seconds_elements = t0.elapsed().as_secs_f64();

    // Solve the sources that reach any element, per colour channel (daylight is white, the
    // room need not be: every channel bounces with its own reflectance), in parallel blocks
    // of (source, channel) columns.
    let t1 = Instant::now();
    let live: Vec<usize> = (0..columns)
        .filter(|&k| per_element.iter().any(|(row, _)| row[k] != 0.0))
        .collect();
    rays += per_element.iter().map(|(_, r)| r).sum::<u64>();
    let rho: Vec<[f32; 3]> = mesh
        .elements
        .iter()
        .map(|e| e.reflectance.to_array().map(|r| r as f32))
        .collect();
    let channels: Vec<(usize, usize)> = live
        .iter()
        .flat_map(|&k| (0..3).map(move |ch| (k, ch)))
        .collect();
    const BLOCK: usize = 8;
    let blocks: Vec<(Vec<(usize, usize)>, Vec<f32>, u64, bool)> = channels
        .par_chunks(BLOCK)
        .map(|cols| {
            let c = cols.len();
            let mut rhs = vec![0.0f32; n * c];
            for (i, (row, _)) in per_element.iter().enumerate() {
                for (m, &(k, ch)) in cols.iter().enumerate() {
                    rhs[i * c + m] = rho[i][ch] / PI as f32 * row[k];
                }
            }
            let chan: Vec<usize> = cols.iter().map(|&(_, ch)| ch).collect();
            let solved = block::solve(
                &bake.form_factors.matrix,
                &rho,
                &chan,
                &rhs,
                settings.tolerance,
            );
            (cols.to_vec(), solved.x, solved.sweeps, solved.converged)
        })
        .collect();
    drop(per_element);
    // Element reflected luminance per source and channel, row-major: `[i][3 k + channel]`.
    let width = 3 * columns;
    let mut radiance = vec![0.0f32; n * width];
    let (mut sweeps_max, mut converged) = (0u64, true);
    for (cols, x, sweeps, ok) in &blocks {
        sweeps_max = sweeps_max.max(*sweeps);
        converged &= ok;
        let c = cols.len();
        for i in 0..n {
            for (m, &(k, ch)) in cols.iter().enumerate() {
                radiance[i * width + 3 * k + ch] = x[i * c + m];
            }
        }
    }
    drop(blocks);
    let seconds_solve = t1.elapsed().as_secs_f64();

    // Sensor coefficients: direct sky (binned samples, with the sensors' larger ray budget)
    // plus what the hemisphere gathers from the elements, per source.
    let t2 = Instant::now();
    let sensor_direct = bake.direct.with_emitter_rays(settings.sensor_emitter_rays);
    let coefficients: Vec<(Vec<f64>, u64)> = sensors
        .par_iter()
        .enumerate()
        .map(|(s, sensor)| {
            let key = 0x5E45_0000_0000_0000 ^ s as u64;
            let mut rgb = vec![0.0f64; width];
            let mut sky = [0.0f64; PATCHES];
            let mut r = sensor_direct.sky_coefficients(
                vis,
                sensor.position,
                sensor.direction,
                key,
                &patch_of,
                &mut sky,
            );
            let count = settings.sensor_rays.max(1);
            r += crate::radiosity::sensors::elements_seen(
                sensor,
                mesh,
                vis,
                count,
                0xA11 ^ key,
                |j| {
                    for (v, x) in rgb.iter_mut().zip(&radiance[j * width..(j + 1) * width]) {
                        *v += *x as f64;
                    }
                },
            );
            // Photometric value of each source's reflected light, plus its direct sky.
            let mut c: Vec<f64> = rgb
                .chunks(3)
                .map(|v| luminance(Rgb::new(v[0], v[1], v[2])) * PI / count as f64)
                .collect();
            for (v, s) in c.iter_mut().zip(sky) {
                *v += s;
            }
            (c, r)
        })
        .collect();
    drop(radiance);
    rays += coefficients.iter().map(|(_, r)| r).sum::<u64>();
    let seconds_sensors = t2.elapsed().as_secs_f64();
    Coefficients {
        per_sensor: coefficients.into_iter().map(|(c, _)| c).collect(),
        sources_solved: live.len(),
        sources_skipped: columns - live.len(),
        sweeps_max,
        converged,
        rays,
        seconds_elements,
        seconds_solve,
        seconds_sensors,
    }
}

/// Simulate every record of `weather` at `sensors`, on the mesh, form factors and visibility
/// of `bake` (a daylight bake of the scene without its lamps).
pub fn simulate(
    bake: &Bake,
    glazing_face: &[bool],
    sensors: &[Sensor],
    weather: &Weather,
    settings: &AnnualSettings,
) -> Annual {
    let vis = &bake.visibility;
    let patches = patches();
    let mut rays = 0u64;

    // The sky of every record, and the sun's bins.
    // Typical-year files mix years month by month: one calendar serves the whole file.
    let calendar_year = weather
        .hours
        .first()
        .map(|h| h.year)
        .filter(|y| (1900..=2100).contains(y))
        .unwrap_or(2001);
    let skies: Vec<(HourState, Option<HourSky>)> = weather
        .hours
        .par_iter()
        .map(|h| hour_sky(h, settings, &patches, calendar_year))
        .collect();
    let twilight = weather
        .hours
        .iter()
        .zip(&skies)
        .filter(|(h, (s, _))| !s.daylit && h.diffuse_horizontal > 0.0)
        .count();
    // Bin of each Tregenza patch the sun shines from, with the mean direction of its hours.
    let mut bin_of_patch = vec![usize::MAX; PATCHES];
    let mut bin_dirs: Vec<DVec3> = Vec::new();
    for (_, sky) in &skies {
        if let Some(sky) = sky {
            if sky.state.direct_normal_lux > 0.0 {
                let p = patch_of(sky.to_sun);
                if bin_of_patch[p] == usize::MAX {
                    bin_of_patch[p] = bin_dirs.len();
                    bin_dirs.push(DVec3::ZERO);
                }
                bin_dirs[bin_of_patch[p]] += sky.to_sun;
            }
        }
    }
    for d in &mut bin_dirs {
        *d = d.normalize();
    }

    let c = coefficients(bake, glazing_face, sensors, &bin_dirs, settings);
    rays += c.rays;

    // Every hour: the dot products, and the sun's direct light traced at its true place with
    // the bake's rays per point (the disk is 0.53 degrees across: only sensors in a penumbra
    // see a fraction, and over a year of hours its noise averages out).
    let t3 = Instant::now();
    let records = weather.hours.len();
    let hourly: Vec<(Vec<(f32, f32)>, u64)> = skies
        .par_iter()
        .enumerate()
        .map(|(h, (_, sky))| {
            let Some(sky) = sky else {
                return (vec![(0.0, 0.0); sensors.len()], 0);
            };
            let e_n = sky.state.direct_normal_lux;
            let sun = (e_n > 0.0)
                .then(|| DirectLight::lights_only(&[sun_light(sky.to_sun)], settings.direct));
            let bin = bin_of_patch[patch_of(sky.to_sun)];
            let mut r = 0u64;
            let values = sensors
                .iter()
                .zip(&c.per_sensor)
                .enumerate()
                .map(|(s, (sensor, c))| {
                    let mut e: f64 = c[..PATCHES]
                        .iter()
                        .zip(&sky.patch_luminance)
                        .map(|(a, b)| a * b)
                        .sum();
                    let mut direct_sun = 0.0;
                    if let Some(sun) = &sun {
                        if bin != usize::MAX {
                            e += e_n * c[PATCHES + bin];
                        }
                        let key = ((h as u64) << 32) ^ s as u64 ^ 0x50_0000_0000_0000;
                        let (sample, rr) = sun.sample(vis, sensor.position, sensor.direction, key);
                        r += rr;
                        direct_sun = e_n * sample.beam.x;
                    }
                    ((e + direct_sun) as f32, direct_sun as f32)
                })
                .collect();
            (values, r)
        })
        .collect();
    let mut illuminance = vec![0.0f32; sensors.len() * records];
    let mut direct_sun = vec![0.0f32; sensors.len() * records];
    for (h, (values, r)) in hourly.iter().enumerate() {
        rays += r;
        for (s, (e, d)) in values.iter().enumerate() {
            illuminance[s * records + h] = *e;
            direct_sun[s * records + h] = *d;
        }
    }
    let hours: Vec<HourState> = skies.iter().map(|(s, _)| *s).collect();
    let stats = AnnualStats {
        records,
        daylit_hours: hours.iter().filter(|h| h.daylit).count(),
        twilight_hours_counted_dark: twilight,
        sun_bins: bin_dirs.len(),
        sources_skipped: c.sources_skipped,
        sources_solved: c.sources_solved,
        solve_sweeps_max: c.sweeps_max,
        solve_converged: c.converged,
        rays,
        seconds_element_coefficients: c.seconds_elements,
        seconds_solve: c.seconds_solve,
        seconds_sensor_coefficients: c.seconds_sensors,
        seconds_hours: t3.elapsed().as_secs_f64(),
        peak_memory_bytes: crate::pipeline::report::peak_memory_bytes(),
    };
    Annual {
        hours,
        illuminance,
        direct_sun,
        stats,
    }
}

/// Which hours count as occupied: those whose middle falls in `[from, to)` local clock time
/// (IES LM-83: 8 to 18; standard time unless daylight saving is set), every day of the file.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct Thresholds {
    pub occupied_from_hours: f64,
    pub occupied_to_hours: f64,
    /// Daylight autonomy threshold (LM-83: 300 lux) and the share of occupied hours a point
    /// must reach it for spatial daylight autonomy (0.5).
    pub da_lux: f64,
    pub sda_share: f64,
    /// Annual sunlight exposure: direct sun above `ase_lux` (1000) for more than `ase_hours`
    /// (250) occupied hours.
    pub ase_lux: f64,
    pub ase_hours: f64,
    /// Useful daylight illuminance bands (Mardaljevic et al. 2012): fell short below the
    /// first, supplementary to the second, autonomous to the third, exceeded above.
    pub udi_lux: [f64; 3],
    /// Museum exposure counts every hour of the file (false: occupied hours only).
    pub exposure_all_hours: bool,
}

impl Default for Thresholds {
    fn default() -> Thresholds {
        Thresholds {
            occupied_from_hours: 8.0,
            occupied_to_hours: 18.0,
            da_lux: 300.0,
            sda_share: 0.5,
            ase_lux: 1000.0,
            ase_hours: 250.0,
            udi_lux: [100.0, 300.0, 3000.0],
            exposure_all_hours: true,
        }
    }
}

impl Thresholds {
    pub fn occupied(&self, h: &HourState) -> bool {
        (self.occupied_from_hours..self.occupied_to_hours).contains(&h.clock_hours)
    }
}

/// Annual metrics at one point.
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct PointMetrics {
    /// Daylight autonomy: percent of occupied hours at or above `da_lux`.
    pub daylight_autonomy_percent: f64,
    /// Percent of occupied hours in each UDI band: fell short, supplementary, autonomous,
    /// exceeded.
    pub udi_percent: [f64; 4],
    /// Occupied hours with direct sun above `ase_lux`.
    pub direct_sun_hours: f64,
    /// Annual exposure, lux hours (every hour of the file, or occupied ones).
    pub exposure_lux_hours: f64,
    pub mean_occupied_lux: f64,
}

/// The metrics of one point's hourly values (`sun`: the direct sun part alone).
pub fn point_metrics(
    values: &[f32],
    sun: &[f32],
    hours: &[HourState],
    t: &Thresholds,
) -> PointMetrics {
    let mut m = PointMetrics::default();
    let mut occupied = 0usize;
    for ((&e, &s), h) in values.iter().zip(sun).zip(hours) {
        let (e, s) = (e as f64, s as f64);
        let occ = t.occupied(h);
        if t.exposure_all_hours || occ {
            // Records are hourly: lux times one hour.
            m.exposure_lux_hours += e;
        }
        if !occ {
            continue;
        }
        occupied += 1;
        m.mean_occupied_lux += e;
        if e >= t.da_lux {
            m.daylight_autonomy_percent += 1.0;
        }
        let band = t.udi_lux.iter().filter(|&&b| e >= b).count();
        m.udi_percent[band] += 1.0;
        if s > t.ase_lux {
            m.direct_sun_hours += 1.0;
        }
    }
    if occupied > 0 {
        let k = 100.0 / occupied as f64;
        m.daylight_autonomy_percent *= k;
        m.udi_percent.iter_mut().for_each(|u| *u *= k);
        m.mean_occupied_lux /= occupied as f64;
    }
    m
}

/// A grid's annual summary: spatial daylight autonomy and annual sunlight exposure (IES LM-83),
/// mean UDI shares and the exposure range.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct GridMetrics {
    /// Percent of points whose daylight autonomy reaches `sda_share` of occupied hours.
    pub sda_percent: f64,
    /// Percent of points with direct sun above `ase_lux` for more than `ase_hours`.
    pub ase_percent: f64,
    pub mean_daylight_autonomy_percent: f64,
    pub mean_udi_percent: [f64; 4],
    pub max_exposure_lux_hours: f64,
    pub mean_exposure_lux_hours: f64,
    pub occupied_hours: usize,
}

pub fn grid_metrics(points: &[PointMetrics], hours: &[HourState], t: &Thresholds) -> GridMetrics {
    let n = points.len().max(1) as f64;
    let mut g = GridMetrics {
        occupied_hours: hours.iter().filter(|h| t.occupied(h)).count(),
        ..Default::default()
    };
    let share = |f: &dyn Fn(&PointMetrics) -> bool| {
        100.0 * points.iter().filter(|p| f(p)).count() as f64 / n
    };
    g.sda_percent = share(&|p| p.daylight_autonomy_percent >= 100.0 * t.sda_share);
    g.ase_percent = share(&|p| p.direct_sun_hours > t.ase_hours);
    for p in points {
        g.mean_daylight_autonomy_percent += p.daylight_autonomy_percent / n;
        for k in 0..4 {
            g.mean_udi_percent[k] += p.udi_percent[k] / n;
        }
        g.max_exposure_lux_hours = g.max_exposure_lux_hours.max(p.exposure_lux_hours);
        g.mean_exposure_lux_hours += p.exposure_lux_hours / n;
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tregenza_patches_tile_the_dome() {
        let p = patches();
        assert_eq!(p.len(), SKY_PATCHES);
        // The cosine weights sum to pi (a uniform sky of 1 cd/m2 gives pi lux).
        let sum: f64 = p.iter().map(|q| q.cos_weight).sum();
        assert!((sum - PI).abs() < 1e-12, "{sum}");
        // Every centre falls in its own patch, and directions go where they belong.
        for (k, q) in p.iter().enumerate() {
            assert_eq!(patch_of(q.centre), k);
        }
        assert_eq!(patch_of(DVec3::new(0.0, -0.3, 1.0).normalize()), GROUND);
        assert_eq!(patch_of(DVec3::Y), 144);
        assert_eq!(patch_of(DVec3::new(0.0, 0.01, -1.0).normalize()), 0);
    }

    #[test]
    fn point_metrics_count_occupied_hours() {
        let t = Thresholds::default();
        // Ten days of 24 hours: 10 occupied hours a day (mid 8.5 .. 17.5).
        let hours: Vec<HourState> = (0..240)
            .map(|k| HourState {
                mid_hours: (k % 24) as f64 + 0.5,
                clock_hours: (k % 24) as f64 + 0.5,
                daylit: true,
                ..Default::default()
            })
            .collect();
        // 50 lux in the morning (mid < 12), 500 in the afternoon, with direct sun of 2000 lux in
        // the last two occupied hours (and so 4000 lux in total then).
        let values: Vec<f32> = hours
            .iter()
            .map(|h| match h.mid_hours {
                m if m > 15.0 && m < 18.0 => 4000.0,
                m if m < 12.0 => 50.0,
                _ => 500.0,
            })
            .collect();
        let sun: Vec<f32> = hours
            .iter()
            .map(|h| {
                if h.mid_hours > 15.0 && h.mid_hours < 18.0 {
                    2000.0
                } else {
                    0.0
                }
            })
            .collect();
        let m = point_metrics(&values, &sun, &hours, &t);
        // Occupied mids 8.5..17.5: 4 at 50 (8.5-11.5), 3 at 500 (12.5-14.5), 3 at 4000.
        assert!((m.daylight_autonomy_percent - 60.0).abs() < 1e-9);
        assert_eq!(m.udi_percent, [40.0, 0.0, 30.0, 30.0]);
        assert_eq!(m.direct_sun_hours, 30.0);
        let daily: f64 = values[..24].iter().map(|&v| v as f64).sum();
        assert!((m.exposure_lux_hours - 10.0 * daily).abs() < 1e-6);
        let g = grid_metrics(&[m, PointMetrics::default()], &hours, &t);
        assert_eq!(g.occupied_hours, 100);
        assert!((g.sda_percent - 50.0).abs() < 1e-9);
        assert!(
            (g.ase_percent - 0.0).abs() < 1e-9,
            "30 sun hours is not over 250"
        );
    }

    #[test]
    fn daylight_saving_calendars() {
        // 2001: EU from 25 March to 28 October, US from 11 March to 4 November (weekdays from
        // the calendar: 1 January 2001 was a Monday).
        assert_eq!(weekday(2001, 1, 1), 1);
        assert_eq!((sunday(2001, 3, 0), sunday(2001, 10, 0)), (25, 28));
        assert_eq!((sunday(2001, 3, 2), sunday(2001, 11, 1)), (11, 4));
        assert_eq!((sunday(2024, 3, 0), sunday(2024, 10, 0)), (31, 27));
        let eu = |m, d, h| DaylightSaving::Eu.offset(2001, m, d, h, 1.0);
        // The change is at 01:00 UTC: 02:00 standard time in UTC+1.
        assert_eq!((eu(3, 25, 1.5), eu(3, 25, 2.5)), (0.0, 1.0));
        assert_eq!((eu(7, 1, 12.0), eu(12, 1, 12.0)), (1.0, 0.0));
        assert_eq!((eu(10, 28, 1.5), eu(10, 28, 2.5)), (1.0, 0.0));
        let us = |m, d, h| DaylightSaving::Us.offset(2001, m, d, h, -5.0);
        assert_eq!((us(3, 11, 1.5), us(3, 11, 2.5)), (0.0, 1.0));
        assert_eq!((us(11, 4, 0.5), us(11, 4, 1.5)), (1.0, 0.0));
        assert_eq!(DaylightSaving::None.offset(2001, 7, 1, 12.0, 1.0), 0.0);
    }
}
