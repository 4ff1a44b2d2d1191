//! Light groups: the sources that switch and dim together, each solved on its own over the
//! bake's mesh and form factors, so that `lambert relight` can recombine them without solving.
//!
//! The radiosity system `(I - R F) L_r = R E_direct / pi` is linear in its right-hand side, and
//! the direct light is a sum over sources; so the solution for sources dimmed by factors `f_g`
//! is `sum_g f_g L_g`, with `L_g` the solution of group `g` alone. A group is each luminaire
//! group of a schedule or glTF `extras.group`, each other glTF light (by its name), each
//! emissive material (by its name; a light and a material of one name are one group), and the
//! daylight (sky, ground and sun, `scene::DAYLIGHT`).
//!
//! Each group's direct light is sampled point by point as the whole's is (`refine::evaluate`,
//! the same sample keys), but for the costliest group's, which is the whole's less the others'
//! (one direct-light pass fewer, and the groups add up to the whole exactly). All groups are
//! then solved together, three columns a group, by block Gauss-Seidel (`solve::block`), which
//! reads each row of `F` once a sweep for all of them.

use crate::daylight::sky::Sky;
use crate::math::{luminance, DVec3, Rgb};
use crate::radiosity::direct::{DirectLight, DirectSettings};
use crate::radiosity::hierarchy::Transport;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::refine::{self, SampleTotals};
use crate::radiosity::solve::block;
use crate::radiosity::visibility::Visibility;
use crate::scene::{Scene, DAYLIGHT};
use rayon::prelude::*;
use std::f64::consts::PI;

/// More light groups than this are not solved apart (each costs a direct-light pass and three
/// columns of the solve); the bake says so, and the file cannot be relit.
pub const MAX_GROUPS: usize = 32;

/// One light group: what it holds.
#[derive(Debug, Clone, serde::Serialize)]
pub struct LightGroup {
    /// The group's name, as `lambert relight --group` takes it.
    pub name: String,
    /// Indices into the scene's lights.
    pub lights: Vec<usize>,
    /// Emissive materials (indices into the scene's materials).
    pub materials: Vec<u32>,
    /// The sky and the ground seen through openings.
    pub daylight: bool,
}

/// The light groups of `scene` (with a sky: `sky`), in the order they first appear: lights,
/// emissive materials, then the daylight.
pub fn of(scene: &Scene, sky: bool) -> Vec<LightGroup> {
    let mut groups: Vec<LightGroup> = Vec::new();
    let find = |groups: &mut Vec<LightGroup>, name: String| -> usize {
        if let Some(k) = groups.iter().position(|g| g.name == name) {
            return k;
        }
        groups.push(LightGroup {
            name,
            lights: Vec::new(),
            materials: Vec::new(),
            daylight: false,
        });
        groups.len() - 1
    };
    for i in 0..scene.lights.len() {
        let k = find(&mut groups, scene.light_group(i));
        groups[k].lights.push(i);
    }
    let mut used = vec![false; scene.materials.len()];
    for t in &scene.triangles {
        used[t.material.0 as usize] = true;
    }
    for (m, material) in scene.materials.iter().enumerate() {
        if used[m] && material.is_emissive() {
            let k = find(&mut groups, scene.material_group(m));
            groups[k].materials.push(m as u32);
        }
    }
    if sky {
        let k = find(&mut groups, DAYLIGHT.into());
        groups[k].daylight = true;
    }
    groups
}

/// What the groups' solve reads: the bake's mesh, its rays and form factors.
pub struct Inputs<'a> {
    /// The meshed scene.
    pub scene: &'a Scene,
    /// The bake's mesh.
    pub mesh: &'a Mesh,
    /// Its Embree scene.
    pub visibility: &'a Visibility,
    /// The whole scene's direct light (its glazing portals are the daylight group's).
    pub whole: &'a DirectLight,
    /// Faces that are glazing.
    pub glazing_face: &'a [bool],
    /// The whole scene's direct light at each element's 7 points and its element averages,
    /// lux: the costliest group's is what the others leave of them.
    pub whole_samples: &'a SampleTotals,
    /// The whole bake's element-average direct illuminance, lux.
    pub whole_averages: &'a [Rgb],
    /// Shadow rays and the seed of the groups' direct light.
    pub direct_settings: DirectSettings,
    /// The sky, for the daylight group.
    pub sky: Option<Sky>,
    /// The transport operator every group bounces through.
    pub transport: &'a Transport,
    /// Relative change of a sweep at which the block solve stops.
    pub tolerance: f64,
}

/// One group's light on the bake's mesh.
pub struct GroupLight {
    /// Direct illuminance at each element's 7 points, lux per channel.
    pub samples: SampleTotals,
    /// Element-average inter-reflected illuminance, lux per channel.
    pub indirect: Vec<Rgb>,
    /// Which faces emit in this group.
    pub emitting: Vec<bool>,
    /// Area-weighted mean illuminance (direct plus inter-reflected) over the mesh, lux.
    pub mean_lux: f64,
}

/// The groups solved, and what it cost.
pub struct Solved {
    /// Each group's light, in the order of the groups.
    pub lights: Vec<GroupLight>,
    /// Shadow and sky rays of the groups' direct light.
    pub rays: u64,
    /// The most sweeps the block solve took.
    pub sweeps: u64,
    /// Whether it reached its tolerance.
    pub converged: bool,
}

/// One group's direct light: samples at the elements' 7 points, element averages, and the
/// faces that emit in it.
type GroupDirect = (SampleTotals, Vec<Rgb>, Vec<bool>);

/// Solve every group of `groups` apart over `inputs`.
pub fn solve(groups: &[LightGroup], inputs: &Inputs) -> Solved {
    let mesh = inputs.mesh;
    let (direct, rays) = groups_direct(groups, inputs);
    // All groups at once: three columns a group, each bouncing with its channel.
    let n = mesh.elements.len();
    let columns = 3 * groups.len();
    let rho: Vec<[f32; 3]> = mesh
        .elements
        .iter()
        .map(|e| e.reflectance.as_vec3().to_array())
        .collect();
    let channel: Vec<usize> = (0..columns).map(|m| m % 3).collect();
    let mut rhs = vec![0.0f32; n * columns];
    rhs.par_chunks_mut(columns.max(1))
        .enumerate()
        .for_each(|(i, row)| {
            for (g, (_, averages, _)) in direct.iter().enumerate() {
                let b = mesh.elements[i].reflectance * averages[i] / PI;
                row[3 * g..3 * g + 3].copy_from_slice(&b.as_vec3().to_array());
            }
        });
    let solved = block::solve(inputs.transport, &rho, &channel, &rhs, inputs.tolerance);
    drop(rhs);
    let area: f64 = mesh.elements.iter().map(|e| e.area_m2).sum();
    let lights = direct
        .into_iter()
        .enumerate()
        .map(|(g, d)| group_light(inputs, (&solved.x[..], columns), g, d, area))
        .collect();
    Solved {
        lights,
        rays,
        sweeps: solved.sweeps,
        converged: solved.converged,
    }
}

/// Each group's direct light on the bake's mesh, and the rays it cost. The costliest group
/// (by its sources: lights, emitting faces, the sky's many rays) is not sampled: by
/// linearity its direct light is the whole's less the others'. This also makes the groups add
/// up to the whole bake exactly.
fn groups_direct(groups: &[LightGroup], inputs: &Inputs) -> (Vec<GroupDirect>, u64) {
    let Inputs { scene, mesh, .. } = *inputs;
    let (lo, hi) = scene.triangles.iter().flat_map(|t| t.positions).fold(
        (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(p), hi.max(p)),
    );
    let emitting_of = |g: &LightGroup| -> Vec<bool> {
        mesh.faces
            .iter()
            .map(|f| {
                g.materials
                    .contains(&scene.triangles[f.triangle as usize].material.0)
            })
            .collect()
    };
    let emitting: Vec<Vec<bool>> = groups.iter().map(emitting_of).collect();
    let cost = |k: usize| {
        let faces = emitting[k].iter().filter(|&&e| e).count();
        groups[k].lights.len() + faces + if groups[k].daylight { 1 << 20 } else { 0 }
    };
    let remainder = (0..groups.len()).max_by_key(|&k| cost(k)).unwrap_or(0);
    let mut rays = 0u64;
    let mut direct: Vec<Option<(SampleTotals, Vec<Rgb>)>> = Vec::new();
    for (k, g) in groups.iter().enumerate() {
        if k == remainder {
            direct.push(None);
            continue;
        }
        let lights: Vec<_> = g.lights.iter().map(|&i| scene.lights[i].clone()).collect();
        let emits = &emitting[k];
        let mut light = DirectLight::new_where(mesh, &lights, inputs.direct_settings, &|f| {
            emits[f as usize]
        })
        .with_sky(if g.daylight { inputs.sky } else { None });
        light = light.with_reach(inputs.visibility, lo, hi);
        rays += light.reach_summary().rays;
        if g.daylight && !inputs.whole.portals().is_empty() {
            light = light.with_portals(inputs.whole.portals().to_vec());
        }
        let (samples, full, r) =
            refine::evaluate(mesh, inputs.visibility, &light, inputs.glazing_face);
        rays += r;
        let averages = refine::direct_averages(mesh, &light, &full, inputs.glazing_face);
        direct.push(Some((samples, averages)));
    }
    let mut rest = Some(remainder_light(inputs, &direct));
    let direct = direct
        .into_iter()
        .zip(emitting)
        .map(|(d, emits)| {
            let (samples, averages) = d.or_else(|| rest.take()).expect("one remainder");
            (samples, averages, emits)
        })
        .collect();
    (direct, rays)
}

/// Group `g`'s light from the block solve's reflected radiance (`solved`: the solution and
/// its columns a row, three a group): its inter-reflected illuminance and its mean over the
/// mesh of `area` m2.
fn group_light(
    inputs: &Inputs,
    solved: (&[f32], usize),
    g: usize,
    (samples, averages, emitting): GroupDirect,
    area: f64,
) -> GroupLight {
    let mesh = inputs.mesh;
    let (x, columns) = solved;
    let reflected: Vec<Rgb> = (0..mesh.elements.len())
        .map(|i| {
            let x = &x[i * columns + 3 * g..i * columns + 3 * g + 3];
            Rgb::new(x[0] as f64, x[1] as f64, x[2] as f64)
        })
        .collect();
    let mut indirect = inputs.transport.apply(&reflected);
    indirect.par_iter_mut().for_each(|v| *v *= PI);
    let mean_lux = mesh
        .elements
        .iter()
        .zip(averages.iter().zip(&indirect))
        .map(|(e, (d, i))| e.area_m2 * luminance(*d + *i))
        .sum::<f64>()
        / area.max(f64::MIN_POSITIVE);
    GroupLight {
        samples,
        indirect,
        emitting,
        mean_lux,
    }
}

/// The whole's direct light less the sampled groups' (`None`: the one left), at the same
/// points and elements.
fn remainder_light(
    inputs: &Inputs,
    sampled: &[Option<(SampleTotals, Vec<Rgb>)>],
) -> (SampleTotals, Vec<Rgb>) {
    let n = inputs.mesh.elements.len();
    let mut averages = inputs.whole_averages.to_vec();
    let first = sampled.iter().flatten().next();
    let (places, count) = match first {
        Some((s, _)) => (s.places.clone(), s.values.len()),
        // One group only: the whole's own points.
        None => (
            inputs.whole_samples.places.clone(),
            inputs.whole_samples.values.len(),
        ),
    };
    let mut values = vec![Rgb::ZERO; count];
    for e in 0..n {
        let whole = inputs.whole_samples.of(e);
        for (k, &p) in places[e].iter().enumerate() {
            values[p as usize] = whole[k];
        }
    }
    for (samples, group_averages) in sampled.iter().flatten() {
        for (v, s) in values.iter_mut().zip(&samples.values) {
            *v -= *s;
        }
        for (a, g) in averages.iter_mut().zip(group_averages) {
            *a -= *g;
        }
    }
    (SampleTotals { values, places }, averages)
}
