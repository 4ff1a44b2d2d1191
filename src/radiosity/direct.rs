//! Direct illuminance from every light source at a point: punctual lights with one shadow ray
//! each, and emissive patches as area sources.
//!
//! An emissive patch close to the receiver gets the exact differential-area-to-polygon form
//! factor (`E = pi L F`, Lambert's contour integral) times its fractional visibility from
//! stratified shadow rays. Emitters far from the receiver, against their size, are grouped in a
//! bounding-sphere tree and summed as point sources (`E = L A cos_e cos_x / r^2`), with a few
//! shadow rays for the group: the cost per receiver grows with the log of the emitter count, not
//! the count.

use crate::daylight::sky::Sky;
use crate::math::{barycentric_point, hash_offset, r2_point, triangle_sample, DVec3, Rgb};
use crate::radiosity::form_factor::{
    point_to_front_polygon, point_to_polygon, triangle_solid_angle,
};
use crate::radiosity::mesh::Mesh;
use crate::radiosity::outline::Outline;
use crate::radiosity::reach::{Grid, Reach, CELL_M};
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use rayon::prelude::*;
use std::f64::consts::PI;
use std::sync::Arc;

/// Direct illuminance at a point, lux per channel: with shadows, and as if nothing blocked.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct DirectSample {
    pub occluded: Rgb,
    pub unoccluded: Rgb,
    /// Sky and ground light through openings (rays that leave the scene), lux per channel.
    pub sky: Rgb,
    /// The part of `occluded` from directional lights (the sun), lux per channel.
    pub beam: Rgb,
    /// Cosine-weighted share of the hemisphere from which sky or ground reaches the point
    /// (through openings or glazing), in [0, 1]; 0 without a sky.
    pub sky_view: f64,
    /// Variance of the Monte Carlo estimate of `sky` (photometric, lux^2): refinement must not
    /// chase noise.
    pub sky_variance: f64,
}

impl DirectSample {
    /// Everything that arrives: shadowed light from sources plus the sky.
    pub fn total(&self) -> Rgb {
        self.occluded + self.sky
    }
}

/// An emissive face: one side of a scene triangle with its mean emitted luminance.
#[derive(Debug, Clone)]
pub struct Emitter {
    /// The triangle, or for an outline the first of its pieces.
    pub corners: [DVec3; 3],
    pub normal: DVec3,
    pub centroid: DVec3,
    pub area_m2: f64,
    /// Mean emitted luminance, cd/m2.
    pub luminance: Rgb,
    /// Index into `DirectLight::outlines` when this emitter is coplanar pieces joined
    /// (`radiosity::outline`), else `NO_OUTLINE`.
    pub outline: u32,
}

/// `Emitter::outline` of a single triangle.
pub const NO_OUTLINE: u32 = u32::MAX;

#[derive(Debug, Clone)]
struct TreeNode {
    centre: DVec3,
    radius: f64,
    /// Range of `order` this node covers.
    start: u32,
    end: u32,
    /// Children, or `u32::MAX` for a leaf.
    left: u32,
    right: u32,
    /// Range of `DirectLight::bins` summing this node's members by facing (empty for a node
    /// of at most `SMALL_GROUP` members, which is summed member by member).
    bins: (u32, u32),
}

impl TreeNode {
    /// Whether the group is summed by its facing bins (and its members drawn by power).
    fn large(&self) -> bool {
        self.bins.1 > self.bins.0
    }
}

/// The members of a large far group that face alike (their normals in one of 26 direction
/// cones, `facing_bin`), summed as one oriented point source: their power (sum of `L A`, cd
/// per channel), power-weighted centroid and mean normal. Seen from beyond `far_factor` (8)
/// times the group's radius, the first-order errors of position and orientation cancel about
/// the centroid and the mean normal; what is left is of the order of (radius / distance)^2 and
/// of the cone's spread squared. A fluorescent tube's facets face every way around its axis,
/// so one normal per group would not do; summing member by member cost about 700 kernels a
/// point on the Radiance office (724 emissive patches, nearly all in far groups).
#[derive(Debug, Clone, Copy)]
struct Bin {
    power: Rgb,
    centroid: DVec3,
    normal: DVec3,
}

/// A far group of at most this many members is summed member by member.
const SMALL_GROUP: u32 = 8;

/// An emitter patch further than this many of its radii (and the receiver's) is a point
/// source: the point-to-point kernel's error against the contour integral is second order in
/// radius over distance (a disc of radius a seen on its axis from d: a^2 / d^2 against
/// a^2 / (a^2 + d^2)), (1/32)^2 = 0.1% of the patch's light here, high.
const FAR_LEAF: f64 = 32.0;

/// The mean point form factor from the receiver triangle `corners` (unit normal `n`, centroid
/// and bounding radius) to emitter `em` (its leaf's radius `em_radius`): the midpoint rule
/// over `4^level` sub-triangles of the receiver around the exact inner integral
/// (`area_to_polygon`). The level is the coarser of two that each keep the rule's error
/// small: by the distance between centroids against both radii (6, 3 and 1.5 of them for
/// levels 0 to 2), and by the receiver's gap to the emitter's nearest point against its own
/// radius (24, 12 and 6), since the point form factor changes across the receiver on the
/// scale of that gap, whatever the emitter's size: a small element beside a large lamp panel
/// needs a few points, not 64. With the first alone the conference room spent 21 s of its
/// 125 s bake here, 2.4 million pairs at 64 points.
///
/// `inner` is the point form factor to the emitter (0 behind it), `gap` the receiver
/// centroid's distance to the emitter's nearest point.
fn receiver_form_factor(
    corners: &[DVec3; 3],
    centroid: DVec3,
    radius: f64,
    em: &Emitter,
    em_radius: f64,
    gap: f64,
    inner: impl Fn(DVec3) -> f64,
) -> f64 {
    let level = |separation: f64, step: f64| {
        if separation > 4.0 * step {
            0
        } else if separation > 2.0 * step {
            1
        } else if separation > step {
            2
        } else {
            3
        }
    };
    let apart = (em.centroid - centroid).length() / (radius + em_radius).max(f64::MIN_POSITIVE);
    let beside = gap / radius.max(f64::MIN_POSITIVE);
    let level = level(apart, 1.5).min(level(beside, 6.0));
    crate::radiosity::form_factor::mean_over_receiver(corners, level, inner)
}

/// Which of the 26 direction cones (the cube's faces, edges and corners seen from its centre)
/// unit normal `n` falls in: each component counts as -1, 0 or 1 about sin(22.5 degrees).
fn facing_bin(n: DVec3) -> usize {
    const T: f64 = 0.382_683_432;
    let q = |c: f64| {
        if c > T {
            2
        } else if c < -T {
            0
        } else {
            1
        }
    };
    q(n.x) * 9 + q(n.y) * 3 + q(n.z)
}

/// Settings for direct light.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct DirectSettings {
    /// Shadow rays toward an emissive patch that subtends little of the hemisphere.
    pub emitter_rays: u32,
    /// An emitter group further than this many times its radius is summed as point sources.
    pub far_factor: f64,
    /// Cosine-distributed rays per point toward the sky (when there is one).
    pub sky_rays: u32,
    pub seed: u64,
}

/// A glazing triangle that sky light enters through: sampled like an area source, so that
/// a room lit by its windows needs few rays per point (sky "portals").
#[derive(Debug, Clone)]
pub struct Portal {
    pub corners: [DVec3; 3],
    pub normal: DVec3,
    pub area_m2: f64,
    /// Scene triangle index (what `Visibility::escape` reports as the first pane).
    pub triangle: u32,
}

/// Above this many glazing triangles, sky light is found by hemisphere rays alone: sampling
/// every pane from every point would cost more than it saves.
pub const MAX_PORTALS: usize = 256;

/// Distance along unit `d` from `o` (inside the box `lo`-`hi`) to where it leaves the box.
fn box_exit(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> f64 {
    let mut t = f64::INFINITY;
    for k in 0..3 {
        if d[k] > 0.0 {
            t = t.min((hi[k] - o[k]) / d[k]);
        } else if d[k] < 0.0 {
            t = t.min((lo[k] - o[k]) / d[k]);
        }
    }
    t.max(0.0)
}

/// An outline is kept only where it has fewer edges than this share of its pieces' (3 each):
/// else the pieces cost less one by one than their outline does.
const OUTLINE_EDGE_SHARE: f64 = 0.5;

/// An outline holds at most this many pieces.
const MAX_OUTLINE_PIECES: usize = 256;

/// Emissive pieces (each with its smoothing region, `mesh::Face::region`) joined where they
/// lie in one plane of one region, face the same way and emit the same luminance (to 1e-6):
/// such a group becomes one emitter over its outline (`radiosity::outline`), when that saves
/// edges. The pieces' order is kept otherwise.
pub fn join_coplanar(pieces: Vec<(u32, Emitter)>) -> (Vec<Emitter>, Vec<Outline>) {
    // A key per plane, facing and luminance, rounded: pieces that round apart are not joined,
    // which costs time, never accuracy.
    let key = |region: u32, em: &Emitter| {
        let q = |v: f64, s: f64| (v * s).round() as i64;
        let offset = em.normal.dot(em.corners[0]);
        let l = em.luminance;
        let scale = 1e6 / l.max_element().max(f64::MIN_POSITIVE);
        (
            region,
            [
                q(em.normal.x, 1e6),
                q(em.normal.y, 1e6),
                q(em.normal.z, 1e6),
            ],
            q(offset, 1e6),
            [q(l.x, scale), q(l.y, scale), q(l.z, scale)],
        )
    };
    let mut groups: std::collections::HashMap<_, Vec<usize>> = Default::default();
    for (i, (region, em)) in pieces.iter().enumerate() {
        groups.entry(key(*region, em)).or_default().push(i);
    }
    let mut joined: Vec<Option<usize>> = vec![None; pieces.len()];
    let mut outlines = Vec::new();
    let mut luminance = Vec::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    let mut whole: Vec<Vec<usize>> = groups.into_values().filter(|g| g.len() > 1).collect();
    whole.sort_unstable_by_key(|g| g[0]);
    for mut group in whole {
        // Runs of at most `MAX_OUTLINE_PIECES` along the group's longest extent: a shadow
        // ray's draw weighs every piece of its outline (`Outline::sampler`).
        if group.len() > MAX_OUTLINE_PIECES {
            let (lo, hi) = group.iter().fold(
                (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY)),
                |(lo, hi), &i| (lo.min(pieces[i].1.centroid), hi.max(pieces[i].1.centroid)),
            );
            let axis = crate::math::longest_axis(hi - lo);
            group.sort_by(|&a, &b| {
                pieces[a].1.centroid[axis].total_cmp(&pieces[b].1.centroid[axis])
            });
        }
        for run in group.chunks(MAX_OUTLINE_PIECES) {
            if run.len() > 1 {
                let mut run = run.to_vec();
                run.sort_unstable();
                members.push(run);
            }
        }
    }
    for group in &members {
        let first = &pieces[group[0]].1;
        let outline = Outline::new(
            group.iter().map(|&i| pieces[i].1.corners).collect(),
            first.normal,
        );
        if (outline.edge_count() as f64) < OUTLINE_EDGE_SHARE * 3.0 * group.len() as f64 {
            for &i in group.iter() {
                joined[i] = Some(outlines.len());
            }
            // The area-weighted mean (the pieces agree to 1e-6): the same flux.
            let power: Rgb = group
                .iter()
                .map(|&i| pieces[i].1.luminance * pieces[i].1.area_m2)
                .sum();
            luminance.push(power / outline.area_m2);
            outlines.push(outline);
        }
    }
    let mut emitters = Vec::new();
    let mut placed = vec![false; outlines.len()];
    for (i, (_, em)) in pieces.into_iter().enumerate() {
        match joined[i] {
            None => emitters.push(em),
            Some(o) if !placed[o] => {
                placed[o] = true;
                let outline = &outlines[o];
                emitters.push(Emitter {
                    corners: em.corners,
                    normal: outline.normal,
                    centroid: outline.centroid,
                    area_m2: outline.area_m2,
                    luminance: luminance[o],
                    outline: o as u32,
                });
            }
            Some(_) => {}
        }
    }
    (emitters, outlines)
}

/// An emitter's power summed over the channels (`L A`): what a member is drawn by.
fn power_weight(em: &Emitter) -> f64 {
    (em.luminance * em.area_m2).element_sum()
}

/// A tree node of at least this many members keeps its reach (`reach`): below it, opening the
/// node costs less than the test saves.
const REACH_MEMBERS: u32 = 4 * SMALL_GROUP;

/// Rays shot from each node of `REACH_MEMBERS` to twice that many members: a cell no ray came
/// within one cell of receives about 1/16384 of the group's flux or less, in expectation.
const REACH_RAYS: u32 = 16_384;

/// Where each large group's light reaches (`reach::Reach`), per tree node; `None` for a node
/// too small to keep one or whose reach would be too large.
#[derive(Debug, Default)]
struct Reaches {
    grid: Option<Grid>,
    node: Vec<Option<Reach>>,
    /// Rays shot to find them.
    rays: u64,
}

/// What finding the reaches cost: groups, rays, bytes held.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReachSummary {
    pub groups: usize,
    pub rays: u64,
    pub bytes: usize,
}

/// Shadow rays toward all emissive patches together, per point, in units of
/// `DirectSettings::emitter_rays`: what one large near patch gets alone
/// (`DirectLight::emitter_light`).
pub const CUT_BUDGET: u32 = 4;

/// One entry of a point's cut through the emitter tree: a near patch (`leaf`) or a far group,
/// its unshadowed light at the point (lux per channel), that light summed over the channels
/// (the weight shadow rays follow) and the most rays it may get.
struct CutEntry {
    node: u32,
    leaf: bool,
    unoccluded: Rgb,
    weight: f64,
    cap: u32,
    /// A near patch's point-to-polygon form factor (0 for a group).
    f: f64,
}

impl CutEntry {
    fn new(node: u32, leaf: bool, unoccluded: Rgb, cap: u32, f: f64) -> CutEntry {
        CutEntry {
            node,
            leaf,
            unoccluded,
            weight: unoccluded.element_sum(),
            cap,
            f,
        }
    }
}

/// All sources of direct light in a scene.
pub struct DirectLight {
    pub lights: Vec<Light>,
    pub emitters: Vec<Emitter>,
    order: Vec<u32>,
    /// Prefix sums of the members' power (summed over channels) along `order`: a member of a
    /// node drawn in proportion to its power by bisection.
    power_prefix: Vec<f64>,
    nodes: Vec<TreeNode>,
    bins: Vec<Bin>,
    settings: DirectSettings,
    sky: Option<Sky>,
    portals: Vec<Portal>,
    /// Scene triangle index to portal index.
    portal_of: std::collections::HashMap<u32, usize>,
    reaches: Arc<Reaches>,
    /// Coplanar emitting pieces joined (`Emitter::outline`).
    outlines: Arc<Vec<Outline>>,
}

impl DirectLight {
    /// Add a sky seen through openings.
    pub fn with_sky(mut self, sky: Option<Sky>) -> DirectLight {
        self.sky = sky;
        self
    }

    pub fn sky(&self) -> Option<Sky> {
        self.sky
    }

    /// The glazing triangles the sky is sampled through (`with_portals`).
    pub fn portals(&self) -> &[Portal] {
        &self.portals
    }

    /// Sample sky light through these glazing triangles as area sources; hemisphere rays then
    /// count only the light that leaves through no glass (unglazed openings).
    pub fn with_portals(mut self, portals: Vec<Portal>) -> DirectLight {
        self.portal_of = portals
            .iter()
            .enumerate()
            .map(|(i, p)| (p.triangle, i))
            .collect();
        self.portals = portals;
        self
    }

    /// Gather the emissive faces of `mesh` (emission averaged over each face's elements) and
    /// the punctual lights.
    pub fn new(mesh: &Mesh, lights: &[Light], settings: DirectSettings) -> DirectLight {
        DirectLight::new_where(mesh, lights, settings, &|_| true)
    }

    /// `new` with only the faces for which `emits` (by face index) says so emitting: one light
    /// group's sources (`radiosity::groups`).
    pub fn new_where(
        mesh: &Mesh,
        lights: &[Light],
        settings: DirectSettings,
        emits: &(dyn Fn(u32) -> bool + Sync),
    ) -> DirectLight {
        let mut sum = vec![Rgb::ZERO; mesh.faces.len()];
        for e in &mesh.elements {
            sum[e.face as usize] += e.emission * e.area_m2;
        }
        let pieces: Vec<(u32, Emitter)> = mesh
            .faces
            .iter()
            .zip(&sum)
            .enumerate()
            .filter(|(k, (f, s))| s.max_element() > 0.0 && f.area_m2 > 0.0 && emits(*k as u32))
            .map(|(_, (f, s))| {
                (
                    f.region,
                    Emitter {
                        corners: f.corners,
                        normal: f.normal,
                        centroid: (f.corners[0] + f.corners[1] + f.corners[2]) / 3.0,
                        area_m2: f.area_m2,
                        luminance: *s / f.area_m2,
                        outline: NO_OUTLINE,
                    },
                )
            })
            .collect();
        let (emitters, outlines) = join_coplanar(pieces);
        DirectLight::assemble(emitters, outlines, lights, settings)
    }

    /// Emissive pieces joined into outlines (`join_coplanar`), and the pieces they hold.
    pub fn outline_summary(&self) -> (usize, usize) {
        (
            self.outlines.len(),
            self.outlines.iter().map(Outline::piece_count).sum(),
        )
    }

    /// A point of emitter `em` from a point `(a, b)` of the unit square, uniform by area.
    #[inline]
    fn emitter_point(&self, em: &Emitter, a: f64, b: f64) -> DVec3 {
        if em.outline == NO_OUTLINE {
            let (u, v) = triangle_sample(a, b);
            barycentric_point(&em.corners, u, v)
        } else {
            self.outlines[em.outline as usize].point(a, b)
        }
    }

    /// Exact point form factor from `x` (unit normal `n`) to emitter `em`, 0 behind it.
    #[inline]
    fn emitter_form_factor(&self, em: &Emitter, x: DVec3, n: DVec3) -> f64 {
        if em.outline != NO_OUTLINE {
            return self.outlines[em.outline as usize].form_factor(x, n);
        }
        point_to_front_polygon(x, n, &em.corners, em.normal)
    }

    /// Distance from `x` to emitter `em`'s nearest point.
    fn emitter_gap(&self, em: &Emitter, x: DVec3) -> f64 {
        if em.outline == NO_OUTLINE {
            (crate::math::closest_point_on_triangle(x, &em.corners) - x).length()
        } else {
            self.outlines[em.outline as usize].gap(x)
        }
    }

    /// The emissive triangles `emitters` (the tree built over them) and the punctual lights.
    pub fn from_emitters(
        emitters: Vec<Emitter>,
        lights: &[Light],
        settings: DirectSettings,
    ) -> DirectLight {
        DirectLight::assemble(emitters, Vec::new(), lights, settings)
    }

    fn assemble(
        emitters: Vec<Emitter>,
        outlines: Vec<Outline>,
        lights: &[Light],
        settings: DirectSettings,
    ) -> DirectLight {
        let mut direct = DirectLight {
            lights: lights.to_vec(),
            order: (0..emitters.len() as u32).collect(),
            power_prefix: Vec::new(),
            emitters,
            nodes: Vec::new(),
            bins: Vec::new(),
            settings,
            sky: None,
            portals: Vec::new(),
            portal_of: Default::default(),
            reaches: Arc::default(),
            outlines: Arc::new(outlines),
        };
        if !direct.emitters.is_empty() {
            direct.build(0, direct.emitters.len() as u32);
        }
        let mut running = 0.0;
        direct.power_prefix = std::iter::once(0.0)
            .chain(direct.order.iter().map(|&e| {
                running += power_weight(&direct.emitters[e as usize]);
                running
            }))
            .collect();
        direct
    }

    /// Punctual and directional lights alone, no emissive faces (the sun of an annual hour:
    /// nothing to gather from the mesh).
    pub fn lights_only(lights: &[Light], settings: DirectSettings) -> DirectLight {
        DirectLight {
            lights: lights.to_vec(),
            emitters: Vec::new(),
            order: Vec::new(),
            power_prefix: Vec::new(),
            nodes: Vec::new(),
            bins: Vec::new(),
            settings,
            sky: None,
            portals: Vec::new(),
            portal_of: Default::default(),
            reaches: Arc::default(),
            outlines: Arc::default(),
        }
    }

    /// The same sources with `emitter_rays` shadow rays per near emissive patch: sensors are
    /// few and each value is a deliverable, so they afford many more than the bake's points.
    pub fn with_emitter_rays(&self, emitter_rays: u32) -> DirectLight {
        DirectLight {
            lights: self.lights.clone(),
            emitters: self.emitters.clone(),
            order: self.order.clone(),
            power_prefix: self.power_prefix.clone(),
            nodes: self.nodes.clone(),
            bins: self.bins.clone(),
            settings: DirectSettings {
                emitter_rays,
                sky_rays: self.settings.sky_rays
                    * (emitter_rays / self.settings.emitter_rays.max(1)).max(1),
                ..self.settings
            },
            sky: self.sky,
            portals: self.portals.clone(),
            portal_of: self.portal_of.clone(),
            reaches: Arc::clone(&self.reaches),
            outlines: Arc::clone(&self.outlines),
        }
    }

    /// Find where each large emitter group's light reaches in the scene `vis` (bounds `lo` to
    /// `hi`): `REACH_RAYS` rays from the members of each node of `REACH_MEMBERS` to twice that
    /// many, drawn by power and the cosine law, followed to the first opaque surface (through
    /// panes) or out of the bounds; larger nodes take the union of their children's.
    pub fn with_reach(mut self, vis: &Visibility, lo: DVec3, hi: DVec3) -> DirectLight {
        let members = |i: usize| self.nodes[i].end - self.nodes[i].start;
        let count = self.nodes.len();
        if !(0..count).any(|i| members(i) >= REACH_MEMBERS) {
            return self;
        }
        let grid = Grid {
            origin: lo - DVec3::splat(2.0 * CELL_M),
            cell: CELL_M,
        };
        // The memory all reaches may hold, shared among the groups that keep one.
        let groups = (0..count).filter(|&i| members(i) >= REACH_MEMBERS).count();
        let max_cells = crate::radiosity::reach::MAX_BYTES * 8 / groups.max(1);
        let pad = DVec3::splat(CELL_M);
        let shot: Vec<(usize, Option<Reach>)> = (0..count)
            .into_par_iter()
            .filter(|&i| (REACH_MEMBERS..2 * REACH_MEMBERS).contains(&members(i)))
            .map(|i| (i, self.shoot(vis, &grid, i, lo - pad, hi + pad, max_cells)))
            .collect();
        let rays = shot.len() as u64 * REACH_RAYS as u64;
        let mut node: Vec<Option<Reach>> = vec![None; count];
        for (i, r) in shot {
            node[i] = r;
        }
        // Children come after their parent in `nodes`: the reverse order unites them first.
        for i in (0..count).rev() {
            if members(i) >= 2 * REACH_MEMBERS {
                let nd = &self.nodes[i];
                if let (Some(a), Some(b)) = (&node[nd.left as usize], &node[nd.right as usize]) {
                    node[i] = Reach::union(a, b, max_cells);
                }
            }
        }
        self.reaches = Arc::new(Reaches {
            grid: Some(grid),
            node,
            rays,
        });
        self
    }

    /// Groups with a reach, the rays that found them and the bytes they hold.
    pub fn reach_summary(&self) -> ReachSummary {
        let r = &self.reaches;
        ReachSummary {
            groups: r.node.iter().flatten().count(),
            rays: r.rays,
            bytes: r.node.iter().flatten().map(Reach::bytes).sum(),
        }
    }

    /// The reach of node `i` from its own rays (see `with_reach`).
    fn shoot(
        &self,
        vis: &Visibility,
        grid: &Grid,
        i: usize,
        lo: DVec3,
        hi: DVec3,
        max_cells: usize,
    ) -> Option<Reach> {
        let nd = &self.nodes[i];
        let rotation = hash_offset(self.settings.seed ^ 0x4EAC_4000 ^ ((i as u64) << 24));
        let segments: Vec<(DVec3, DVec3)> = (0..REACH_RAYS)
            .map(|k| {
                let (a, b) = r2_point(k, rotation);
                let (c, d) = hash_offset(
                    rotation.0.to_bits() ^ (k as u64).wrapping_mul(0x2545_F491_4F6C_DD1D),
                );
                let em = &self.emitters[self.member_by_power(nd, c) as usize];
                let y = self.emitter_point(em, d, (c * 7.0 + d * 3.0).fract());
                let origin = vis.offset(y, em.normal);
                let dir = crate::math::cosine_direction(em.normal, a, b);
                let t = vis
                    .opaque_distance(origin, dir)
                    .min(box_exit(origin, dir, lo, hi));
                (y, origin + dir * t)
            })
            .collect();
        Reach::from_segments(grid, &segments, max_cells)
    }

    /// Whether node `node` keeps a reach that does not hold `cell`: its light is taken as
    /// blocked there.
    #[inline]
    fn unreached(&self, node: u32, cell: Option<[i64; 3]>) -> bool {
        let Some(c) = cell else { return false };
        matches!(self.reaches.node.get(node as usize), Some(Some(r)) if !r.contains(c))
    }

    /// The reach grid's cell of `x`, when there are reaches.
    #[inline]
    fn reach_cell(&self, x: DVec3) -> Option<[i64; 3]> {
        self.reaches.grid.map(|g| g.cell_of(x))
    }

    /// Build the subtree over `order[start..end]`; returns its node index.
    fn build(&mut self, start: u32, end: u32) -> u32 {
        let slice = &mut self.order[start as usize..end as usize];
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        for &e in slice.iter() {
            let em = &self.emitters[e as usize];
            if em.outline == NO_OUTLINE {
                for c in em.corners {
                    lo = lo.min(c);
                    hi = hi.max(c);
                }
            } else {
                let o = &self.outlines[em.outline as usize];
                lo = lo.min(o.lo);
                hi = hi.max(o.hi);
            }
        }
        let centre = (lo + hi) * 0.5;
        let radius = (hi - lo).length() * 0.5;
        let first_bin = self.bins.len() as u32;
        if end - start > SMALL_GROUP {
            let mut sums = [(Rgb::ZERO, 0.0, DVec3::ZERO, DVec3::ZERO); 27];
            for &e in slice.iter() {
                let em = &self.emitters[e as usize];
                let w = power_weight(em);
                let b = &mut sums[facing_bin(em.normal)];
                b.0 += em.luminance * em.area_m2;
                b.1 += w;
                b.2 += em.centroid * w;
                b.3 += em.normal * w;
            }
            for (power, w, c, n) in sums {
                if w > 0.0 {
                    self.bins.push(Bin {
                        power,
                        centroid: c / w,
                        normal: n.normalize_or_zero(),
                    });
                }
            }
        }
        let bins = (first_bin, self.bins.len() as u32);
        let index = self.nodes.len() as u32;
        self.nodes.push(TreeNode {
            centre,
            radius,
            start,
            end,
            left: u32::MAX,
            right: u32::MAX,
            bins,
        });
        if end - start > 1 {
            let axis = crate::math::longest_axis(hi - lo);
            let emitters = &self.emitters;
            slice.sort_unstable_by(|&a, &b| {
                emitters[a as usize].centroid[axis].total_cmp(&emitters[b as usize].centroid[axis])
            });
            let mid = start + (end - start) / 2;
            let left = self.build(start, mid);
            let right = self.build(mid, end);
            self.nodes[index as usize].left = left;
            self.nodes[index as usize].right = right;
        }
        index
    }

    /// True when nothing emits.
    pub fn is_empty(&self) -> bool {
        self.lights.is_empty() && self.emitters.is_empty()
    }

    /// Direct illuminance at `x` on a surface (or sensor) facing unit `n`, lux per channel, and
    /// the number of shadow rays cast. `key` decorrelates sample patterns between points.
    pub fn illuminance(&self, vis: &Visibility, x: DVec3, n: DVec3, key: u64) -> (Rgb, u64) {
        let (sample, rays) = self.sample(vis, x, n, key);
        (sample.total(), rays)
    }

    /// Direct illuminance at `x` with and without shadows, and the shadow rays cast.
    pub fn sample(&self, vis: &Visibility, x: DVec3, n: DVec3, key: u64) -> (DirectSample, u64) {
        let (mut total, sky_rays) = self.sky_sample(vis, x, n, key);
        let (sources, rays) = self.source_sample(vis, x, n, key);
        total.occluded = sources.occluded;
        total.unoccluded = sources.unoccluded;
        total.beam = sources.beam;
        (total, sky_rays + rays)
    }

    /// The sky's part of `sample` alone (its `sky`, `sky_view` and `sky_variance`; nothing
    /// without a sky), and the rays cast.
    pub fn sky_sample(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
    ) -> (DirectSample, u64) {
        let mut total = DirectSample::default();
        let Some(sky) = self.sky else {
            return (total, 0);
        };
        let origin = vis.offset(x, n);
        let (e, view, variance, rays) = self.sky_light(vis, &sky, x, n, origin, key);
        total.sky = Rgb::splat(e);
        total.sky_view = view;
        total.sky_variance = variance;
        (total, rays)
    }

    /// The sources' part of `sample` alone (lights, the sun and emissive surfaces: `occluded`,
    /// `unoccluded` and `beam`), and the rays cast.
    pub fn source_sample(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
    ) -> (DirectSample, u64) {
        let mut total = DirectSample::default();
        let mut rays = 0u64;
        let origin = vis.offset(x, n);
        for light in &self.lights {
            // A luminaire's opening near the point: one shadow ray to each part of it.
            if let Some(parts) = light.near_field(x, n, self.settings.emitter_rays) {
                for a in parts {
                    rays += 1;
                    let tau = vis.transmittance(origin, x + a.to_light * a.distance);
                    total.unoccluded += a.illuminance_lux;
                    total.occluded += a.illuminance_lux * tau;
                }
                continue;
            }
            let Some(arrival) = light.arrival(x, n) else {
                continue;
            };
            let tau = match *light {
                // The sun's disk: shadow rays spread over its cone, so shadows have their
                // penumbra (0.5 degrees across: 9 mm at a metre).
                Light::Directional { angular_radius, .. } if angular_radius > 0.0 => {
                    let count = self.settings.emitter_rays.max(1);
                    let rotation = hash_offset(self.settings.seed ^ key ^ 0x5A11);
                    let (t1, t2) = crate::math::tangent_frame(arrival.to_light);
                    let mut sum = 0.0;
                    for k in 0..count {
                        let (a, b) = r2_point(k, rotation);
                        // Uniform over the disk, in the small-angle limit.
                        let (r, phi) = (angular_radius * a.sqrt(), 2.0 * PI * b);
                        let d = (arrival.to_light + t1 * (r * phi.cos()) + t2 * (r * phi.sin()))
                            .normalize();
                        sum += vis.transmittance_ray(origin, d, f64::INFINITY);
                    }
                    rays += count as u64;
                    sum / count as f64
                }
                _ => {
                    rays += 1;
                    if arrival.distance.is_finite() {
                        vis.transmittance(origin, x + arrival.to_light * arrival.distance)
                    } else {
                        vis.transmittance_ray(origin, arrival.to_light, f64::INFINITY)
                    }
                }
            };
            total.unoccluded += arrival.illuminance_lux;
            total.occluded += arrival.illuminance_lux * tau;
            if matches!(light, Light::Directional { .. }) {
                total.beam += arrival.illuminance_lux * tau;
            }
        }
        if !self.nodes.is_empty() {
            let (value, r) = self.emitter_light(vis, x, n, origin, key);
            total.occluded += value.occluded;
            total.unoccluded += value.unoccluded;
            rays += r;
        }
        (total, rays)
    }

    /// Unshadowed direct illuminance averaged over the triangle `corners` (unit normal `n`), lux
    /// per channel, from closed forms where they exist: the solid angle a triangle subtends at a
    /// point light (Van Oosterom and Strackee 1983, `int cos/r^2 dA = Omega`), the cosine law for
    /// directional light, and area-to-polygon form factors (contour integral inside, quadrature
    /// over the receiver) for emissive patches. Spot lights use the 7-point rule.
    pub fn unoccluded_average(&self, corners: &[DVec3; 3], n: DVec3) -> Rgb {
        let area = crate::math::triangle_area(corners[0], corners[1], corners[2]);
        let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
        let mut total = Rgb::ZERO;
        for light in &self.lights {
            match *light {
                Light::Point {
                    position,
                    intensity_cd,
                } => {
                    if n.dot(position - centroid) > 0.0 && area > 0.0 {
                        total += intensity_cd * (triangle_solid_angle(position, corners) / area);
                    }
                }
                Light::Directional {
                    direction,
                    illuminance_lux,
                    ..
                } => {
                    total += illuminance_lux * n.dot(-direction).max(0.0);
                }
                Light::Spot { .. } | Light::Goniometric { .. } => {
                    let points = crate::math::seven_points(corners);
                    for (p, w) in points
                        .iter()
                        .zip(crate::radiosity::mesh::SEVEN_POINT_WEIGHTS)
                    {
                        if let Some(a) = light.arrival(*p, n) {
                            total += a.illuminance_lux * w;
                        }
                    }
                }
            }
        }
        if self.nodes.is_empty() {
            return total;
        }
        let radius = corners
            .iter()
            .map(|c| (*c - centroid).length())
            .fold(0.0, f64::max);
        let cell = self.reach_cell(centroid);
        let mut stack = vec![0u32];
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node as usize];
            let distance = (nd.centre - centroid).length();
            if nd.left == u32::MAX {
                let e = self.order[nd.start as usize];
                let em = &self.emitters[e as usize];
                let separation =
                    (em.centroid - centroid).length() / (radius + nd.radius).max(f64::MIN_POSITIVE);
                if separation > FAR_LEAF {
                    // Far: point to point between the two centroids (see `emitter_light`).
                    total += self.member_light(centroid, n, e);
                    continue;
                }
                let gap = self.emitter_gap(em, centroid);
                let f = receiver_form_factor(corners, centroid, radius, em, nd.radius, gap, |p| {
                    self.emitter_form_factor(em, p, n)
                });
                total += em.luminance * (PI * f);
            } else if self.summable(nd, distance / (nd.radius + radius))
                || self.unreached(node, cell)
            {
                total += self.group_sum(centroid, n, nd);
            } else {
                stack.push(nd.left);
                stack.push(nd.right);
            }
        }
        total
    }

    /// Sky light at `x` (facing `n`, shadow rays from `origin`): illuminance, the share of
    /// the hemisphere the sky is seen through, the estimate's variance and the rays cast.
    #[allow(clippy::too_many_arguments)]
    fn sky_light(
        &self,
        vis: &Visibility,
        sky: &Sky,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        key: u64,
    ) -> (f64, f64, f64, u64) {
        // Per technique: the sum and sum of squares of its samples, for the variance of its
        // mean (a sample is the visitor's weight times the sample count).
        let mut sums: Vec<(f64, f64, u32)> = Vec::new();
        let mut e = 0.0;
        let (view, rays) = self.sky_samples(vis, x, n, origin, key, &mut |t, count, d, w| {
            if sums.len() <= t {
                sums.resize(t + 1, (0.0, 0.0, count));
            }
            let value = w * sky.luminance(d);
            let sample = value * count as f64;
            sums[t].0 += sample;
            sums[t].1 += sample * sample;
            sums[t].2 = count;
            e += value;
        });
        let variance = sums
            .iter()
            .map(|&(sum, sum2, count)| {
                let c = count.max(1) as f64;
                let mean = sum / c;
                (sum2 / c - mean * mean).max(0.0) / c
            })
            .sum();
        (e, view, variance, rays)
    }

    /// Sky light at `x` binned by direction: adds to `out[bin(d)]` the weight of every sample
    /// toward `d`, so that `sum_k out[k] L_k` estimates the illuminance from a sky of
    /// luminance `L_k` in bin `k` (the daylight coefficients of Tregenza and Waters 1983, from
    /// the same unbiased samples as `sky_light`). Returns the rays cast.
    pub fn sky_coefficients(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        key: u64,
        bin: &dyn Fn(DVec3) -> usize,
        out: &mut [f64],
    ) -> u64 {
        let origin = vis.offset(x, n);
        let (_, rays) = self.sky_samples(vis, x, n, origin, key, &mut |_, _, d, w| {
            out[bin(d)] += w;
        });
        rays
    }

    /// Visit the sky samples at `x`: `visit(technique, samples of that technique, d, w)` for
    /// each direction `d` that leaves the scene, where `sum w L(d)` over all visits estimates
    /// the illuminance from a sky of luminance `L` (w includes the transmittance of glazing on
    /// the way). Returns the cosine-weighted share of the hemisphere that sees out, and the
    /// rays cast.
    ///
    /// Cosine-distributed rays find every opening; with portals (glazing triangles) each pane
    /// is also sampled by area, and the two techniques are combined by multiple importance
    /// sampling with the balance heuristic (Veach and Guibas 1995): a direction through pane
    /// `P` weighs `N_t p_t / (N_h p_h + N_P p_P)` in technique `t`, with `p_h = cos / pi` and
    /// `p_P = r^2 / (|cos_P| A_P)` in solid angle. Unbiased either way; area samples win where
    /// a window is seen whole, cosine rays where blinds or reveals hide most of it.
    #[allow(clippy::too_many_arguments)]
    fn sky_samples(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        key: u64,
        visit: &mut dyn FnMut(usize, u32, DVec3, f64),
    ) -> (f64, u64) {
        let n_h = if self.portals.is_empty() {
            self.settings.sky_rays
        } else {
            self.settings.sky_rays / 4
        }
        .max(16);
        // Which portals face x, with their sample counts.
        let counts: Vec<u32> = self
            .portals
            .iter()
            .map(|p| {
                let f = point_to_polygon(x, n, &p.corners);
                if f <= 0.0 {
                    0
                } else if f > 0.05 {
                    4 * self.settings.emitter_rays.max(1)
                } else {
                    self.settings.emitter_rays.max(1)
                }
            })
            .collect();
        // Solid-angle density of area sampling of portal `i` along `d`, hit at distance `r`.
        let portal_pdf = |i: usize, d: DVec3, r: f64| {
            let p = &self.portals[i];
            let cos_p = p.normal.dot(d).abs();
            if cos_p <= 1e-12 || p.area_m2 <= 0.0 {
                0.0
            } else {
                r * r / (cos_p * p.area_m2)
            }
        };
        let (mut view, mut rays) = (0.0, n_h as u64);
        let rotation = hash_offset(self.settings.seed ^ key.rotate_left(17) ^ 0x5C1E5);
        for k in 0..n_h {
            let (a, b) = r2_point(k, rotation);
            let d = crate::math::cosine_direction(n, a, b);
            let (tau, pane) = vis.escape(origin, d);
            if tau <= 0.0 {
                continue;
            }
            let weight = match pane.and_then(|(t, r)| self.portal_of.get(&t).map(|&i| (i, r))) {
                None => 1.0,
                Some((i, r)) => {
                    let p_h = n.dot(d).max(0.0) / PI;
                    let q = counts[i] as f64 * portal_pdf(i, d, r);
                    if q > 0.0 {
                        n_h as f64 * p_h / (n_h as f64 * p_h + q)
                    } else {
                        1.0
                    }
                }
            };
            // f / p_h = L tau pi for cosine-distributed directions.
            visit(0, n_h, d, weight * PI * tau / n_h as f64);
            view += weight / n_h as f64;
        }
        for (i, portal) in self.portals.iter().enumerate() {
            let count = counts[i];
            if count == 0 {
                continue;
            }
            rays += count as u64;
            let rotation =
                hash_offset(self.settings.seed ^ key.wrapping_mul(0x9E37_79B9) ^ (i as u64) << 40);
            for k in 0..count {
                let (a, b) = r2_point(k, rotation);
                let (u, v) = triangle_sample(a, b);
                let y = barycentric_point(&portal.corners, u, v);
                let to = y - origin;
                let r = to.length();
                let d = to / r.max(f64::MIN_POSITIVE);
                let cos_x = n.dot(d);
                if cos_x <= 0.0 {
                    continue;
                }
                let (tau, pane) = vis.escape(origin, d);
                if tau <= 0.0 || pane.map(|(t, _)| t) != Some(portal.triangle) {
                    continue;
                }
                let p_p = portal_pdf(i, d, r);
                if p_p <= 0.0 {
                    continue;
                }
                let q = count as f64 * p_p;
                let weight = q / (n_h as f64 * cos_x / PI + q);
                visit(1 + i, count, d, weight * tau * cos_x / p_p / count as f64);
                view += weight * cos_x / PI / p_p / count as f64;
            }
        }
        (view, rays)
    }

    /// The light of every emissive patch at `x`, with a number of shadow rays that does not grow
    /// with the number of patches: the cut of lightcuts (Walter et al. 2005), its shadow rays
    /// importance-sampled.
    ///
    /// The emitter tree gives a cut: near patches with their exact point-to-polygon form factor,
    /// far groups as point sources (member by member, or a large group by its facing bins).
    /// Shadow rays then follow the entries' share of that unshadowed light: `CUT_BUDGET` times
    /// `emitter_rays` in all; an entry with half a ray's share or more gets its rounded share (at
    /// most what it got alone before: `emitter_rays`, four times that for a patch filling much
    /// of the view, half for a group), and the rest, each below half a ray, share a pool of rays
    /// drawn in proportion to their light, weighted by `ray_weight`, whose visible share of the
    /// sampled light scales the pool's unshadowed light (`pool_light`, a ratio estimate like the
    /// counted entries', exact where nothing occludes). A counted entry's visibility is the ratio estimate (the
    /// kernel-weighted hits over the weights): steadier than the unbiased one, which with one or
    /// two rays a patch made the bake's direct light noisy enough to refine 5% more elements
    /// and raise the conference room's sensor error from 2.34% to 2.65% RMS; its bias (the
    /// conference's direct light 0.2% low, by the energy balance) is the smaller evil. A point
    /// near one large lamp casts what it did
    /// before; a point under a ceiling of 1,000 small ones casts about `CUT_BUDGET *
    /// emitter_rays`. Measured in docs/benchmarks.md (the Radiance office, the conference room).
    fn emitter_light(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        key: u64,
    ) -> (DirectSample, u64) {
        let er = self.settings.emitter_rays.max(1);
        let mut cut: Vec<CutEntry> = Vec::new();
        // Groups whose light cannot reach `x` (`reach`): unshadowed light only.
        let mut unreached = Rgb::ZERO;
        let cell = self.reach_cell(x);
        let mut stack = vec![0u32];
        while let Some(node) = stack.pop() {
            let nd = &self.nodes[node as usize];
            if nd.left == u32::MAX {
                let e = self.order[nd.start as usize];
                let em = &self.emitters[e as usize];
                let distance2 = (nd.centre - x).length_squared();
                let f = if distance2 > (FAR_LEAF * nd.radius).powi(2) {
                    // Far: the patch as a point source (0.1% of its light high at FAR_LEAF
                    // radii) instead of the contour integral,
                    // which in a building was most of the cut's cost, for the lamps of the
                    // other rooms.
                    em.area_m2 * crate::math::kernel(x, n, em.centroid, em.normal) / PI
                } else {
                    // Behind the emitter: 0, it sends nothing this way.
                    self.emitter_form_factor(em, x, n)
                };
                if f <= 0.0 {
                    continue;
                }
                // Emitters that fill much of the view get more rays: their penumbrae are wide.
                let cap = if f > 0.05 { 4 * er } else { er };
                cut.push(CutEntry::new(node, true, em.luminance * (PI * f), cap, f));
            } else if self.unreached(node, cell) {
                // Before the distance test: a far group behind walls would still draw rays.
                unreached += self.group_sum(x, n, nd);
            } else if self.summable_squared(nd, (nd.centre - x).length_squared(), nd.radius) {
                let sum = self.group_sum(x, n, nd);
                cut.push(CutEntry::new(node, false, sum, (er / 2).max(1), 0.0));
            } else {
                stack.push(nd.left);
                stack.push(nd.right);
            }
        }
        cut.retain(|c| c.weight > 0.0);
        let total_weight: f64 = cut.iter().map(|c| c.weight).sum();
        let mut out = DirectSample {
            unoccluded: unreached,
            ..DirectSample::default()
        };
        if total_weight <= 0.0 {
            return (out, 0);
        }
        let budget = (CUT_BUDGET * er) as f64;
        let mut rays = 0u64;
        let mut pool: Vec<usize> = Vec::new();
        for (i, c) in cut.iter().enumerate() {
            out.unoccluded += c.unoccluded;
            let share = budget * c.weight / total_weight;
            if share < 0.5 {
                pool.push(i);
                continue;
            }
            let count = (share.round() as u32).clamp(1, c.cap);
            let nd = &self.nodes[c.node as usize];
            let (h, r) = if c.leaf {
                let e = self.order[nd.start as usize];
                (
                    self.leaf_visibility(vis, x, n, origin, e, key, count),
                    count as u64,
                )
            } else {
                self.group_visibility(vis, x, n, origin, c, key, count)
            };
            out.occluded += c.unoccluded * h;
            rays += r;
        }
        if !pool.is_empty() {
            let (r, occluded) =
                self.pool_light(vis, x, n, origin, key, &cut, &pool, budget / total_weight);
            out.occluded += occluded;
            rays += r;
        }
        (out, rays)
    }

    /// The pooled entries of a cut (each below half a ray's share): rays drawn in proportion to
    /// their unshadowed light (`rays_per_weight` rays per unit of it, at least one); their
    /// shadowed light is their unshadowed light times the visible share of what the rays
    /// sampled (a ratio estimate, exact where nothing occludes).
    #[allow(clippy::too_many_arguments)]
    fn pool_light(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        key: u64,
        cut: &[CutEntry],
        pool: &[usize],
        rays_per_weight: f64,
    ) -> (u64, Rgb) {
        let mut cumulative = Vec::with_capacity(pool.len());
        let mut running = 0.0;
        for &i in pool {
            running += cut[i].weight;
            cumulative.push(running);
        }
        let count = ((rays_per_weight * running).round() as u32).max(1);
        let rotation = hash_offset(self.settings.seed ^ key.wrapping_mul(0x9E37_79B9) ^ 0x9001);
        // A ratio estimate: the pool's unshadowed light (known) times the visible share of the
        // light the rays sampled. The plain estimate (each visible hit's light over its
        // probability) carried the noise of the kernel weights even with nothing in the way
        // (the furnace read L within 0.53% of 1, not 1e-6). The ratio is exact where nothing
        // occludes and consistent elsewhere; its bias is of order 1 / rays: the office's
        // direct flux 0.07% lower than the plain estimate's. A control variate (the known
        // light less the blocked light the rays estimate) was tried: the kernel weights do not
        // average to exactly 1 over a group drawn by power, and the office's direct flux came
        // out 0.86% above what the lamps emit.
        let mut seen = Rgb::ZERO;
        let mut sampled = Rgb::ZERO;
        let mut cast = 0u64;
        for k in 0..count {
            let (a, b) = r2_point(k, rotation);
            let m = cumulative
                .partition_point(|&c| c < a * running)
                .min(pool.len() - 1);
            let c = &cut[pool[m]];
            let nd = &self.nodes[c.node as usize];
            let e = if c.leaf {
                self.order[nd.start as usize]
            } else if nd.large() {
                self.member_by_power(nd, b)
            } else {
                self.group_member(x, n, nd, b)
            };
            let em = &self.emitters[e as usize];
            let (p1, p2) = hash_offset(rotation.0.to_bits() ^ (k as u64).wrapping_mul(0x2545_F491));
            let y = self.emitter_point(em, p1, p2);
            let w = self.ray_weight(x, n, c, e, y);
            if w <= 0.0 {
                continue; // faces away: sends nothing to x, no ray needed
            }
            cast += 1;
            let tau = vis.transmittance(origin, vis.offset(y, em.normal));
            let light = c.unoccluded * (w / c.weight);
            seen += light * tau;
            sampled += light;
        }
        let unshadowed: Rgb = pool.iter().map(|&i| cut[i].unoccluded).sum();
        let share = |s: f64, t: f64| if t > 0.0 { s / t } else { 0.0 };
        let visible = Rgb::new(
            share(seen.x, sampled.x),
            share(seen.y, sampled.y),
            share(seen.z, sampled.z),
        );
        (cast, unshadowed * visible)
    }

    /// Visibility of one emitter from `x`: `count` stratified shadow rays, weighted by the
    /// point-to-point kernel so that the share matches the form factor it multiplies.
    #[allow(clippy::too_many_arguments)]
    fn leaf_visibility(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        e: u32,
        key: u64,
        count: u32,
    ) -> f64 {
        let em = &self.emitters[e as usize];
        let rotation =
            hash_offset(self.settings.seed ^ key.wrapping_mul(0x2545_F491_4F6C_DD1D) ^ e as u64);
        let (mut visible, mut weight, mut open) = (0.0, 0.0, 0u32);
        // An outline's points by its pieces' solid angles at `x` (`Outline::sampler`), each
        // weighted over its density; a triangle's uniformly.
        let outline = (em.outline != NO_OUTLINE).then(|| {
            let o = &self.outlines[em.outline as usize];
            (o, o.sampler(x))
        });
        // Every ray is cast: stopping early when the first few agree misjudges penumbrae, and
        // the noise that leaves makes refinement split more than it saves. All from one
        // origin, so in packets of 8 (`Visibility::transmittance_many`), on the stack.
        for first in (0..count).step_by(8) {
            let lanes = (count - first).min(8) as usize;
            let (mut targets, mut weights, mut taus) = ([DVec3::ZERO; 8], [0.0; 8], [0.0; 8]);
            for lane in 0..lanes {
                let (a, b) = r2_point(first + lane as u32, rotation);
                let (y, density) = match &outline {
                    Some((o, sampler)) => o.point_from(sampler, a, b),
                    None => (self.emitter_point(em, a, b), 1.0),
                };
                weights[lane] = crate::math::kernel(x, n, y, em.normal) / density;
                targets[lane] = vis.offset(y, em.normal);
            }
            vis.transmittance_many(origin, &targets[..lanes], &mut taus[..lanes]);
            for (w, tau) in weights[..lanes].iter().zip(&taus[..lanes]) {
                weight += w;
                visible += w * tau;
                if *tau > 0.0 {
                    open += 1;
                }
            }
        }
        if weight > 0.0 {
            visible / weight
        } else {
            open as f64 / count as f64
        }
    }

    /// The weight of a shadow ray toward `y` on member `e` of cut entry `c`, drawn as that
    /// entry draws (a patch's points uniformly, a large group's members by power, a small
    /// group's by contribution), that makes the weighted visibility an unbiased estimate of
    /// the entry's visible share of its light: the kernel over its mean for a patch (pi F / A),
    /// the member's kernel times the group's power over its light for a large group, 1 for a
    /// small one.
    fn ray_weight(&self, x: DVec3, n: DVec3, c: &CutEntry, e: u32, y: DVec3) -> f64 {
        let em = &self.emitters[e as usize];
        if c.leaf {
            return crate::math::kernel(x, n, y, em.normal) * em.area_m2 / (PI * c.f);
        }
        let nd = &self.nodes[c.node as usize];
        if nd.large() {
            let power = self.power_prefix[nd.end as usize] - self.power_prefix[nd.start as usize];
            crate::math::kernel(x, n, em.centroid, em.normal) * power / c.weight
        } else {
            1.0
        }
    }

    /// Whether the group `nd`, `ratio` times its radius away, is summed as point sources
    /// (`group_sum`): a small one beyond `far_factor` radii, member by member; a large one by
    /// its facing bins beyond twice that, since one point per bin underestimates the mean of
    /// the members' 1 / r^2 (it is convex): about 0.6% of the conference room's direct light
    /// at `far_factor`, four times less at twice it. Between the two a large group is opened.
    fn summable(&self, nd: &TreeNode, ratio: f64) -> bool {
        let far = self.settings.far_factor;
        if nd.large() {
            ratio > 2.0 * far
        } else {
            ratio > far
        }
    }

    /// `summable` at distance `sqrt(distance2)` against `radius`, without the square root (a
    /// point's cut asks it of every node it passes).
    #[inline]
    fn summable_squared(&self, nd: &TreeNode, distance2: f64, radius: f64) -> bool {
        let far = self.settings.far_factor * if nd.large() { 2.0 } else { 1.0 };
        distance2 > (far * radius).powi(2)
    }

    /// A far group's light at `x` as point sources (`E = L A cos_e cos_x / r^2`): one per
    /// facing `Bin` of a large group, else one per member.
    fn group_sum(&self, x: DVec3, n: DVec3, nd: &TreeNode) -> Rgb {
        if nd.large() {
            return self.bins[nd.bins.0 as usize..nd.bins.1 as usize]
                .iter()
                .map(|b| b.power * crate::math::kernel(x, n, b.centroid, b.normal))
                .sum();
        }
        self.order[nd.start as usize..nd.end as usize]
            .iter()
            .map(|&e| self.member_light(x, n, e))
            .sum()
    }

    /// A member of the large group `nd` drawn in proportion to its power among those that face
    /// `x`: a few redraws past members facing away. Without them a closed lamp bulb's shadow
    /// rays, one or two a point, all went to its far side half the time, and the visibility
    /// read 0 (the furnished office's direct light 1.9% low).
    fn facing_member(&self, x: DVec3, n: DVec3, nd: &TreeNode, a: f64) -> u32 {
        let mut u = a;
        let mut e = self.member_by_power(nd, u);
        for _ in 0..8 {
            let em = &self.emitters[e as usize];
            if crate::math::kernel(x, n, em.centroid, em.normal) > 0.0 {
                break;
            }
            u = (u + 0.618_033_988_749_895).fract();
            e = self.member_by_power(nd, u);
        }
        e
    }

    /// The member of `nd` at `a` in [0, 1) of its members' cumulative power (bisection).
    fn member_by_power(&self, nd: &TreeNode, a: f64) -> u32 {
        let (s, e) = (nd.start as usize, nd.end as usize);
        let prefix = &self.power_prefix;
        let target = prefix[s] + a * (prefix[e] - prefix[s]);
        let k = s + prefix[s + 1..=e].partition_point(|&c| c < target);
        self.order[k.min(e - 1)]
    }

    /// Emitter `e`'s light at `x` as a point source at its centroid, lux per channel.
    fn member_light(&self, x: DVec3, n: DVec3, e: u32) -> Rgb {
        let em = &self.emitters[e as usize];
        em.luminance * (em.area_m2 * crate::math::kernel(x, n, em.centroid, em.normal))
    }

    /// The member of a far group at `a` in [0, 1) of its members' cumulative contribution to
    /// `x` (so a member hidden behind another, like the inside of a closed lamp bulb, is drawn
    /// only as often as it gives).
    fn group_member(&self, x: DVec3, n: DVec3, nd: &TreeNode, a: f64) -> u32 {
        let members = &self.order[nd.start as usize..nd.end as usize];
        let contribution = |e: u32| self.member_light(x, n, e).element_sum();
        let total: f64 = members.iter().map(|&e| contribution(e)).sum();
        let target = a * total;
        let mut running = 0.0;
        for &e in members {
            running += contribution(e);
            if running >= target {
                return e;
            }
        }
        members[members.len() - 1]
    }

    /// Visibility of a far group from `x`, and the rays cast: `count` draws of members, a
    /// large group's by power among those facing `x` (`facing_member`; the hits weighted by
    /// `ray_weight` over the weights' sum), a small group's in proportion to their
    /// contribution.
    #[allow(clippy::too_many_arguments)]
    fn group_visibility(
        &self,
        vis: &Visibility,
        x: DVec3,
        n: DVec3,
        origin: DVec3,
        c: &CutEntry,
        key: u64,
        count: u32,
    ) -> (f64, u64) {
        let nd = &self.nodes[c.node as usize];
        if nd.large() {
            let rotation = hash_offset(self.settings.seed ^ key ^ ((nd.start as u64) << 32));
            let (mut open, mut weight, mut cast) = (0.0, 0.0, 0u64);
            for k in 0..count {
                let (a, b) = r2_point(k, rotation);
                let e = self.facing_member(x, n, nd, a);
                let em = &self.emitters[e as usize];
                let y = self.emitter_point(em, b, (a * 7.0 + b * 3.0).fract());
                let w = self.ray_weight(x, n, c, e, y);
                if w > 0.0 {
                    open += w * vis.transmittance(origin, vis.offset(y, em.normal));
                    weight += w;
                    cast += 1;
                }
            }
            let h = if weight > 0.0 { open / weight } else { 0.0 };
            return (h, cast);
        }
        let members = &self.order[nd.start as usize..nd.end as usize];
        let mut cumulative: Vec<f64> = Vec::with_capacity(members.len());
        let mut running = 0.0;
        for &e in members {
            running += self.member_light(x, n, e).element_sum();
            cumulative.push(running);
        }
        if running <= 0.0 {
            return (0.0, 0);
        }
        let rotation = hash_offset(self.settings.seed ^ key ^ ((nd.start as u64) << 32));
        let mut open = 0.0;
        for k in 0..count {
            let (a, b) = r2_point(k, rotation);
            let target = a * running;
            let m = cumulative
                .partition_point(|&c| c < target)
                .min(members.len() - 1);
            let em = &self.emitters[members[m] as usize];
            let y = self.emitter_point(em, b, (a * 7.0 + b * 3.0).fract());
            open += vis.transmittance(origin, vis.offset(y, em.normal));
        }
        (open / count as f64, count as u64)
    }

    /// Luminous flux the emissive patches emit, lm per channel (`Phi = pi L A`).
    pub fn emitter_flux(&self) -> Rgb {
        self.emitters
            .iter()
            .map(|e| e.luminance * (PI * e.area_m2))
            .sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::radiosity::form_factor::area_to_polygon;

    fn emitter(corners: [DVec3; 3]) -> Emitter {
        let normal = crate::math::triangle_normal(corners[0], corners[1], corners[2]);
        Emitter {
            corners,
            normal,
            centroid: (corners[0] + corners[1] + corners[2]) / 3.0,
            area_m2: crate::math::triangle_area(corners[0], corners[1], corners[2]),
            luminance: Rgb::ONE,
            outline: NO_OUTLINE,
        }
    }

    /// Half the diagonal of the emitter's bounding box, as the emitter tree's leaves take it.
    fn em_radius(em: &Emitter) -> f64 {
        let lo = em.corners[0].min(em.corners[1]).min(em.corners[2]);
        let hi = em.corners[0].max(em.corners[1]).max(em.corners[2]);
        (hi - lo).length() * 0.5
    }

    /// A receiver triangle of half-size `r` around `c`, in the plane of normal `n`.
    fn receiver(c: DVec3, n: DVec3, r: f64) -> [DVec3; 3] {
        let (t1, t2) = crate::math::tangent_frame(n);
        let mut t = [
            c + t1 * r,
            c + (t1 * -0.5 + t2 * 0.866) * r,
            c + (t1 * -0.5 - t2 * 0.866) * r,
        ];
        if crate::math::triangle_normal(t[0], t[1], t[2]).dot(n) < 0.0 {
            t.swap(1, 2);
        }
        t
    }

    /// The receiver's mean form factor by the chosen rule against the midpoint rule over 4^6
    /// sub-triangles (the inner integral exact in both: Lambert's contour integral), for small
    /// and large receivers over, beside and under the edge of a large and a small emitter:
    /// within 0.05%, or no worse than the rule before session 10 (levels by the distance
    /// between centroids over both radii alone; a large receiver close under a small emitter
    /// needs more points than either gives).
    #[test]
    fn receiver_rule_matches_a_fine_quadrature() {
        // Facing down, a 2 m triangle in the plane z = 0.
        let big = emitter([
            DVec3::new(-1.0, -1.0, 0.0),
            DVec3::new(1.0, 1.0, 0.0),
            DVec3::new(1.0, -1.0, 0.0),
        ]);
        let small = emitter([
            DVec3::new(-0.05, -0.05, 0.0),
            DVec3::new(0.05, 0.05, 0.0),
            DVec3::new(0.05, -0.05, 0.0),
        ]);
        assert!(big.normal.z < 0.0 && small.normal.z < 0.0);
        let up = DVec3::Z;
        let cases = [
            // (emitter, receiver centre, receiver normal, receiver half-size)
            (&big, DVec3::new(0.3, -0.3, -0.05), up, 0.01),
            (&big, DVec3::new(0.3, -0.3, -0.02), up, 0.01),
            (&big, DVec3::new(1.1, 0.0, -0.05), up, 0.01),
            (&big, DVec3::new(1.02, 0.0, -0.02), -DVec3::X, 0.01),
            (&big, DVec3::new(0.3, -0.3, -0.5), up, 0.3),
            (&small, DVec3::new(0.0, 0.0, -0.3), up, 0.5),
            (&small, DVec3::new(0.2, 0.0, -0.05), up, 0.02),
            (&small, DVec3::new(0.06, -0.02, -0.01), -DVec3::X, 0.005),
        ];
        for (em, c, n, r) in cases {
            let corners = receiver(c, n, r);
            let centroid = (corners[0] + corners[1] + corners[2]) / 3.0;
            let radius = corners
                .iter()
                .map(|k| (*k - centroid).length())
                .fold(0.0, f64::max);
            let gap =
                (crate::math::closest_point_on_triangle(centroid, &em.corners) - centroid).length();
            let rule =
                receiver_form_factor(&corners, centroid, radius, em, em_radius(em), gap, |p| {
                    point_to_front_polygon(p, n, &em.corners, em.normal)
                });
            let fine = area_to_polygon(&corners, n, &em.corners, em.normal, 6);
            let separation = (em.centroid - centroid).length() / (radius + em_radius(em));
            let before = match separation {
                s if s > 6.0 => 0,
                s if s > 3.0 => 1,
                s if s > 1.5 => 2,
                _ => 3,
            };
            let old = area_to_polygon(&corners, n, &em.corners, em.normal, before);
            let error = (rule / fine - 1.0).abs();
            let old_error = (old / fine - 1.0).abs();
            eprintln!("centre {c} r {r}: F {fine:.6}, error {error:.2e}, before {old_error:.2e}");
            assert!(fine > 1e-4, "a case that sees the emitter: {fine}");
            assert!(
                error < 5e-4 || error <= old_error * 1.01,
                "centre {c}, r {r}: {rule} against {fine} ({old} before)"
            );
        }
    }

    /// The two triangles of the axis-aligned quad spanning `lo`-`hi` (flat in one axis).
    fn quad(lo: DVec3, hi: DVec3) -> [[DVec3; 3]; 2] {
        let flat = (0..3).find(|&k| lo[k] == hi[k]).expect("a flat quad");
        let (u, v) = ((flat + 1) % 3, (flat + 2) % 3);
        let corner = |a: bool, b: bool| {
            let mut p = lo;
            p[u] = if a { hi[u] } else { lo[u] };
            p[v] = if b { hi[v] } else { lo[v] };
            p
        };
        let (p00, p10, p11, p01) = (
            corner(false, false),
            corner(true, false),
            corner(true, true),
            corner(false, true),
        );
        [[p00, p10, p11], [p00, p11, p01]]
    }

    /// A 2 m box at `x0` in x, its six walls; `open_east` leaves out the wall at `x0 + 2`.
    fn room(x0: f64, open_east: bool) -> Vec<[DVec3; 3]> {
        let (lo, hi) = (DVec3::new(x0, 0.0, 0.0), DVec3::new(x0 + 2.0, 2.0, 2.0));
        let mut t = Vec::new();
        for k in 0..3 {
            for side in [lo[k], hi[k]] {
                if k == 0 && side == hi[0] && open_east {
                    continue;
                }
                let (mut a, mut b) = (lo, hi);
                a[k] = side;
                b[k] = side;
                t.extend(quad(a, b));
            }
        }
        t
    }

    /// Two 2 m rooms 0.5 m apart, the first lit by a ceiling of 128 small downward patches:
    /// closed, the second room's points cut no group of the first's (no shadow ray, nothing
    /// shadowed, the unshadowed light still summed), and the first room's points read exactly
    /// what they read without reaches; with both facing walls left out, every point of the
    /// second room that sees the light reads exactly what it read without them.
    #[test]
    fn reach_culls_groups_behind_walls_and_nothing_they_light() {
        let settings = DirectSettings {
            emitter_rays: 16,
            far_factor: 8.0,
            sky_rays: 0,
            seed: 7,
        };
        let mut emitters = Vec::new();
        for i in 0..8 {
            for j in 0..8 {
                let (x, z) = (0.2 + 0.2 * i as f64, 0.2 + 0.2 * j as f64);
                let [a, b] = quad(DVec3::new(x, 1.95, z), DVec3::new(x + 0.1, 1.95, z + 0.1));
                for t in [a, b] {
                    let e = emitter(t);
                    // Face down.
                    emitters.push(if e.normal.y < 0.0 {
                        e
                    } else {
                        emitter([t[0], t[2], t[1]])
                    });
                }
            }
        }
        assert_eq!(emitters.len(), 128);
        let floor_points: Vec<DVec3> = (0..40)
            .map(|k| {
                let (a, b) = r2_point(k, (0.3, 0.6));
                DVec3::new(0.05 + 1.9 * a, 0.0, 0.05 + 1.9 * b)
            })
            .collect();
        for open in [false, true] {
            let mut triangles = room(0.0, open);
            triangles.extend(room(2.5, false).into_iter().filter(|t| {
                // The second room's west wall goes with the first room's east wall.
                !(open && t.iter().all(|p| p.x == 2.5))
            }));
            triangles.extend(emitters.iter().map(|e| e.corners));
            let vis = Visibility::new(&triangles, 5.0, 1).unwrap();
            let plain = DirectLight::from_emitters(emitters.clone(), &[], settings);
            let culling = DirectLight::from_emitters(emitters.clone(), &[], settings).with_reach(
                &vis,
                DVec3::ZERO,
                DVec3::new(4.5, 2.0, 2.0),
            );
            assert_eq!(culling.reach_summary().groups, 7); // 4 shot, 2 + 1 united
            for (k, p) in floor_points.iter().enumerate() {
                let key = k as u64;
                let (a, ra) = plain.sample(&vis, *p, DVec3::Y, key);
                let (b, rb) = culling.sample(&vis, *p, DVec3::Y, key);
                assert!(a.occluded.x > 0.0);
                assert_eq!((a, ra), (b, rb), "first room, {p}");
                let q = *p + DVec3::new(2.5, 0.0, 0.0);
                let (a, ra) = plain.sample(&vis, q, DVec3::Y, key);
                let (b, rb) = culling.sample(&vis, q, DVec3::Y, key);
                if open {
                    if a.occluded.x > 0.0 {
                        assert_eq!((a, ra), (b, rb), "second room, open, {q}");
                    }
                } else {
                    assert!(ra > 0 && a.occluded == Rgb::ZERO, "{q}");
                    assert_eq!((b.occluded, rb), (Rgb::ZERO, 0), "second room, closed, {q}");
                    let sum = culling.group_sum(q, DVec3::Y, &culling.nodes[0]);
                    assert_eq!(b.unoccluded, sum);
                    // The root's sum by facing bins, near (2.5 m against a 1.1 m radius):
                    // within 10% of the exact unshadowed light.
                    assert!((b.unoccluded.x / a.unoccluded.x - 1.0).abs() < 0.1, "{q}");
                }
            }
            if open {
                let lit = floor_points
                    .iter()
                    .filter(|p| {
                        let q = **p + DVec3::new(2.5, 0.0, 0.0);
                        plain.sample(&vis, q, DVec3::Y, 0).0.occluded.x > 0.0
                    })
                    .count();
                assert!(lit > 10, "{lit} of 40 points of the open second room lit");
            }
        }
    }

    /// A 2 m by 1 m downward panel cut into 64 triangles joins into one emitter over its
    /// outline (24 edges), with the same flux. From points below it, against the exact sum of
    /// the pieces' contour integrals: the outline's unshadowed light to 1e-6 (they differ in
    /// rounding only), the pieces through the tree within 1% (far pieces and groups are point
    /// sources there); element averages within 0.5% of the pieces' by 4^4-point quadrature;
    /// the shadowed light (a plate hanging under part of the panel) within 2% of the pieces'
    /// on average over the points (different rays).
    #[test]
    fn coplanar_pieces_join_into_one_outline_with_the_same_light() {
        let mut pieces = Vec::new();
        for i in 0..8 {
            for j in 0..4 {
                let (x, z) = (0.25 * i as f64, 0.25 * j as f64);
                let [a, b] = quad(DVec3::new(x, 2.0, z), DVec3::new(x + 0.25, 2.0, z + 0.25));
                for t in [a, b] {
                    let e = emitter(t);
                    let e = if e.normal.y < 0.0 {
                        e
                    } else {
                        emitter([t[0], t[2], t[1]])
                    };
                    pieces.push((0u32, e));
                }
            }
        }
        let plain: Vec<Emitter> = pieces.iter().map(|p| p.1.clone()).collect();
        let (joined, outlines) = join_coplanar(pieces);
        assert_eq!((joined.len(), outlines.len()), (1, 1));
        assert_eq!(outlines[0].edge_count(), 24);
        let settings = DirectSettings {
            emitter_rays: 16,
            far_factor: 8.0,
            sky_rays: 0,
            seed: 3,
        };
        let one = DirectLight::assemble(joined, outlines, &[], settings);
        let many = DirectLight::from_emitters(plain.clone(), &[], settings);
        assert!((one.emitter_flux().x / many.emitter_flux().x - 1.0).abs() < 1e-12);
        let mut triangles: Vec<[DVec3; 3]> = plain.iter().map(|e| e.corners).collect();
        triangles.extend(quad(DVec3::new(0.2, 1.5, 0.2), DVec3::new(0.9, 1.5, 0.7)));
        let vis = Visibility::new(&triangles, 3.0, 1).unwrap();
        let (mut shadowed_one, mut shadowed_many) = (0.0, 0.0);
        for k in 0..64 {
            let (a, b) = r2_point(k, (0.2, 0.4));
            let x = DVec3::new(-0.5 + 3.0 * a, 0.0, -0.5 + 2.0 * b);
            let n = if k % 4 == 0 {
                DVec3::new(0.6, 0.8, 0.0)
            } else {
                DVec3::Y
            };
            let (s1, _) = one.sample(&vis, x, n, k as u64);
            let (s2, _) = many.sample(&vis, x, n, k as u64);
            let exact: f64 = plain
                .iter()
                .map(|e| PI * point_to_front_polygon(x, n, &e.corners, e.normal))
                .sum();
            assert!(exact > 0.0);
            assert!(
                (s1.unoccluded.x - exact).abs() <= 1e-6 * exact,
                "{x}: outline {} against {exact}",
                s1.unoccluded.x
            );
            assert!(
                (s2.unoccluded.x - exact).abs() <= 1e-2 * exact,
                "{x}: pieces {} against {exact}",
                s2.unoccluded.x
            );
            shadowed_one += s1.occluded.x;
            shadowed_many += s2.occluded.x;
            let r = receiver(x, n, 0.2);
            let fine: f64 = plain
                .iter()
                .map(|e| PI * area_to_polygon(&r, n, &e.corners, e.normal, 4))
                .sum();
            let average = one.unoccluded_average(&r, n).x;
            assert!(
                (average - fine).abs() <= 5e-3 * fine,
                "{x}: average {average} against {fine}"
            );
        }
        assert!(
            (shadowed_one / shadowed_many - 1.0).abs() < 0.02,
            "{shadowed_one} against {shadowed_many}"
        );
    }
}
