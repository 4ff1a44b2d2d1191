//! The year on every surface: the annual metrics (daylight autonomy, UDI, direct sun hours,
//! exposure in lux hours) at each vertex of the daylight bake, from the same solve as the
//! sensors'.
//!
//! A baked vertex's light is the area-weighted mean of its elements' samples: direct light at
//! the sample point plus the element's inter-reflected light (`radiosity::bake::Stencil`).
//! Both parts are linear in the sky, so a vertex has daylight coefficients of the same form:
//! the direct sky per patch at its sample points (the bake's own points, `refine::sample_place`,
//! binned as the sensors' are), and the stencil's mean of the elements' inter-reflected
//! illuminance per source (`pi F L` over the multi-source solve, one gather of all columns).
//! Each hour is then a dot product with the hour's patch luminances, plus the sun's direct
//! light traced at its true position with one shadow ray (jittered over the disk by the hour:
//! over the year's hours the penumbra averages out, as with the sensors), and the metrics are
//! taken hour by hour without keeping the hours: memory is a row of hours per thread.

use super::hours::{sun_light, HourSky, HourState};
use super::metrics::{point_metrics, PointMetrics, Thresholds};
use super::tregenza::{patch_of, PATCHES};
use super::{AnnualSettings, SunBins};
use crate::math::DVec3;
use crate::pipeline::Bake;
use crate::radiosity::direct::{DirectLight, DirectSettings};
use crate::radiosity::refine::{sample_place, SamplePlace};
use std::time::Instant;

/// The annual metrics at every vertex of a bake, and what they cost.
#[derive(Debug, Clone, Default)]
pub struct SurfaceMetrics {
    /// Per baked group (`Bake::baked` order), per vertex.
    pub groups: Vec<Vec<PointMetrics>>,
    /// Vertices given metrics.
    pub vertices: usize,
    /// Rays cast.
    pub rays: u64,
    /// Wall seconds.
    pub seconds: f64,
}

/// One record as the vertices see it.
struct LitHour {
    /// Luminance of each sky patch and the ground, cd/m2.
    patches: [f32; PATCHES],
    direct_normal_lux: f64,
    /// The sun's bin (`usize::MAX`: no bin, no direct light this hour).
    bin: usize,
    /// The sun with one shadow ray, when it shines.
    sun: Option<DirectLight>,
}

/// The year's skies: each record's state and sky, and the sun's bins they fall in.
pub(super) struct YearSkies<'a> {
    pub(super) skies: &'a [(HourState, Option<HourSky>)],
    pub(super) bins: &'a SunBins,
}

/// The metrics at every vertex of `bake.baked` over the records of `year`, with the elements'
/// inter-reflected illuminance per source `element_indirect` (`Coefficients::element_indirect`,
/// a row of the patches, then the sun bins).
// Long: one hour-by-hour loop that keeps no hours: the sky, the sun and each vertex's coefficients meet in it.
pub(super) fn surface_metrics(
    bake: &Bake,
    glazing_face: &[bool],
    element_indirect: &[f32],
    year: YearSkies,
    settings: &AnnualSettings,
    thresholds: &Thresholds,
) -> SurfaceMetrics {
    let YearSkies { skies, bins } = year;
    let columns = PATCHES + bins.directions.len();
    let t0 = Instant::now();
    let stencil = crate::pipeline::vertex_stencil(bake);
    let one_ray = DirectSettings {
        emitter_rays: 1,
        ..settings.direct
    };
    let lit: Vec<Option<LitHour>> = skies
        .iter()
        .map(|(_, sky)| {
            sky.as_ref().map(|sky| {
                let e_n = sky.state.direct_normal_lux;
                LitHour {
                    patches: sky.patch_luminance.map(|v| v as f32),
                    direct_normal_lux: e_n,
                    bin: if e_n > 0.0 {
                        bins.of_patch[patch_of(sky.to_sun)]
                    } else {
                        usize::MAX
                    },
                    sun: (e_n > 0.0)
                        .then(|| DirectLight::lights_only(&[sun_light(sky.to_sun)], one_ray)),
                }
            })
        })
        .collect();
    let hours: Vec<HourState> = skies.iter().map(|(s, _)| *s).collect();
    let vertices: Vec<(usize, usize)> = stencil
        .groups
        .iter()
        .enumerate()
        .flat_map(|(g, s)| (0..s.vertices()).map(move |v| (g, v)))
        .collect();
    let records = skies.len();
    // One row of the metrics a vertex, keyed by the vertex: split over MPI ranks as it comes.
    let (rows, rays) = crate::cluster::map_rows(vertices.len(), 8, |k, out: &mut [f64]| {
        let (g, v) = vertices[k];
        let (mut values, mut sun) = (vec![0.0f32; records], vec![0.0f32; records]);
        let terms = stencil.groups[g].terms_of(v);
        let (c, place, mut rays) =
            vertex_coefficients(bake, glazing_face, element_indirect, columns, terms);
        let key = 0x5EF_0000_0000_0000 ^ ((g as u64) << 40) ^ v as u64;
        for (h, hour) in lit.iter().enumerate() {
            let Some(hour) = hour else { continue };
            let mut e: f32 = c[..PATCHES]
                .iter()
                .zip(&hour.patches)
                .map(|(a, b)| a * b)
                .sum();
            let mut direct = 0.0f64;
            if hour.bin != usize::MAX {
                e += (hour.direct_normal_lux * c[PATCHES + hour.bin] as f64) as f32;
            }
            if let (Some(s), Some(p)) = (&hour.sun, &place) {
                let (sample, r) =
                    s.sample(&bake.visibility, p.point, p.normal, key ^ (h as u64) << 20);
                rays += r;
                direct = hour.direct_normal_lux * sample.beam.x;
            }
            values[h] = e + direct as f32;
            sun[h] = direct as f32;
        }
        let m = point_metrics(&values, &sun, &hours, thresholds);
        out[0] = m.daylight_autonomy_percent;
        out[1..5].copy_from_slice(&m.udi_percent);
        out[5] = m.direct_sun_hours;
        out[6] = m.exposure_lux_hours;
        out[7] = m.mean_occupied_lux;
        rays
    });
    let mut groups: Vec<Vec<PointMetrics>> = stencil
        .groups
        .iter()
        .map(|s| Vec::with_capacity(s.vertices()))
        .collect();
    for (&(g, _), m) in vertices.iter().zip(rows.chunks_exact(8)) {
        groups[g].push(PointMetrics {
            daylight_autonomy_percent: m[0],
            udi_percent: [m[1], m[2], m[3], m[4]],
            direct_sun_hours: m[5],
            exposure_lux_hours: m[6],
            mean_occupied_lux: m[7],
        });
    }
    SurfaceMetrics {
        groups,
        vertices: vertices.len(),
        rays,
        seconds: t0.elapsed().as_secs_f64(),
    }
}

/// A vertex's daylight coefficients (`columns`: lux per cd/m2 of each patch, then
/// inter-reflected lux per lux of direct normal sun of each bin) from its stencil `terms`; the
/// sample place that weighs most (where the sun is traced), and the rays cast.
fn vertex_coefficients(
    bake: &Bake,
    glazing_face: &[bool],
    element_indirect: &[f32],
    columns: usize,
    terms: &[crate::radiosity::bake::StencilTerm],
) -> (Vec<f32>, Option<SamplePlace>, u64) {
    let mesh = &bake.mesh;
    let mut c = vec![0.0f32; columns];
    // The vertex's distinct sample points: elements of one face share their points.
    let mut places: Vec<(u32, [i64; 3], DVec3, f32)> = Vec::with_capacity(4);
    for t in terms {
        let i = t.element as usize;
        for (v, e) in c
            .iter_mut()
            .zip(&element_indirect[i * columns..(i + 1) * columns])
        {
            *v += t.weight * e;
        }
        let face = mesh.elements[i].face;
        let (p, _) = mesh.seven_points(t.element)[t.sample as usize];
        let key = mesh.weld_key(p);
        match places.iter_mut().find(|q| q.0 == face && q.1 == key) {
            Some(q) => q.3 += t.weight,
            None => places.push((face, key, p, t.weight)),
        }
    }
    let (mut rays, mut best, mut best_weight) = (0u64, None, 0.0f32);
    let mut sky = [0.0f64; PATCHES];
    for (face, key, p, w) in places {
        if glazing_face[face as usize] {
            // Panes keep no outside light (as in the bake).
            continue;
        }
        rays += 1;
        let Some(place) = sample_place(mesh, &bake.visibility, face, key, p) else {
            continue;
        };
        sky.iter_mut().for_each(|v| *v = 0.0);
        rays += bake.direct.sky_coefficients(
            &bake.visibility,
            (place.point, place.normal),
            place.key ^ 0x5EF,
            &patch_of,
            &mut sky,
        );
        for (v, s) in c.iter_mut().zip(&sky) {
            *v += w * *s as f32;
        }
        if w > best_weight {
            best_weight = w;
            best = Some(place);
        }
    }
    (c, best, rays)
}
