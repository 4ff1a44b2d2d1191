//! Daylight coefficients (Tregenza and Waters 1983): the illuminance at each sensor per unit
//! luminance of each sky patch and of the ground, and per lux of direct normal sun from each
//! sun bin, through the radiosity solution.

use super::hours::sun_light;
use super::tregenza::{patch_of, PATCHES};
use super::AnnualSettings;
use crate::cluster;
use crate::math::{luminance, DVec3, Rgb};
use crate::pipeline::Bake;
use crate::radiosity::direct::DirectLight;
use crate::radiosity::sensors::{self, Sensor};
use crate::radiosity::solve::block;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// Daylight coefficients at sensors, with what computing them cost.
pub struct Coefficients {
    /// Per sensor: `PATCHES` values, lux per cd/m2 of each sky patch and of the ground (direct
    /// and inter-reflected), then one per sun bin, inter-reflected lux per lux of direct normal
    /// sun from that bin (the sun's direct light is traced hour by hour, not kept here).
    pub per_sensor: Vec<Vec<f64>>,
    /// Sources solved.
    pub sources_solved: usize,
    /// Sources that reach no element, skipped.
    pub sources_skipped: usize,
    /// The most sweeps a block took.
    pub sweeps_max: u64,
    /// Every block reached its tolerance.
    pub converged: bool,
    /// Rays cast.
    pub rays: u64,
    /// Seconds for the element sources.
    pub seconds_elements: f64,
    /// Seconds for the solve.
    pub seconds_solve: f64,
    /// Seconds for the sensors' coefficients.
    pub seconds_sensors: f64,
    /// Per element, row-major `[i * columns + k]`: the inter-reflected illuminance each source
    /// gives it (`pi sum_j F_ij L_j`, photometric), for the vertices of the surfaces
    /// (`annual::surfaces`); empty unless asked for.
    pub element_indirect: Vec<f32>,
    /// Seconds for the elements' inter-reflected light per source.
    pub seconds_element_indirect: f64,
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
    coefficients_kept(bake, glazing_face, sensors, sun_bins, settings, false)
}

/// `coefficients`, keeping each element's inter-reflected illuminance per source when
/// `keep_elements` (`Coefficients::element_indirect`).
pub(super) fn coefficients_kept(
    bake: &Bake,
    glazing_face: &[bool],
    sensors: &[Sensor],
    sun_bins: &[DVec3],
    settings: &AnnualSettings,
    keep_elements: bool,
) -> Coefficients {
    let columns = PATCHES + sun_bins.len();
    let t0 = Instant::now();
    let (per_element, element_rays) = element_sources(bake, glazing_face, sun_bins, settings);
    let seconds_elements = t0.elapsed().as_secs_f64();
    let t1 = Instant::now();
    let solved = solve_sources(bake, per_element, columns, settings.tolerance);
    let seconds_solve = t1.elapsed().as_secs_f64();
    let t2 = Instant::now();
    let (per_sensor, sensor_rays) =
        sensor_coefficients(bake, sensors, &solved.radiance, 3 * columns, settings);
    let seconds_sensors = t2.elapsed().as_secs_f64();
    let t3 = Instant::now();
    let element_indirect = if keep_elements {
        indirect_per_source(bake, &solved.radiance, columns)
    } else {
        Vec::new()
    };
    Coefficients {
        element_indirect,
        seconds_element_indirect: t3.elapsed().as_secs_f64(),
        per_sensor,
        sources_solved: solved.live,
        sources_skipped: columns - solved.live,
        sweeps_max: solved.sweeps_max,
        converged: solved.converged,
        rays: element_rays + sensor_rays,
        seconds_elements,
        seconds_solve,
        seconds_sensors,
    }
}

/// Direct light of every source on every element (per unit patch luminance, per lux of direct
/// normal sun), at the element's centroid: it feeds only the inter-reflected part, a smoothing
/// integral. One row of `PATCHES + sun bins` a element, and the rays cast.
fn element_sources(
    bake: &Bake,
    glazing_face: &[bool],
    sun_bins: &[DVec3],
    settings: &AnnualSettings,
) -> (Vec<f32>, u64) {
    let (mesh, vis) = (&bake.mesh, &bake.visibility);
    let columns = PATCHES + sun_bins.len();
    let suns: Vec<DirectLight> = sun_bins
        .iter()
        .map(|&d| DirectLight::lights_only(&[sun_light(d)], settings.direct))
        .collect();
    // Each element's row on its own, keyed by the element: split over MPI ranks as it comes.
    cluster::map_rows(mesh.elements.len(), columns, |i, row: &mut [f32]| {
        let e = &mesh.elements[i];
        if glazing_face[e.face as usize] {
            // Panes keep no outside light (see radiosity::refine).
            return 0;
        }
        let key = 0xA11_0000_0000 ^ i as u64;
        let mut sky = [0.0f64; PATCHES];
        let mut r =
            bake.direct
                .sky_coefficients(vis, (e.centroid, e.normal), key, &patch_of, &mut sky);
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
        r
    })
}

/// The sources' reflected light on every element.
struct SolvedSources {
    /// Element reflected luminance per source and channel, row-major: `[i][3 k + channel]`.
    radiance: Vec<f32>,
    /// Sources that reach some element (the others stay 0).
    live: usize,
    sweeps_max: u64,
    converged: bool,
}

/// Solve the sources that reach any element, per colour channel (daylight is white, the room
/// need not be: every channel bounces with its own reflectance), in parallel blocks of
/// (source, channel) columns.
// Long: the block solve's columns are laid out, solved and read back in one pass over shared buffers.
fn solve_sources(
    bake: &Bake,
    per_element: Vec<f32>,
    columns: usize,
    tolerance: f64,
) -> SolvedSources {
    let mesh = &bake.mesh;
    let n = mesh.elements.len();
    let live: Vec<usize> = (0..columns)
        .filter(|&k| per_element.chunks_exact(columns).any(|row| row[k] != 0.0))
        .collect();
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
    let blocks: Vec<&[(usize, usize)]> = channels.chunks(BLOCK).collect();
    // One row a block: its solution (`n` by its columns, padded to `BLOCK`), then its sweeps
    // (at most 10,000: exact in f32) and whether it converged. The blocks are independent:
    // split over MPI ranks, each solved the same wherever it is.
    let row_width = n * BLOCK + 2;
    let (rows, _) = cluster::map_rows(blocks.len(), row_width, |b, row: &mut [f32]| {
        let cols = blocks[b];
        let c = cols.len();
        let mut rhs = vec![0.0f32; n * c];
        for (i, e) in per_element.chunks_exact(columns).enumerate() {
            for (m, &(k, ch)) in cols.iter().enumerate() {
                rhs[i * c + m] = rho[i][ch] / PI as f32 * e[k];
            }
        }
        let chan: Vec<usize> = cols.iter().map(|&(_, ch)| ch).collect();
        let solved = block::solve(&bake.form_factors.transport, &rho, &chan, &rhs, tolerance);
        row[..n * c].copy_from_slice(&solved.x);
        row[n * BLOCK] = solved.sweeps as f32;
        row[n * BLOCK + 1] = if solved.converged { 1.0 } else { 0.0 };
        0
    });
    drop(per_element);
    let width = 3 * columns;
    let mut radiance = vec![0.0f32; n * width];
    let (mut sweeps_max, mut converged) = (0u64, true);
    for (cols, row) in blocks.iter().zip(rows.chunks_exact(row_width.max(1))) {
        sweeps_max = sweeps_max.max(row[n * BLOCK] as u64);
        converged &= row[n * BLOCK + 1] == 1.0;
        let c = cols.len();
        for i in 0..n {
            for (m, &(k, ch)) in cols.iter().enumerate() {
                radiance[i * width + 3 * k + ch] = row[i * c + m];
            }
        }
    }
    SolvedSources {
        radiance,
        live: live.len(),
        sweeps_max,
        converged,
    }
}

/// Every element's inter-reflected illuminance per source, photometric: `pi F L` over the
/// sources' reflected luminance (`radiance`, 3 channels a source), one gather of all columns.
fn indirect_per_source(bake: &Bake, radiance: &[f32], columns: usize) -> Vec<f32> {
    let photometric: Vec<f32> = radiance
        .chunks_exact(3)
        .map(|v| luminance(Rgb::new(v[0] as f64, v[1] as f64, v[2] as f64)) as f32)
        .collect();
    let mut e = bake
        .form_factors
        .transport
        .apply_columns(&photometric, columns);
    e.par_iter_mut().for_each(|v| *v *= PI as f32);
    e
}

/// Sensor coefficients: direct sky (binned samples, with the sensors' larger ray budget) plus
/// what the hemisphere gathers of the elements' reflected light, per source (`width` = 3 per
/// source); and the rays cast.
fn sensor_coefficients(
    bake: &Bake,
    sensors: &[Sensor],
    radiance: &[f32],
    width: usize,
    settings: &AnnualSettings,
) -> (Vec<Vec<f64>>, u64) {
    let (mesh, vis) = (&bake.mesh, &bake.visibility);
    let sensor_direct = bake.direct.with_emitter_rays(settings.sensor_emitter_rays);
    // One row a sensor, keyed by the sensor: split over MPI ranks as it comes.
    let sources = width / 3;
    let (rows, rays) = cluster::map_rows(sensors.len(), sources, |s, c: &mut [f64]| {
        let sensor = &sensors[s];
        let key = sensors::sensor_key(s);
        let mut rgb = vec![0.0f64; width];
        let mut sky = [0.0f64; PATCHES];
        let mut r = sensor_direct.sky_coefficients(
            vis,
            (sensor.position, sensor.direction),
            key,
            &patch_of,
            &mut sky,
        );
        let count = settings.sensor_rays.max(1);
        r += sensors::seen_from((s, sensor), mesh, vis, count, 0xA11, |seen| {
            let j = seen.element;
            for (v, x) in rgb.iter_mut().zip(&radiance[j * width..(j + 1) * width]) {
                *v += *x as f64;
            }
        });
        // Photometric value of each source's reflected light, plus its direct sky.
        for (v, rgb) in c.iter_mut().zip(rgb.chunks(3)) {
            *v = luminance(Rgb::new(rgb[0], rgb[1], rgb[2])) * PI / count as f64;
        }
        for (v, s) in c.iter_mut().zip(sky) {
            *v += s;
        }
        r
    });
    (
        rows.chunks(sources.max(1))
            .map(<[f64]>::to_vec)
            .take(sensors.len())
            .collect(),
        rays,
    )
}
