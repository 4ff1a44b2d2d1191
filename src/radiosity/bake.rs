//! Element radiosity to per-vertex values on a crack-free output mesh.
//!
//! Each element becomes one output triangle, or, where a neighbour in the same smoothing region
//! was subdivided further (a T-junction), a fan around its centroid through the neighbour's
//! edge points, so that both sides share those vertices and the interpolated light has no seam.
//! Vertices are shared only within a smoothing region (one material, no crease), so light is
//! never averaged across creases or material boundaries.
//!
//! A vertex's illuminance is its exact direct illuminance (evaluated at that point) plus the
//! area-weighted mean inter-reflected illuminance of the elements around it; its luminance is
//! `L_em + R E / pi` with the elements' reflectance and emission.

use crate::math::{luminance, DVec3, Rgb};
use crate::radiosity::mesh::Mesh;
use crate::scene::MaterialId;
use std::collections::{HashMap, HashSet};

/// One output primitive: the baked triangles of one material.
#[derive(Debug, Clone, Default)]
pub struct BakedGroup {
    /// The material, an index into `Scene::materials`.
    pub material: u32,
    /// Vertex positions, metres.
    pub positions: Vec<[f32; 3]>,
    /// Vertex normals (unit).
    pub normals: Vec<[f32; 3]>,
    /// Exitant luminance, cd/m2, linear RGB.
    pub luminance: Vec<[f32; 3]>,
    /// Incident illuminance, lux (photometric).
    pub illuminance: Vec<f32>,
    /// Triangles, three vertex indices each.
    pub indices: Vec<u32>,
    /// Each light group's part of `luminance` and `illuminance`, in `Baked::light_groups`
    /// order (empty when the bake kept no groups): what `lambert relight` recombines.
    pub shares: Vec<GroupShare>,
}

/// One light group's part of a baked group's per-vertex light, as baked (factor 1).
#[derive(Debug, Clone, Default)]
pub struct GroupShare {
    /// Exitant luminance, cd/m2, linear RGB.
    pub luminance: Vec<[f32; 3]>,
    /// Incident illuminance, lux.
    pub illuminance: Vec<f32>,
}

/// The baked mesh, one group per material that has triangles.
#[derive(Debug, Clone, Default)]
pub struct Baked {
    /// One group per material that has triangles.
    pub groups: Vec<BakedGroup>,
    /// The light groups whose parts each group's `shares` hold (`radiosity::groups`).
    pub light_groups: Vec<String>,
    /// Further quantities on the same vertices (the year's metrics, `annual::surfaces`).
    pub channels: Vec<VertexChannel>,
}

/// A further per-vertex quantity on the baked vertices: one glTF attribute of up to four
/// floats a vertex, described in the asset's extras so that a reader knows what it holds.
#[derive(Debug, Clone, Default)]
pub struct VertexChannel {
    /// glTF attribute name (application-specific: starts with `_`).
    pub attribute: String,
    /// What it is, with its threshold (`daylight autonomy (300 lx)`).
    pub description: String,
    /// Its unit (`%`, `lx h`).
    pub unit: String,
    /// The components' names: one for a scalar, up to four.
    pub components: Vec<String>,
    /// The range to show it over (`None`: the values' own).
    pub range: Option<[f64; 2]>,
    /// Per baked group, `components.len()` values a vertex.
    pub values: Vec<Vec<f32>>,
}

/// Per-element light, the input of the bake.
pub struct ElementLight<'a> {
    /// Direct illuminance at the 7 points of each element (corners, edge midpoints, centroid).
    pub direct: &'a crate::radiosity::refine::SampleTotals,
    /// Inter-reflected illuminance of each element, lux per channel.
    pub indirect: &'a [Rgb],
    /// Which faces' emission counts (one light group's), by face; `None`: every face's.
    pub emitting: Option<&'a [bool]>,
}

#[derive(Default, Clone)]
struct Accumulator {
    weight: f64,
    luminance: Rgb,
    illuminance: f64,
    normal: DVec3,
}

/// Build the baked mesh: the output triangles (`walk`) with every vertex's light, the
/// area-weighted mean of its elements' samples (direct at the sample point plus the element's
/// inter-reflected light).
pub fn bake(
    mesh: &Mesh,
    material_of_face: &dyn Fn(u32) -> MaterialId,
    light: &ElementLight,
) -> Baked {
    let mut acc: Vec<Vec<Accumulator>> = Vec::new();
    // `walk` visits one element's samples together: its 7 direct samples are gathered once.
    let mut current: Option<(usize, [Rgb; 7])> = None;
    let mut out = walk(mesh, material_of_face, &mut |g, v, ei, sample| {
        let e = &mesh.elements[ei];
        let direct = match current {
            Some((i, d)) if i == ei => d,
            _ => {
                let d = light.direct.of(ei);
                current = Some((ei, d));
                d
            }
        };
        let emission = match light.emitting {
            Some(emits) if !emits[e.face as usize] => Rgb::ZERO,
            _ => e.emission,
        };
        let e_total = direct[sample] + light.indirect[ei];
        if acc.len() <= g {
            acc.resize(g + 1, Vec::new());
        }
        let group = &mut acc[g];
        if group.len() <= v as usize {
            group.resize(v as usize + 1, Accumulator::default());
        }
        let a = &mut group[v as usize];
        a.weight += e.area_m2;
        a.luminance += (emission + e.reflectance * e_total / std::f64::consts::PI) * e.area_m2;
        a.illuminance += luminance(e_total) * e.area_m2;
        a.normal += e.normal * e.area_m2;
    });
    acc.resize(out.len(), Vec::new());
    resolve(&mut out, acc);
    Baked {
        groups: out,
        light_groups: Vec::new(),
        channels: Vec::new(),
    }
}

/// Where each baked vertex's light comes from: the element samples around it and their
/// shares of its weight (element areas, normalised to sum to 1). A baked value is
/// `sum_t weight_t (direct at sample_t of element_t + indirect of element_t)`, so any other
/// light on the same elements (the annual run's daylight coefficients) bakes onto the same
/// vertices through it. Built by the same `walk` as `bake`: its vertices are the bake's.
#[derive(Debug, Clone, Default)]
pub struct Stencil {
    /// One stencil per baked group, in the same order.
    pub groups: Vec<GroupStencil>,
}

/// One baked group's stencil: vertex `v`'s terms are `terms[starts[v]..starts[v + 1]]`.
#[derive(Debug, Clone, Default)]
pub struct GroupStencil {
    /// Where each vertex's terms start in `terms` (one more than the vertices).
    pub starts: Vec<u32>,
    /// Every vertex's terms, vertex after vertex.
    pub terms: Vec<StencilTerm>,
}

/// One element sample a vertex takes its light from, with its weight.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StencilTerm {
    /// The element.
    pub element: u32,
    /// Which of the element's 7 sample points (`Mesh::seven_points` order).
    pub sample: u8,
    /// Its share of the vertex's light.
    pub weight: f32,
}

impl GroupStencil {
    /// Vertices of the group.
    pub fn vertices(&self) -> usize {
        self.starts.len().saturating_sub(1)
    }

    /// Vertex `v`'s terms.
    pub fn terms_of(&self, v: usize) -> &[StencilTerm] {
        &self.terms[self.starts[v] as usize..self.starts[v + 1] as usize]
    }
}

/// The stencil of the bake of `mesh` (see `Stencil`).
pub fn stencil(mesh: &Mesh, material_of_face: &dyn Fn(u32) -> MaterialId) -> Stencil {
    let mut visits: Vec<Vec<(u32, StencilTerm)>> = Vec::new();
    let out = walk(mesh, material_of_face, &mut |g, v, ei, sample| {
        if visits.len() <= g {
            visits.resize(g + 1, Vec::new());
        }
        visits[g].push((
            v,
            StencilTerm {
                element: ei as u32,
                sample: sample as u8,
                weight: mesh.elements[ei].area_m2 as f32,
            },
        ));
    });
    visits.resize(out.len(), Vec::new());
    let groups = out
        .iter()
        .zip(visits)
        .map(|(group, mut visits)| {
            visits.sort_by_key(|&(v, _)| v);
            let mut starts = Vec::with_capacity(group.positions.len() + 1);
            let mut terms: Vec<StencilTerm> = Vec::with_capacity(visits.len());
            let mut k = 0;
            for v in 0..group.positions.len() as u32 {
                starts.push(terms.len() as u32);
                let first = terms.len();
                while k < visits.len() && visits[k].0 == v {
                    terms.push(visits[k].1);
                    k += 1;
                }
                let total: f32 = terms[first..].iter().map(|t| t.weight).sum();
                for t in &mut terms[first..] {
                    t.weight /= total.max(f32::MIN_POSITIVE);
                }
            }
            starts.push(terms.len() as u32);
            GroupStencil { starts, terms }
        })
        .collect();
    Stencil { groups }
}

/// The output triangles of `mesh`, one group per material (positions, indices and material
/// only), calling `visit(group, vertex, element, sample)` for every element sample that a
/// vertex takes its light from. Each element becomes one triangle, or a fan around its
/// centroid through a finer neighbour's edge points (see the module's documentation).
// Long: one pass over the elements whose fans, edge points and callbacks share the welded corner map.
fn walk(
    mesh: &Mesh,
    material_of_face: &dyn Fn(u32) -> MaterialId,
    visit: &mut dyn FnMut(usize, u32, usize, usize),
) -> Vec<BakedGroup> {
    let region_of = |e: &crate::radiosity::mesh::Element| mesh.faces[e.face as usize].region;
    let corners = corner_keys(mesh);
    let mut groups: HashMap<u32, usize> = HashMap::new();
    let mut out: Vec<BakedGroup> = Vec::new();
    let mut vertex_of: Vec<HashMap<(u32, [i64; 3]), u32>> = Vec::new();
    let mut ring: Vec<(DVec3, Option<usize>)> = Vec::with_capacity(16);
    for (ei, e) in mesh.elements.iter().enumerate() {
        let region = region_of(e);
        let material = material_of_face(e.face).0;
        let g = *groups.entry(material).or_insert_with(|| {
            out.push(BakedGroup {
                material,
                ..Default::default()
            });
            vertex_of.push(HashMap::new());
            out.len() - 1
        });
        // The element's ring: corners (direct sample index 0..2), first-level edge midpoints
        // (index 3..5) and deeper edge points (no own sample).
        ring.clear();
        for k in 0..3 {
            let (a, b) = (e.corners[k], e.corners[(k + 1) % 3]);
            ring.push((a, Some(k)));
            edge_points(
                &RegionCorners {
                    mesh,
                    corners: &corners,
                    region,
                },
                a,
                b,
                Some(3 + k),
                0,
                &mut ring,
            );
        }
        let group = &mut out[g];
        let indices: Vec<u32> = ring
            .iter()
            .map(|&(p, sample)| {
                let key = (region, mesh.weld_key(p));
                let index = *vertex_of[g].entry(key).or_insert_with(|| {
                    group.positions.push(p.as_vec3().to_array());
                    group.positions.len() as u32 - 1
                });
                if let Some(s) = sample {
                    visit(g, index, ei, s);
                }
                index
            })
            .collect();
        if indices.len() == 3 {
            group.indices.extend_from_slice(&indices);
        } else {
            group.positions.push(e.centroid.as_vec3().to_array());
            let centre = group.positions.len() as u32 - 1;
            visit(g, centre, ei, 6);
            for k in 0..indices.len() {
                group.indices.extend_from_slice(&[
                    centre,
                    indices[k],
                    indices[(k + 1) % indices.len()],
                ]);
            }
        }
    }
    out
}

/// Every element corner, per smoothing region: the candidates for T-junction points.
fn corner_keys(mesh: &Mesh) -> HashSet<(u32, [i64; 3])> {
    // Grown as it fills: there are about as many distinct corners as baked vertices, two thirds
    // of the elements, and a table sized for two an element was 500 MB on the million-triangle
    // block, the bake's peak.
    let mut corners = HashSet::new();
    for e in &mesh.elements {
        for c in e.corners {
            corners.insert((mesh.faces[e.face as usize].region, mesh.weld_key(c)));
        }
    }
    corners
}

/// Resolve the accumulators into per-vertex values. A vertex that only deeper neighbours touch
/// always got their samples; one with no sample at all (cannot happen for corners) would stay
/// black.
fn resolve(out: &mut [BakedGroup], acc: Vec<Vec<Accumulator>>) {
    for (group, mut acc) in out.iter_mut().zip(acc) {
        acc.resize(group.positions.len(), Accumulator::default());
        group.luminance = Vec::with_capacity(acc.len());
        group.illuminance = Vec::with_capacity(acc.len());
        group.normals = Vec::with_capacity(acc.len());
        for a in acc {
            let w = a.weight.max(f64::MIN_POSITIVE);
            group.luminance.push((a.luminance / w).as_vec3().to_array());
            group.illuminance.push((a.illuminance / w) as f32);
            group
                .normals
                .push(a.normal.normalize_or_zero().as_vec3().to_array());
        }
    }
}

/// The element corners of one smoothing region, welded (`Mesh::weld_key`), which an edge's
/// finer neighbours are found among.
struct RegionCorners<'a> {
    mesh: &'a Mesh,
    corners: &'a HashSet<(u32, [i64; 3])>,
    region: u32,
}

/// Points of a finer neighbour on edge `a`-`b`, in order from `a`, by recursive midpoints.
fn edge_points(
    c: &RegionCorners,
    a: DVec3,
    b: DVec3,
    sample: Option<usize>,
    depth: u32,
    ring: &mut Vec<(DVec3, Option<usize>)>,
) {
    let (mesh, corners, region) = (c.mesh, c.corners, c.region);
    // An edge no longer than the weld grid has no points between its ends.
    if depth > 20 || (b - a).length() <= 2.0 * mesh.weld_m {
        return;
    }
    let m = a * 0.5 + b * 0.5;
    if !corners.contains(&(region, mesh.weld_key(m))) {
        return;
    }
    edge_points(c, a, m, None, depth + 1, ring);
    ring.push((m, sample));
    edge_points(c, m, b, None, depth + 1, ring);
}

/// Area-weighted statistics of the baked illuminance, integrating the linear interpolation
/// over each triangle (what a viewer shows).
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct IlluminanceSummary {
    /// Baked area, m2.
    pub area_m2: f64,
    /// Area-weighted mean illuminance, lux.
    pub mean_lux: f64,
    /// Least illuminance at a vertex, lux.
    pub min_lux: f64,
    /// Largest illuminance at a vertex, lux.
    pub max_lux: f64,
}

/// Summary of one group's `_ILLUMINANCE`.
pub fn summarise(
    positions: &[[f32; 3]],
    illuminance: &[f32],
    indices: &[u32],
) -> IlluminanceSummary {
    let mut area = 0.0;
    let mut integral = 0.0;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for t in indices.chunks_exact(3) {
        let p: [DVec3; 3] =
            [0, 1, 2].map(|k| DVec3::from(positions[t[k] as usize].map(|c| c as f64)));
        let a = crate::math::triangle_area(p[0], p[1], p[2]);
        let e: [f64; 3] = [0, 1, 2].map(|k| illuminance[t[k] as usize] as f64);
        area += a;
        integral += a * (e[0] + e[1] + e[2]) / 3.0;
        for v in e {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    IlluminanceSummary {
        area_m2: area,
        mean_lux: if area > 0.0 { integral / area } else { 0.0 },
        min_lux: if lo.is_finite() { lo } else { 0.0 },
        max_lux: if hi.is_finite() { hi } else { 0.0 },
    }
}

/// The summary of several groups' summaries together (area-weighted mean, overall extremes).
pub fn combine(summaries: &[IlluminanceSummary]) -> IlluminanceSummary {
    let (mut area, mut integral, mut lo, mut hi) = (0.0, 0.0, f64::INFINITY, f64::NEG_INFINITY);
    for s in summaries {
        area += s.area_m2;
        integral += s.area_m2 * s.mean_lux;
        lo = lo.min(s.min_lux);
        hi = hi.max(s.max_lux);
    }
    IlluminanceSummary {
        area_m2: area,
        mean_lux: if area > 0.0 { integral / area } else { 0.0 },
        min_lux: if lo.is_finite() { lo } else { 0.0 },
        max_lux: if hi.is_finite() { hi } else { 0.0 },
    }
}

impl Baked {
    /// The illuminance summary of every group together.
    pub fn summary(&self) -> IlluminanceSummary {
        let groups: Vec<IlluminanceSummary> = self
            .groups
            .iter()
            .map(|g| summarise(&g.positions, &g.illuminance, &g.indices))
            .collect();
        combine(&groups)
    }
}

/// Display colours in [0, 1] for `COLOR_0`: luminance scaled so that the scene's log-average
/// luminance maps to middle grey 0.18, then Reinhard's global operator `c / (1 + c)` per
/// channel (Reinhard et al. 2002, "Photographic Tone Reproduction"). Returns the colours per
/// group and the scale used (1 / (cd/m2)).
pub fn display_colors(baked: &Baked) -> (Vec<Vec<[f32; 3]>>, f64) {
    let scale = display_exposure(baked.groups.iter().flat_map(|g| {
        g.luminance
            .iter()
            .map(|l| luminance(DVec3::from(l.map(|c| c as f64))))
    }));
    let colors = baked
        .groups
        .iter()
        .map(|g| {
            g.luminance
                .iter()
                .map(|l| l.map(|c| display_value(c as f64, scale) as f32))
                .collect()
        })
        .collect();
    (colors, scale)
}

/// The display colours' exposure, 1 / (cd/m2): middle grey 0.18 over the log-average of the
/// photometric luminances `y` (see `display_colors`).
pub fn display_exposure(y: impl Iterator<Item = f64>) -> f64 {
    let (mut log_sum, mut count) = (0.0, 0usize);
    for y in y {
        log_sum += (y.max(0.0) + 1e-4).ln();
        count += 1;
    }
    let log_average = if count > 0 {
        (log_sum / count as f64).exp()
    } else {
        1.0
    };
    0.18 / log_average.max(1e-9)
}

/// One channel's display value in [0, 1]: Reinhard's `c / (1 + c)` of `luminance x scale`.
pub fn display_value(luminance: f64, scale: f64) -> f64 {
    let v = luminance * scale;
    (v / (1.0 + v)).clamp(0.0, 1.0)
}
