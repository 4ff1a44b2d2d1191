//! Element radiosity to per-vertex values on a crack-free output mesh.
//!
//! Each element becomes one output triangle, or, where a neighbour in the same smoothing region
//! was subdivided further (a T-junction), a fan around its centroid through the neighbour's
//! edge points, so that both sides share those vertices and the interpolated light has no seam.
//! Vertices are shared only within a smoothing region (one material, no crease) and on one side
//! of the discontinuity lines through them (`Mesh::side_of`), so light is never averaged across
//! creases, material boundaries, contacts or shadow lines, closed or open.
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
    /// The vertex's footing: area-weighted material and light, and its largest element.
    reflectance: Rgb,
    emission: Rgb,
    light: Rgb,
    largest: (f64, u32),
    /// From elements that touch the vertex without a sample of their own there (a finer
    /// neighbour's edge point): used only when no element has one.
    fallback: Option<(u32, Rgb)>,
}

/// What a baked vertex stands on, for reading it (`radiosity::display`): the element it is
/// read on (the largest of its side), and the area-weighted reflectance, emission and
/// illuminance of the elements around it (lux per channel, the element solution's).
#[derive(Debug, Clone, Copy, Default)]
pub struct Footing {
    /// The element, an index into `Mesh::elements`.
    pub element: u32,
    /// Diffuse reflectance, per channel.
    pub reflectance: [f32; 3],
    /// Emitted luminance, cd/m2 per channel.
    pub emission: [f32; 3],
    /// Illuminance from the element solution, lux per channel: its colour is the vertex's.
    pub light: [f32; 3],
}

/// Per baked group: each vertex's footing and each triangle's element.
#[derive(Debug, Clone, Default)]
pub struct Footings {
    /// Per group, one a vertex.
    pub vertices: Vec<Vec<Footing>>,
    /// Per group, one a triangle: the element it lies in.
    pub triangles: Vec<Vec<u32>>,
}

/// Build the baked mesh: the output triangles (`walk`) with every vertex's light, the
/// area-weighted mean of its elements' samples (direct at the sample point plus the element's
/// inter-reflected light).
// Long: one accumulation over the walk's visits, the footing gathered with the light.
pub fn bake(
    mesh: &Mesh,
    material_of_face: &dyn Fn(u32) -> MaterialId,
    light: &ElementLight,
) -> (Baked, Footings) {
    let mut acc: Vec<Vec<Accumulator>> = Vec::new();
    // `walk` visits one element's samples together: its 7 direct samples are gathered once.
    let mut current: Option<(usize, [Rgb; 7])> = None;
    let (mut out, triangles) = walk(mesh, material_of_face, &mut |g, v, ei, sample| {
        let e = &mesh.elements[ei];
        let direct = match current {
            Some((i, d)) if i == ei => d,
            _ => {
                let d = light.direct.of(ei);
                current = Some((ei, d));
                d
            }
        };
        let emission = emission_of(e, light.emitting);
        if acc.len() <= g {
            acc.resize(g + 1, Vec::new());
        }
        let group = &mut acc[g];
        if group.len() <= v as usize {
            group.resize(v as usize + 1, Accumulator::default());
        }
        let a = &mut group[v as usize];
        let Some(sample) = sample else {
            if a.fallback.is_none() {
                a.fallback = Some((ei as u32, direct[6] + light.indirect[ei]));
            }
            return;
        };
        let e_total = direct[sample] + light.indirect[ei];
        let w = e.area_m2;
        a.weight += w;
        a.luminance += (emission + e.reflectance * e_total / std::f64::consts::PI) * w;
        a.illuminance += luminance(e_total) * w;
        a.normal += e.normal * w;
        a.reflectance += e.reflectance * w;
        a.emission += emission * w;
        a.light += e_total * w;
        if w > a.largest.0 {
            a.largest = (w, ei as u32);
        }
    });
    acc.resize(out.len(), Vec::new());
    let vertices = resolve(mesh, &mut out, acc, light.emitting);
    (
        Baked {
            groups: out,
            light_groups: Vec::new(),
            channels: Vec::new(),
        },
        Footings {
            vertices,
            triangles,
        },
    )
}

/// Element `e`'s emitted luminance, cd/m2 per channel: none when its face does not emit in the
/// light group baked (`emitting`, by face).
fn emission_of(e: &crate::radiosity::mesh::Element, emitting: Option<&[bool]>) -> Rgb {
    match emitting {
        Some(emits) if !emits[e.face as usize] => Rgb::ZERO,
        _ => e.emission,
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
    let (out, _) = walk(mesh, material_of_face, &mut |g, v, ei, sample| {
        // A finer neighbour's edge point takes the element's centroid sample when none of
        // its elements has one there (`bake` does the same).
        let (sample, weight) = match sample {
            Some(s) => (s, mesh.elements[ei].area_m2 as f32),
            None => (6, 0.0),
        };
        if visits.len() <= g {
            visits.resize(g + 1, Vec::new());
        }
        visits[g].push((
            v,
            StencilTerm {
                element: ei as u32,
                sample: sample as u8,
                weight,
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
                if total > 0.0 {
                    let sampled: Vec<StencilTerm> =
                        terms.drain(first..).filter(|t| t.weight > 0.0).collect();
                    terms.extend(sampled);
                    for t in &mut terms[first..] {
                        t.weight /= total;
                    }
                } else if terms.len() > first {
                    // Only finer neighbours' edge points: the first element's centroid.
                    terms.truncate(first + 1);
                    terms[first].weight = 1.0;
                }
            }
            starts.push(terms.len() as u32);
            GroupStencil { starts, terms }
        })
        .collect();
    Stencil { groups }
}

/// The output triangles of `mesh`, one group per material (positions, indices and material
/// only), and the element of each triangle; calling `visit(group, vertex, element, sample)`
/// for every element sample that a vertex takes its light from (`None`: the element touches
/// the vertex, a finer neighbour's edge point, without a sample there). Each element becomes
/// one triangle, or a fan around its centroid through a finer neighbour's edge points (see the
/// module's documentation).
// Long: one pass over the elements whose fans, edge points and callbacks share the welded corner map.
fn walk(
    mesh: &Mesh,
    material_of_face: &dyn Fn(u32) -> MaterialId,
    visit: &mut dyn FnMut(usize, u32, usize, Option<usize>),
) -> (Vec<BakedGroup>, Vec<Vec<u32>>) {
    let region_of = |e: &crate::radiosity::mesh::Element| mesh.faces[e.face as usize].region;
    let corners = corner_keys(mesh);
    let mut groups: HashMap<u32, usize> = HashMap::new();
    let mut out: Vec<BakedGroup> = Vec::new();
    let mut triangles: Vec<Vec<u32>> = Vec::new();
    let mut vertex_of: Vec<HashMap<VertexKey, u32>> = Vec::new();
    let mut ring: Vec<RingPoint> = Vec::with_capacity(16);
    for (ei, e) in mesh.elements.iter().enumerate() {
        let region = region_of(e);
        let material = material_of_face(e.face).0;
        let g = *groups.entry(material).or_insert_with(|| {
            out.push(BakedGroup {
                material,
                ..Default::default()
            });
            vertex_of.push(HashMap::new());
            triangles.push(Vec::new());
            out.len() - 1
        });
        // The element's ring: corners (direct sample index 0..2), first-level edge midpoints
        // (index 3..5) and deeper edge points (no own sample).
        ring.clear();
        let bary = mesh.nodes[e.node as usize].bary;
        for k in 0..3 {
            let (a, b) = (e.corners[k], e.corners[(k + 1) % 3]);
            ring.push(RingPoint {
                point: a,
                place: bary[k],
                sample: Some(k),
            });
            let edge = EdgeRun {
                a: (a, bary[k]),
                b: (b, bary[(k + 1) % 3]),
                sample: Some(3 + k),
            };
            let region_corners = RegionCorners {
                mesh,
                corners: &corners,
                region,
            };
            edge_points(&region_corners, edge, 0, &mut ring);
        }
        let group = &mut out[g];
        let indices: Vec<u32> = ring
            .iter()
            .map(|r| {
                let key = (
                    region,
                    mesh.weld_key(r.point),
                    mesh.side_of(e.face, r.place),
                );
                let index = *vertex_of[g].entry(key).or_insert_with(|| {
                    group.positions.push(r.point.as_vec3().to_array());
                    group.positions.len() as u32 - 1
                });
                visit(g, index, ei, r.sample);
                index
            })
            .collect();
        if indices.len() == 3 {
            group.indices.extend_from_slice(&indices);
            triangles[g].push(ei as u32);
        } else {
            group.positions.push(e.centroid.as_vec3().to_array());
            let centre = group.positions.len() as u32 - 1;
            visit(g, centre, ei, Some(6));
            for k in 0..indices.len() {
                group.indices.extend_from_slice(&[
                    centre,
                    indices[k],
                    indices[(k + 1) % indices.len()],
                ]);
                triangles[g].push(ei as u32);
            }
        }
    }
    (out, triangles)
}

/// A baked vertex's identity: its smoothing region, welded place and side (`Mesh::side_of`).
type VertexKey = (u32, [i64; 3], u32);

/// A point of an element's ring: where, its place in the face (barycentric), and which of the
/// element's 7 samples it is (`None`: a finer neighbour's edge point).
#[derive(Clone, Copy)]
struct RingPoint {
    point: DVec3,
    place: glam::DVec2,
    sample: Option<usize>,
}

/// An element edge from `a` to `b` (each a point and its place in the face), and the sample of
/// its midpoint.
#[derive(Clone, Copy)]
struct EdgeRun {
    a: (DVec3, glam::DVec2),
    b: (DVec3, glam::DVec2),
    sample: Option<usize>,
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

/// Resolve the accumulators into per-vertex values and footings. A vertex that only finer
/// neighbours' edge points make (across a discontinuity line from them) takes the light of
/// the element whose edge it is on, at its centroid.
fn resolve(
    mesh: &Mesh,
    out: &mut [BakedGroup],
    acc: Vec<Vec<Accumulator>>,
    emitting: Option<&[bool]>,
) -> Vec<Vec<Footing>> {
    let f32s = |c: Rgb| c.as_vec3().to_array();
    let mut footings = Vec::with_capacity(out.len());
    for (group, mut acc) in out.iter_mut().zip(acc) {
        acc.resize(group.positions.len(), Accumulator::default());
        group.luminance = Vec::with_capacity(acc.len());
        group.illuminance = Vec::with_capacity(acc.len());
        group.normals = Vec::with_capacity(acc.len());
        let mut footing = Vec::with_capacity(acc.len());
        for mut a in acc {
            if a.weight <= 0.0 {
                if let Some((ei, light)) = a.fallback {
                    let e = &mesh.elements[ei as usize];
                    let emission = emission_of(e, emitting);
                    a = Accumulator {
                        weight: 1.0,
                        luminance: emission + e.reflectance * light / std::f64::consts::PI,
                        illuminance: luminance(light),
                        normal: e.normal,
                        reflectance: e.reflectance,
                        emission,
                        light,
                        largest: (1.0, ei),
                        fallback: None,
                    };
                }
            }
            let w = a.weight.max(f64::MIN_POSITIVE);
            group.luminance.push(f32s(a.luminance / w));
            group.illuminance.push((a.illuminance / w) as f32);
            group
                .normals
                .push(a.normal.normalize_or_zero().as_vec3().to_array());
            footing.push(Footing {
                element: a.largest.1,
                reflectance: f32s(a.reflectance / w),
                emission: f32s(a.emission / w),
                light: f32s(a.light / w),
            });
        }
        footings.push(footing);
    }
    footings
}

/// The element corners of one smoothing region, welded (`Mesh::weld_key`), which an edge's
/// finer neighbours are found among.
struct RegionCorners<'a> {
    mesh: &'a Mesh,
    corners: &'a HashSet<(u32, [i64; 3])>,
    region: u32,
}

/// Points of a finer neighbour on the edge, in order from its start, by recursive midpoints.
fn edge_points(c: &RegionCorners, edge: EdgeRun, depth: u32, ring: &mut Vec<RingPoint>) {
    let (mesh, corners, region) = (c.mesh, c.corners, c.region);
    let ((a, qa), (b, qb)) = (edge.a, edge.b);
    // An edge no longer than the weld grid has no points between its ends.
    if depth > 20 || (b - a).length() <= 2.0 * mesh.weld_m {
        return;
    }
    let (m, qm) = (a * 0.5 + b * 0.5, qa * 0.5 + qb * 0.5);
    if !corners.contains(&(region, mesh.weld_key(m))) {
        return;
    }
    let half = |a, b, sample| EdgeRun { a, b, sample };
    edge_points(c, half((a, qa), (m, qm), None), depth + 1, ring);
    ring.push(RingPoint {
        point: m,
        place: qm,
        sample: edge.sample,
    });
    edge_points(c, half((m, qm), (b, qb), None), depth + 1, ring);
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
