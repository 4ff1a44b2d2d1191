//! The display mesh: what a viewer of the baked file interpolates, made of readings.
//!
//! The solve's elements stay as they are; the baked triangles (`radiosity::bake`) start from
//! them, and then every vertex is a point reading through the sensors' path
//! (`sensors::gather_with`: the direct light evaluated at the point, the inter-reflected light
//! gathered from the solved elements with the final gather near surfaces, shared between
//! nearby vertices by irradiance caching where Ward's test says it is safe), taken a hair
//! inside the element it stands on with that element's normal (`place`).
//!
//! Then the mesh is refined a posteriori, in passes: an edge is tested where the light may
//! bend along it, that is where it is longer than `REACH_SHARE` of the harmonic distance of the
//! surroundings at one of its ends (Ward, Rubinstein and Clear 1988: inter-reflected light
//! changes by its own size over that distance) or where its ends differ by more than the
//! tolerance. A tested edge is read at its midpoint and split where the reading differs from
//! what linear interpolation shows there by more than the tolerance (relative, with a floor of
//! `FLOOR_SHARE` of the mean reading) plus twice the readings' noise. Splits are longest-edge
//! bisections (Rivara 1984), closed so that the mesh stays conforming: a triangle with a split
//! edge also splits its longest, and an edge splits in every triangle that has it, in every
//! material and region. The midpoint readings become the new vertices' values. The passes end
//! when no edge needs a split, at the vertex budget (the splits with the largest excess go
//! first) or after `DisplaySettings::passes`; the report says which.
//!
//! Each vertex keeps its side of every discontinuity line (`Mesh::side_of`): vertices on the two
//! sides of a contact or shadow line are read apart, open lines included. A reading is lux; its
//! colour is the element solution's at the vertex (the chromaticity of inter-reflected light
//! changes slowly), so that `COLOR_0`'s luminance is `L_em + rho E / pi` of the reading. Light
//! groups' shares keep their ratios and are scaled to sum to the reading.

use crate::math::{luminance, DVec3, Rgb};
use crate::radiosity::bake::{Baked, BakedGroup, Footing, Footings};
use crate::radiosity::mesh::{EdgeKey, Mesh};
use crate::radiosity::refine::sample_place;
use crate::radiosity::sensors::{self, Lighting, Reading, Sensor};
use std::collections::{HashMap, HashSet};

/// What the display mesh is asked for.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct DisplaySettings {
    /// Whether the vertices are read at all (off: the element solution's values at the
    /// element mesh's vertices, as `radiosity::bake` makes them).
    pub read: bool,
    /// Largest difference, relative, between a reading and what interpolation shows there
    /// before an edge splits (0: vertices are read, nothing is refined).
    pub tolerance: f64,
    /// The most vertices the display mesh may have, as a multiple of the element mesh's (at
    /// least 1).
    pub vertex_budget: f64,
    /// Refinement passes at most (each may split an edge once).
    pub passes: u32,
    /// Gather rays per vertex reading.
    pub rays: u32,
    /// Ward's accuracy within which vertices share their inter-reflected light (0: each its
    /// own gather).
    pub reuse: f64,
}

/// An edge is tested when it is longer than this share of the harmonic distance of the
/// surroundings at one of its ends.
const REACH_SHARE: f64 = 0.5;

/// Below this share of the mean reading an error counts against the floor, not the value: a
/// few lux in deep shadow are invisible beside the room.
const FLOOR_SHARE: f64 = 0.01;

/// A vertex is read this share of the way from it to its element's centroid: on a contact line
/// the limit from the element's own side, where a point on the line itself would see through
/// the surface touching it (measured on the Radiance office: the viewer's largest error 450%
/// at the line, 45-50% inset by 0.02-0.1).
const INSET_SHARE: f64 = 0.05;

/// What the display mesh did.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize, PartialEq)]
pub struct DisplayReport {
    /// The tolerance it was asked for.
    pub tolerance: f64,
    /// Vertices of the element mesh's triangles.
    pub base_vertices: usize,
    /// Vertices of the display mesh.
    pub vertices: usize,
    /// Its largest allowed.
    pub vertex_budget: usize,
    /// Point readings taken (vertices and tested midpoints).
    pub readings: usize,
    /// Vertices that keep the element solution's value (on glazing, or covered by a coplanar
    /// surface).
    pub unread_vertices: usize,
    /// Edges tested and edges split, over all passes.
    pub tested_edges: usize,
    /// Edges split.
    pub split_edges: usize,
    /// Passes run.
    pub passes: u32,
    /// Why the refinement ended: `tolerance met`, `vertex budget`, `passes`, or `off` (not
    /// refined; with `readings` 0, not read either).
    pub stopped: String,
    /// Rays cast.
    pub rays: u64,
}

/// What the readings gather from: the lighting (with its key), the mesh, and which faces are
/// glazing (read as their elements say).
pub struct Reader<'a> {
    /// The solved light, keyed apart from the sensors'.
    pub lighting: Lighting<'a>,
    /// Faces that are glazing.
    pub glazing_face: &'a [bool],
    /// The seed.
    pub seed: u64,
}

/// Where each vertex added by the display mesh came from: per group, `(a, b)` for the `k`-th
/// vertex after the element mesh's (the midpoint of `a` and `b`), so that values on the
/// element mesh's vertices carry over (`radiosity::bake::Stencil`).
#[derive(Debug, Clone, Default)]
pub struct Lineage {
    /// Per group: the parents of each added vertex, in order.
    pub parents: Vec<Vec<(u32, u32)>>,
}

/// A vertex of the display mesh while it is made.
#[derive(Clone, Copy)]
struct Value {
    lux: f64,
    noise: f64,
    reach: f64,
    read: bool,
}

/// Read every vertex of `baked` and refine its triangles where interpolation is wrong (see the
/// module's documentation). `footings` are `radiosity::bake`'s for `baked`.
// Long: read the vertices, run the passes, store; each step a call, the state handed between.
pub fn refine(
    baked: &mut Baked,
    footings: Footings,
    reader: &Reader,
    settings: &DisplaySettings,
) -> (DisplayReport, Lineage) {
    let mesh = reader.lighting.mesh;
    let base: Vec<usize> = baked.groups.iter().map(|g| g.positions.len()).collect();
    let total: usize = base.iter().sum();
    let mut report = DisplayReport {
        tolerance: settings.tolerance,
        base_vertices: total,
        vertex_budget: (total as f64 * settings.vertex_budget.max(1.0)).round() as usize,
        ..Default::default()
    };
    let mut lineage = Lineage {
        parents: vec![Vec::new(); base.len()],
    };
    if !settings.read {
        report.vertices = total;
        report.vertex_budget = total;
        report.stopped = "off".into();
        return (report, lineage);
    }
    let Footings {
        vertices: mut footing,
        triangles: mut element_of,
    } = footings;
    let mut work = Work {
        reader,
        settings,
        report: &mut report,
        next_key: 0,
    };
    // Every vertex of every group in one set of readings, so that irradiance caching shares
    // records across materials.
    let points: Vec<(DVec3, Footing)> = baked
        .groups
        .iter()
        .zip(&footing)
        .flat_map(|(group, footing)| {
            (0..group.positions.len()).map(move |v| (position(group, v as u32), footing[v]))
        })
        .collect();
    let mut first = work.read(mesh, &points).into_iter();
    let mut values: Vec<Vec<Value>> = baked
        .groups
        .iter()
        .map(|group| {
            let element_value = |e: f32| Value {
                lux: e as f64,
                noise: 0.0,
                reach: 0.0,
                read: false,
            };
            let mut read = |&e: &f32| first.next().flatten().unwrap_or(element_value(e));
            group.illuminance.iter().map(&mut read).collect()
        })
        .collect();
    work.report.stopped = if settings.tolerance > 0.0 && settings.passes > 0 {
        "passes".into()
    } else {
        "off".into()
    };
    for _ in 0..settings.passes {
        if settings.tolerance <= 0.0 {
            break;
        }
        let mesh_state = State {
            groups: &mut baked.groups,
            values: &mut values,
            footing: &mut footing,
            element_of: &mut element_of,
            lineage: &mut lineage,
        };
        work.report.passes += 1;
        match work.pass(mesh, mesh_state) {
            Pass::Split => {}
            Pass::Done => {
                work.report.stopped = "tolerance met".into();
                break;
            }
            Pass::Budget => {
                work.report.stopped = "vertex budget".into();
                break;
            }
        }
    }
    report.vertices = baked.groups.iter().map(|g| g.positions.len()).sum();
    report.unread_vertices = values.iter().flatten().filter(|v| !v.read).count();
    store(baked, &values, &footing);
    (report, lineage)
}

/// The state a pass changes: the groups' triangles and vertices and what each vertex holds.
struct State<'a> {
    groups: &'a mut [BakedGroup],
    values: &'a mut [Vec<Value>],
    footing: &'a mut [Vec<Footing>],
    element_of: &'a mut [Vec<u32>],
    lineage: &'a mut Lineage,
}

/// How a pass ended.
enum Pass {
    /// Edges were split; another pass may find more.
    Split,
    /// No edge needs a split.
    Done,
    /// The vertex budget stopped it.
    Budget,
}

/// One run of the refinement: the reader, its settings and the report it fills.
struct Work<'a> {
    reader: &'a Reader<'a>,
    settings: &'a DisplaySettings,
    report: &'a mut DisplayReport,
    /// The next reading's key, so that no two readings share random numbers.
    next_key: u64,
}

/// A side's edge: its group and its two vertices, the lesser first.
type SideEdge = (usize, u32, u32);

impl Work<'_> {
    /// Readings at `points` (each a position and the footing it is read on); `None` where a
    /// point is not read (glazing, covered).
    fn read(&mut self, mesh: &Mesh, points: &[(DVec3, Footing)]) -> Vec<Option<Value>> {
        let vis = self.reader.lighting.visibility;
        let placed: Vec<Option<Sensor>> = points
            .iter()
            .map(|&(p, f)| place(mesh, vis, self.reader.glazing_face, p, f.element))
            .collect();
        let sensors: Vec<Sensor> = placed.iter().flatten().copied().collect();
        let mut lighting = self.reader.lighting;
        lighting.key ^= 0xD15A_0000_0000_0000 ^ self.next_key.wrapping_mul(0x9E37_79B9_7F4A_7C15);
        self.next_key += 1;
        let readings = sensors::gather_with(
            &sensors,
            &lighting,
            self.settings.rays,
            self.reader.seed ^ 0xD15A,
            self.settings.reuse,
        );
        self.report.rays += readings.rays;
        self.report.readings += sensors.len();
        let mut values = readings.values.iter();
        placed
            .iter()
            .map(|s| {
                s.and_then(|_| values.next()).map(|r: &Reading| Value {
                    lux: r.illuminance_lux,
                    noise: r.indirect_standard_error_lux,
                    reach: r.harmonic_distance_m,
                    read: true,
                })
            })
            .collect()
    }

    /// One refinement pass (see the module's documentation).
    // Long: test, read, close and split in order, over the state they share.
    fn pass(&mut self, mesh: &Mesh, s: State) -> Pass {
        let tolerance = self.settings.tolerance;
        let (mean, count) = s
            .values
            .iter()
            .flatten()
            .fold((0.0, 0usize), |(m, n), v| (m + v.lux, n + 1));
        let floor = FLOOR_SHARE * mean / count.max(1) as f64;
        // The edges to test, each once a side, with the triangle whose element it is read on.
        let mut tested: HashMap<SideEdge, u32> = HashMap::new();
        for (g, group) in s.groups.iter().enumerate() {
            for (t, tri) in group.indices.chunks_exact(3).enumerate() {
                for k in 0..3 {
                    let (a, b) = ordered(tri[k], tri[(k + 1) % 3]);
                    let (va, vb) = (s.values[g][a as usize], s.values[g][b as usize]);
                    if !(va.read && vb.read) {
                        continue;
                    }
                    let length = (position(group, a) - position(group, b)).length();
                    if length <= 4.0 * mesh.weld_m {
                        continue;
                    }
                    let near = length > REACH_SHARE * va.reach.min(vb.reach);
                    let differ =
                        (va.lux - vb.lux).abs() > tolerance * va.lux.max(vb.lux).max(floor);
                    if near || differ {
                        tested.entry((g, a, b)).or_insert(t as u32);
                    }
                }
            }
        }
        let mut tested: Vec<(SideEdge, u32)> = tested.into_iter().collect();
        tested.sort_unstable();
        self.report.tested_edges += tested.len();
        let points: Vec<(DVec3, Footing)> = tested
            .iter()
            .map(|&((g, a, b), t)| {
                let group = &s.groups[g];
                let element = s.element_of[g][t as usize];
                (
                    (position(group, a) + position(group, b)) * 0.5,
                    midpoint_footing(&s.footing[g], a, b, element),
                )
            })
            .collect();
        let read = self.read(mesh, &points);
        // The midpoints that miss, with how far past the tolerance, largest first.
        let mut misses: Vec<(f64, SideEdge, Value)> = Vec::new();
        let mut known: HashMap<SideEdge, Value> = HashMap::new();
        for (&(edge, _), r) in tested.iter().zip(read) {
            let Some(m) = r else { continue };
            known.insert(edge, m);
            let (g, a, b) = edge;
            let (va, vb) = (s.values[g][a as usize], s.values[g][b as usize]);
            let shown = 0.5 * (va.lux + vb.lux);
            let noise = (m.noise.powi(2) + 0.25 * (va.noise.powi(2) + vb.noise.powi(2))).sqrt();
            let allowed = tolerance * m.lux.max(floor) + 2.0 * noise;
            let miss = (m.lux - shown).abs();
            if miss > allowed {
                misses.push((miss / allowed.max(f64::MIN_POSITIVE), edge, m));
            }
        }
        if misses.is_empty() {
            return Pass::Done;
        }
        misses.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let vertices: usize = s.groups.iter().map(|g| g.positions.len()).sum();
        // Each split adds about one vertex a side and the closure about as many again.
        let room = self.report.vertex_budget.saturating_sub(vertices) / 2;
        let over = misses.len() > room;
        misses.truncate(room);
        if misses.is_empty() {
            return Pass::Budget;
        }
        let mut marked: HashSet<EdgeKey> = misses
            .iter()
            .map(|&(_, (g, a, b), _)| geometric(mesh, &s.groups[g], a, b))
            .collect();
        close(mesh, s.groups, &mut marked);
        let split = self.split(mesh, s, &marked, known);
        self.report.split_edges += split;
        if over {
            Pass::Budget
        } else {
            Pass::Split
        }
    }

    /// Split every triangle along its marked edges (the closure holds: a triangle with a marked
    /// edge has its longest marked), reading the midpoints not read yet; the side edges split.
    // Long: new vertices made and read, then each triangle bisected, over the shared state.
    fn split(
        &mut self,
        mesh: &Mesh,
        s: State,
        marked: &HashSet<EdgeKey>,
        mut known: HashMap<SideEdge, Value>,
    ) -> usize {
        // The side edges to split, with the triangle that reads them.
        let mut sides: Vec<(SideEdge, u32)> = Vec::new();
        let mut seen: HashSet<SideEdge> = HashSet::new();
        for (g, group) in s.groups.iter().enumerate() {
            for (t, tri) in group.indices.chunks_exact(3).enumerate() {
                for k in 0..3 {
                    let (a, b) = ordered(tri[k], tri[(k + 1) % 3]);
                    if marked.contains(&geometric(mesh, group, a, b)) && seen.insert((g, a, b)) {
                        sides.push(((g, a, b), t as u32));
                    }
                }
            }
        }
        let footing_of = |s: &State, (g, a, b): SideEdge, t: u32| {
            midpoint_footing(&s.footing[g], a, b, s.element_of[g][t as usize])
        };
        let unknown: Vec<(SideEdge, u32)> = sides
            .iter()
            .filter(|(e, _)| !known.contains_key(e))
            .copied()
            .collect();
        let points: Vec<(DVec3, Footing)> = unknown
            .iter()
            .map(|&(e, t)| {
                let group = &s.groups[e.0];
                (
                    (position(group, e.1) + position(group, e.2)) * 0.5,
                    footing_of(&s, e, t),
                )
            })
            .collect();
        for (&(e, _), r) in unknown.iter().zip(self.read(mesh, &points)) {
            let (g, a, b) = e;
            let interpolated = Value {
                lux: 0.5 * (s.values[g][a as usize].lux + s.values[g][b as usize].lux),
                noise: 0.0,
                reach: s.values[g][a as usize]
                    .reach
                    .min(s.values[g][b as usize].reach),
                read: false,
            };
            known.insert(e, r.unwrap_or(interpolated));
        }
        let mut midpoint: HashMap<SideEdge, u32> = HashMap::new();
        for &(e, t) in &sides {
            let (g, a, b) = e;
            let f = footing_of(&s, e, t);
            let group = &mut s.groups[g];
            let v = add_vertex(group, a, b);
            s.values[g].push(known[&e]);
            s.footing[g].push(f);
            s.lineage.parents[g].push((a, b));
            midpoint.insert(e, v);
        }
        for (g, group) in s.groups.iter_mut().enumerate() {
            let old = std::mem::take(&mut group.indices);
            let elements = std::mem::take(&mut s.element_of[g]);
            for (tri, &element) in old.chunks_exact(3).zip(&elements) {
                let tri = [tri[0], tri[1], tri[2]];
                let mid = |k: usize| {
                    let (a, b) = ordered(tri[k], tri[(k + 1) % 3]);
                    midpoint.get(&(g, a, b)).copied()
                };
                bisect(group, tri, [mid(0), mid(1), mid(2)], |group, t| {
                    group.indices.extend_from_slice(&t);
                    s.element_of[g].push(element);
                });
            }
        }
        sides.len()
    }
}

/// Split triangle `tri` (corners in winding order) at the midpoints `mid[k]` of its edges `k`
/// (from corner `k` to `k + 1`) that have one: bisect the longest, then each half at the
/// others. Calls `emit` for each triangle made, in the same winding.
fn bisect(
    group: &mut BakedGroup,
    tri: [u32; 3],
    mid: [Option<u32>; 3],
    mut emit: impl FnMut(&mut BakedGroup, [u32; 3]),
) {
    if mid.iter().all(Option::is_none) {
        emit(group, tri);
        return;
    }
    let length = |k: usize| (position(group, tri[k]) - position(group, tri[(k + 1) % 3])).length();
    // The longest marked edge (the closure marks the longest edge of every split triangle).
    let k = (0..3)
        .filter(|&k| mid[k].is_some())
        .max_by(|&x, &y| length(x).total_cmp(&length(y)).then(y.cmp(&x)))
        .unwrap_or(0);
    let m = mid[k].unwrap_or(tri[k]);
    let (a, b, c) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
    // Halves (a, m, c) and (m, b, c); their edges c-a and b-c are edges k+2 and k+1.
    let (m_ca, m_bc) = (mid[(k + 2) % 3], mid[(k + 1) % 3]);
    match m_ca {
        Some(x) => {
            emit(group, [a, m, x]);
            emit(group, [x, m, c]);
        }
        None => emit(group, [a, m, c]),
    }
    match m_bc {
        Some(y) => {
            emit(group, [m, b, y]);
            emit(group, [m, y, c]);
        }
        None => emit(group, [m, b, c]),
    }
}

/// Mark the longest edge of every triangle with a marked edge, until nothing changes, so that
/// every split is a bisection of a longest edge (Rivara 1984) and no triangle is left with a
/// hanging midpoint.
fn close(mesh: &Mesh, groups: &[BakedGroup], marked: &mut HashSet<EdgeKey>) {
    loop {
        let mut added = 0;
        for group in groups {
            for tri in group.indices.chunks_exact(3) {
                let keys: [EdgeKey; 3] =
                    [0, 1, 2].map(|k| geometric(mesh, group, tri[k], tri[(k + 1) % 3]));
                if !keys.iter().any(|k| marked.contains(k)) {
                    continue;
                }
                let length = |k: usize| {
                    (position(group, tri[k]) - position(group, tri[(k + 1) % 3])).length()
                };
                let longest = (0..3)
                    .max_by(|&x, &y| length(x).total_cmp(&length(y)).then(y.cmp(&x)))
                    .unwrap_or(0);
                if marked.insert(keys[longest]) {
                    added += 1;
                }
            }
        }
        if added == 0 {
            return;
        }
    }
}

/// A new vertex at the midpoint of `a` and `b`: its position and normal (the ends' mean, as a
/// viewer's smooth shading has it); its light is set by `store`.
fn add_vertex(group: &mut BakedGroup, a: u32, b: u32) -> u32 {
    let p = (position(group, a) + position(group, b)) * 0.5;
    let n = (DVec3::from(group.normals[a as usize].map(f64::from))
        + DVec3::from(group.normals[b as usize].map(f64::from)))
    .normalize_or_zero();
    group.positions.push(p.as_vec3().to_array());
    group.normals.push(n.as_vec3().to_array());
    let mean = |x: [f32; 3], y: [f32; 3]| [0, 1, 2].map(|c| 0.5 * (x[c] + y[c]));
    group.luminance.push(mean(
        group.luminance[a as usize],
        group.luminance[b as usize],
    ));
    let e = 0.5 * (group.illuminance[a as usize] + group.illuminance[b as usize]);
    group.illuminance.push(e);
    for share in &mut group.shares {
        share.luminance.push(mean(
            share.luminance[a as usize],
            share.luminance[b as usize],
        ));
        let e = 0.5 * (share.illuminance[a as usize] + share.illuminance[b as usize]);
        share.illuminance.push(e);
    }
    group.positions.len() as u32 - 1
}

/// The footing of the midpoint of `a` and `b` read on `element`: the element, the ends' mean
/// material and colour.
fn midpoint_footing(footing: &[Footing], a: u32, b: u32, element: u32) -> Footing {
    let (x, y) = (footing[a as usize], footing[b as usize]);
    Footing {
        element,
        reflectance: mean(x.reflectance, y.reflectance),
        emission: mean(x.emission, y.emission),
        light: mean(x.light, y.light),
    }
}

/// Where a vertex at `p` on `element` is read: `INSET_SHARE` of the way to the element's
/// centroid, then a hair inside its face as the direct light's samples are
/// (`refine::sample_place`), facing the element's normal; `None` on glazing (whose light is
/// what its panes pass, counted where it lands) or where a coplanar surface covers it.
fn place(
    mesh: &Mesh,
    vis: &crate::radiosity::visibility::Visibility,
    glazing_face: &[bool],
    p: DVec3,
    element: u32,
) -> Option<Sensor> {
    let e = mesh.elements.get(element as usize)?;
    if glazing_face.get(e.face as usize).copied().unwrap_or(false) {
        return None;
    }
    let p = p + (e.centroid - p) * INSET_SHARE;
    let at = sample_place(mesh, vis, e.face, mesh.weld_key(p), p)?;
    Some(Sensor {
        position: at.point,
        direction: at.normal,
    })
}

/// Write the readings into the baked groups: `_ILLUMINANCE` the reading, the luminance from it
/// with the footing's material and colour, and the light groups' shares scaled to sum to it.
fn store(baked: &mut Baked, values: &[Vec<Value>], footing: &[Vec<Footing>]) {
    let rgb = |c: [f32; 3]| Rgb::new(c[0] as f64, c[1] as f64, c[2] as f64);
    for ((group, values), footing) in baked.groups.iter_mut().zip(values).zip(footing) {
        for (v, (value, f)) in values.iter().zip(footing).enumerate() {
            if !value.read {
                continue;
            }
            let colour = rgb(f.light);
            let y = luminance(colour);
            let light = if y > 1e-12 {
                colour * (value.lux / y)
            } else {
                Rgb::splat(value.lux)
            };
            let l = rgb(f.emission) + rgb(f.reflectance) * light / std::f64::consts::PI;
            group.luminance[v] = l.as_vec3().to_array();
            group.illuminance[v] = value.lux as f32;
            rescale_shares(group, v, value.lux, l);
        }
    }
}

/// Scale vertex `v`'s light-group shares so that they sum to its reading `lux` and luminance
/// `l`: each keeps its share of the illuminance, and the luminance's difference is spread by
/// the same shares.
fn rescale_shares(group: &mut BakedGroup, v: usize, lux: f64, l: Rgb) {
    if group.shares.is_empty() {
        return;
    }
    let sum: f64 = group.shares.iter().map(|s| s.illuminance[v] as f64).sum();
    let lum: Rgb = group
        .shares
        .iter()
        .map(|s| Rgb::from(s.luminance[v].map(f64::from)))
        .fold(Rgb::ZERO, |a, b| a + b);
    let count = group.shares.len() as f64;
    for s in &mut group.shares {
        let share = if sum > 0.0 {
            s.illuminance[v] as f64 / sum
        } else {
            1.0 / count
        };
        s.illuminance[v] = (lux * share) as f32;
        let own = Rgb::from(s.luminance[v].map(f64::from));
        s.luminance[v] = (own + (l - lum) * share).as_vec3().to_array();
    }
}

/// The mean of two colours.
fn mean(x: [f32; 3], y: [f32; 3]) -> [f32; 3] {
    [0, 1, 2].map(|c| 0.5 * (x[c] + y[c]))
}

fn position(group: &BakedGroup, v: u32) -> DVec3 {
    DVec3::from(group.positions[v as usize].map(f64::from))
}

fn ordered(a: u32, b: u32) -> (u32, u32) {
    if a < b {
        (a, b)
    } else {
        (b, a)
    }
}

/// The edge `a`-`b` of `group` by its welded positions, the same in every group and region.
fn geometric(mesh: &Mesh, group: &BakedGroup, a: u32, b: u32) -> EdgeKey {
    mesh.edge_key(position(group, a), position(group, b))
}

/// Extend the stencil of the element mesh's vertices (`radiosity::bake::stencil`) to the
/// display mesh's: an added vertex takes half of each parent's terms, as interpolation along
/// the edge would show the element solution there.
pub fn extend(stencil: &mut crate::radiosity::bake::Stencil, lineage: &Lineage) {
    use crate::radiosity::bake::StencilTerm;
    for (group, parents) in stencil.groups.iter_mut().zip(&lineage.parents) {
        for &(a, b) in parents {
            let mut terms: Vec<StencilTerm> = Vec::new();
            for &t in group
                .terms_of(a as usize)
                .iter()
                .chain(group.terms_of(b as usize))
            {
                match terms
                    .iter_mut()
                    .find(|u| u.element == t.element && u.sample == t.sample)
                {
                    Some(u) => u.weight += 0.5 * t.weight,
                    None => terms.push(StencilTerm {
                        weight: 0.5 * t.weight,
                        ..t
                    }),
                }
            }
            group.terms.extend(terms);
            group.starts.push(group.terms.len() as u32);
        }
    }
}
