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
//! Each group's direct light is told apart in the whole's own pass (`direct::split`: each
//! source's shadowed light at a point added to its group's, with the same rays), so it costs no
//! ray of its own; the costliest group's is the whole's less the others', so that the groups
//! add up to the whole exactly. Sampling each group again on its own, as was done until this
//! split, cost the Radiance office at medium 22.7 M rays and 2.4 s of its 19 s bake, as many
//! rays as the whole's direct light. An element's average is the whole's, shared out as the
//! group's 7 samples share the whole's. The groups but the costliest are then solved together,
//! three columns a group, by block Gauss-Seidel (`solve::block`), which reads each row of `F`
//! once a sweep for all of them; the costliest group's inter-reflected light is the whole
//! solve's less theirs.

use crate::math::{luminance, Rgb};
use crate::radiosity::direct::GroupLabels;
use crate::radiosity::hierarchy::Transport;
use crate::radiosity::mesh::Mesh;
use crate::radiosity::refine::{weighted, SampleTotals};
use crate::radiosity::solve::block;
use crate::scene::{Scene, DAYLIGHT};
use rayon::prelude::*;
use std::f64::consts::PI;

/// More light groups than this are not solved apart (each holds its light at every sample
/// point and costs three columns of the solve); the bake says so, and the file cannot be
/// relit.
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

/// The group whose light is the whole's less the others' (`remainder_light`), not told apart:
/// the costliest by its sources (lights, emissive triangles, the sky's many rays).
pub fn remainder(scene: &Scene, groups: &[LightGroup]) -> usize {
    let cost = |g: &LightGroup| {
        let triangles = scene
            .triangles
            .iter()
            .filter(|t| g.materials.contains(&t.material.0))
            .count();
        g.lights.len() + triangles + if g.daylight { 1 << 20 } else { 0 }
    };
    (0..groups.len())
        .max_by_key(|&k| cost(&groups[k]))
        .unwrap_or(0)
}

/// Group `k`'s place among the labelled groups (all but `rest`, the remainder).
fn slot(k: usize, rest: usize) -> Option<usize> {
    match k.cmp(&rest) {
        std::cmp::Ordering::Less => Some(k),
        std::cmp::Ordering::Equal => None,
        std::cmp::Ordering::Greater => Some(k - 1),
    }
}

/// The labels that tell the direct light apart by `groups` (`DirectLight::with_groups`):
/// each light's group, each face's by its material, and the daylight's; the remainder's
/// sources are not labelled (its light is the whole's less the others').
pub fn labels(scene: &Scene, mesh: &Mesh, groups: &[LightGroup]) -> GroupLabels {
    let rest = remainder(scene, groups);
    let label = |k: usize| slot(k, rest).map_or(u16::MAX, |s| s as u16);
    let mut light = vec![u16::MAX; scene.lights.len()];
    let mut material = vec![u16::MAX; scene.materials.len()];
    for (k, g) in groups.iter().enumerate() {
        for &i in &g.lights {
            light[i] = label(k);
        }
        for &m in &g.materials {
            material[m as usize] = label(k);
        }
    }
    GroupLabels {
        count: groups.len().saturating_sub(1),
        light,
        face: mesh
            .faces
            .iter()
            .map(|f| material[scene.triangles[f.triangle as usize].material.0 as usize])
            .collect(),
        daylight: groups
            .iter()
            .position(|g| g.daylight)
            .and_then(|k| slot(k, rest))
            .map(|s| s as u16),
    }
}

/// Whether `groups` are solved apart: two or more, at most `MAX_GROUPS`.
pub fn solved_apart(groups: &[LightGroup]) -> bool {
    (2..=MAX_GROUPS).contains(&groups.len())
}

/// What the groups' solve reads: the bake's mesh, its direct light and form factors.
pub struct Inputs<'a> {
    /// The meshed scene.
    pub scene: &'a Scene,
    /// The bake's mesh.
    pub mesh: &'a Mesh,
    /// The whole scene's direct light at each element's 7 points and its element averages,
    /// lux: the costliest group's is what the others leave of them.
    pub whole_samples: &'a SampleTotals,
    /// The same points' light per group but the remainder (`refine::Refined::by_group`: that
    /// many a point, in the order of `of`, `labels`), lux.
    pub by_group: &'a [[f32; 3]],
    /// The whole bake's element-average direct illuminance, lux.
    pub whole_averages: &'a [Rgb],
    /// The whole bake's element-average inter-reflected illuminance, lux: the costliest
    /// group's is what the others leave of it, so that group is not solved.
    pub whole_indirect: &'a [Rgb],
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
    /// The most sweeps the block solve took.
    pub sweeps: u64,
    /// Whether it reached its tolerance.
    pub converged: bool,
}

/// One group's direct light: samples at the elements' 7 points, element averages, and the
/// faces that emit in it.
type GroupDirect = (SampleTotals, Vec<Rgb>, Vec<bool>);

/// Solve every group of `groups` apart over `inputs`; `None` when its `by_group` does not
/// tell these groups apart at its points (the direct light was found without their labels).
pub fn solve(groups: &[LightGroup], inputs: &Inputs) -> Option<Solved> {
    let mesh = inputs.mesh;
    if groups.is_empty()
        || inputs.by_group.len() != inputs.whole_samples.values.len() * (groups.len() - 1)
    {
        return None;
    }
    let (direct, remainder) = groups_direct(groups, inputs);
    // All groups but the remainder at once: three columns a group, each bouncing with its
    // channel. The remainder's light is the whole's less theirs (the system is linear): one
    // group's solve fewer.
    let n = mesh.elements.len();
    let solved_groups: Vec<usize> = (0..groups.len()).filter(|&k| k != remainder).collect();
    let columns = 3 * solved_groups.len();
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
            for (slot, &k) in solved_groups.iter().enumerate() {
                let b = mesh.elements[i].reflectance * direct[k].1[i] / PI;
                row[3 * slot..3 * slot + 3].copy_from_slice(&b.as_vec3().to_array());
            }
        });
    let solved = block::solve(inputs.transport, &rho, &channel, &rhs, inputs.tolerance);
    drop(rhs);
    let mut indirect: Vec<Option<Vec<Rgb>>> = vec![None; groups.len()];
    for (slot, &k) in solved_groups.iter().enumerate() {
        indirect[k] = Some(group_indirect(inputs, (&solved.x[..], columns), slot));
    }
    let mut rest = inputs.whole_indirect.to_vec();
    for part in indirect.iter().flatten() {
        for (r, p) in rest.iter_mut().zip(part) {
            *r -= *p;
        }
    }
    indirect[remainder] = Some(rest);
    let area: f64 = mesh.elements.iter().map(|e| e.area_m2).sum();
    let lights = direct
        .into_iter()
        .zip(indirect)
        .map(|(d, i)| group_light(inputs, d, i.unwrap_or_default(), area))
        .collect();
    Some(Solved {
        lights,
        sweeps: solved.sweeps,
        converged: solved.converged,
    })
}

/// Each group's direct light on the bake's mesh, from the whole's told apart
/// (`Inputs::by_group`). The costliest group (by its sources: lights, emitting faces, the sky)
/// is the whole's less the others', so that the groups add up to the whole exactly.
// Long: each group's samples and element averages taken from the whole's, then the remainder.
fn groups_direct(groups: &[LightGroup], inputs: &Inputs) -> (Vec<GroupDirect>, usize) {
    let Inputs { scene, mesh, .. } = *inputs;
    let count = groups.len();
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
    let rest = remainder(scene, groups);
    let slots = count - 1;
    let whole = inputs.whole_samples;
    let places = &whole.places;
    let points = whole.values.len();
    let mut direct: Vec<Option<(SampleTotals, Vec<Rgb>)>> = Vec::new();
    for k in 0..count {
        let Some(slot) = slot(k, rest) else {
            direct.push(None);
            continue;
        };
        let values: Vec<Rgb> = (0..points)
            .map(|p| Rgb::from_array(inputs.by_group[p * slots + slot].map(f64::from)))
            .collect();
        let share = |part: f64, all: f64| if all > 0.0 { part / all } else { 0.0 };
        let averages: Vec<Rgb> = (0..mesh.elements.len())
            .map(|e| {
                let (part, all) = (
                    weighted(&places[e].map(|p| values[p as usize])),
                    weighted(&whole.of(e)),
                );
                inputs.whole_averages[e]
                    * Rgb::new(
                        share(part.x, all.x),
                        share(part.y, all.y),
                        share(part.z, all.z),
                    )
            })
            .collect();
        let samples = SampleTotals {
            values,
            places: places.clone(),
        };
        direct.push(Some((samples, averages)));
    }
    let mut left = Some(remainder_light(inputs, &direct));
    let direct = direct
        .into_iter()
        .zip(emitting)
        .map(|(d, emits)| {
            let (samples, averages) = d.or_else(|| left.take()).expect("one remainder");
            (samples, averages, emits)
        })
        .collect();
    (direct, rest)
}

/// The inter-reflected illuminance of the group in column `slot` of the block solve's
/// reflected radiance (`solved`: the solution and its columns a row, three a group), lux.
fn group_indirect(inputs: &Inputs, solved: (&[f32], usize), slot: usize) -> Vec<Rgb> {
    let (x, columns) = solved;
    let reflected: Vec<Rgb> = (0..inputs.mesh.elements.len())
        .map(|i| {
            let x = &x[i * columns + 3 * slot..i * columns + 3 * slot + 3];
            Rgb::new(x[0] as f64, x[1] as f64, x[2] as f64)
        })
        .collect();
    let mut indirect = inputs.transport.apply(&reflected);
    indirect.par_iter_mut().for_each(|v| *v *= PI);
    indirect
}

/// A group's light from its direct light and inter-reflected illuminance, with its mean over
/// the mesh of `area` m2.
fn group_light(
    inputs: &Inputs,
    (samples, averages, emitting): GroupDirect,
    indirect: Vec<Rgb>,
    area: f64,
) -> GroupLight {
    let mesh = inputs.mesh;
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

/// The whole's direct light less the told-apart groups' (`None`: the one left), at the same
/// points and elements.
fn remainder_light(
    inputs: &Inputs,
    sampled: &[Option<(SampleTotals, Vec<Rgb>)>],
) -> (SampleTotals, Vec<Rgb>) {
    let mut averages = inputs.whole_averages.to_vec();
    let mut values = inputs.whole_samples.values.clone();
    for (samples, group_averages) in sampled.iter().flatten() {
        for (v, s) in values.iter_mut().zip(&samples.values) {
            *v -= *s;
        }
        for (a, g) in averages.iter_mut().zip(group_averages) {
            *a -= *g;
        }
    }
    let places = inputs.whole_samples.places.clone();
    (SampleTotals { values, places }, averages)
}
