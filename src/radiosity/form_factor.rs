//! Form factors `F_ij` between elements, with fractional visibility `H_ij`, as links between
//! elements and clusters of them (`radiosity::hierarchy`), memory linear in the number of
//! elements.
//!
//! Each receiving element `i` casts `rays_per_element` rays from stratified points with a
//! cosine-weighted distribution (Malley's method): the share of rays that land on element `j`
//! estimates `F_ij H_ij` directly and costs the same whatever the scene's size, and the rays
//! also say which elements `i` can see at all. Elements facing away from each other are never
//! linked: no ray connects them. Until session 9, pairs that took a large share or lay close
//! got an "exact" value instead (a quadrature of Lambert's contour integral times `H_ij` from
//! visibility rays between the two). On the shared scenes' sensors against Mitsuba that made
//! the bake worse, not better: the Radiance office at medium's mesh read 0.67% RMS with every
//! pair from the rays at 128 of them, 1.14% with the 3.9 M exact pairs at 256, and 8.7% (7%
//! low) with more exact pairs; their visibility rays were not the fault (`H_ij = 1` read the
//! same). The fault was not found; the path was removed (docs/benchmarks.md, session 9).
//!
//! Reciprocity `A_i F_ij = A_j F_ji` is then imposed by averaging the two estimates of each
//! pair, weighted by their inverse variances (rays over area), which also lowers their noise;
//! a row that would sum past 1 (closure) is scaled back.
//!
//! Rays go by power as well as by element (`ray_budget`): an element that will send out much
//! light (a ceiling spot above a lamp, an emitter) casts rays in proportion to its
//! first-bounce flux. A sampled link carries `pi L_j` per ray hit, and one hit of a small bright
//! element by a small receiver's few rays makes a splotch of several times the receiver's true
//! light (measured: +74 lux on a 96 lux floor element beside a wall in `models/simple_room`).
//! With the bright element's own rays many, its side of the pair holds nearly all the
//! weight, and each of its hits carries a bounded quantum of flux (power-proportional shooting:
//! Shirley 1990; Neumann et al. 1994, "A new stochastic radiosity method for highly complex
//! scenes"; Bekaert 1999, ch. 5).

use crate::math::{
    cosine_direction, hash_offset, luminance, r2_point, triangle_sample, DVec3, Rgb,
};
use crate::radiosity::hierarchy::{Chains, Hierarchy, Transport};
use crate::radiosity::mesh::{Mesh, NONE};
use crate::radiosity::visibility::Visibility;
use rayon::prelude::*;
use sprs::CsMatI;
use std::f64::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};

/// How many times more hemisphere rays an emissive element casts.
pub const EMITTER_RAY_FACTOR: u32 = 16;

/// Settings that trade time for accuracy.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct FormFactorSettings {
    /// Cosine-distributed rays cast from each element.
    pub rays_per_element: u32,
    /// A cluster links to what is further than its radius over this share (the refinement
    /// oracle of `radiosity::hierarchy`): smaller is finer, 0 links element to element only.
    pub link_share: f64,
    /// Seed of every sample sequence.
    pub seed: u64,
}

/// The form-factor matrix and what the rays learnt about the rest of each element's hemisphere.
pub struct FormFactors {
    /// `F_ij` as links between clusters of elements at the level each pair allows.
    pub transport: Transport,
    /// Share of each element's hemisphere that leaves the scene.
    pub escape: Vec<f32>,
    /// Share of each element's hemisphere that ends on the back of a one-sided surface.
    pub back: Vec<f32>,
    pub stats: FormFactorStats,
}

/// Counts for the report.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct FormFactorStats {
    /// Links stored, between elements or clusters (each pair counted in both directions).
    pub links: u64,
    /// Of those, links with a cluster at one end or both.
    pub cluster_links: u64,
    /// Clusters above the elements.
    pub clusters: u64,
    /// Clusters that receive as one (their elements see alike).
    pub receiving_clusters: u64,
    /// Element pairs the rays found, before they were gathered into links.
    pub sampled_links: u64,
    pub hemisphere_rays: u64,
    /// Worst relative error of a row sum against its target after balancing.
    pub closure_error: f64,
    /// Area-weighted mean row sum (1 in a closed room).
    pub mean_row_sum: f64,
}

/// Differential-area-to-polygon form factor from a point `x` with unit normal `n` to a planar
/// convex polygon, by Lambert's contour integral (Baum, Rushmeier, Winget 1989):
/// `F = 1/(2 pi) sum_k beta_k n . (R_k x R_k+1) / |R_k x R_k+1|`, with `R_k = v_k - x` and
/// `beta_k` the angle between `R_k` and `R_k+1`. The polygon is first clipped to the
/// half-space in front of `x` so the integrand `cos(theta_x)` is never negative; without
/// that, polygons crossing the receiver's plane would subtract.
pub fn point_to_polygon(x: DVec3, n: DVec3, polygon: &[DVec3]) -> f64 {
    // Clip against a plane a hair above the tangent plane: a polygon lying in the receiver's
    // own plane (within rounding) must count as unseen, not as the whole hemisphere.
    let scale2 = polygon
        .iter()
        .map(|v| (*v - x).length_squared())
        .fold(0.0, f64::max);
    let lift = 1e-9 * scale2.sqrt();
    // Clipping a convex polygon by a plane adds at most one vertex; triangles (the hot path)
    // stay on the stack.
    let mut stack_buffer = [DVec3::ZERO; 8];
    let mut heap_buffer = Vec::new();
    let clipped: &mut [DVec3] = if polygon.len() < 8 {
        &mut stack_buffer
    } else {
        heap_buffer.resize(polygon.len() + 1, DVec3::ZERO);
        &mut heap_buffer
    };
    let mut count = 0;
    let len = polygon.len();
    for k in 0..len {
        let a = polygon[k];
        let b = polygon[(k + 1) % len];
        let da = n.dot(a - x) - lift;
        let db = n.dot(b - x) - lift;
        if da >= 0.0 {
            clipped[count] = a;
            count += 1;
        }
        if (da >= 0.0) != (db >= 0.0) {
            let t = da / (da - db);
            clipped[count] = a + (b - a) * t;
            count += 1;
        }
    }
    if count < 3 {
        return 0.0;
    }
    let mut sum = 0.0;
    for k in 0..count {
        let r0 = clipped[k] - x;
        let r1 = clipped[(k + 1) % count] - x;
        let cross = r0.cross(r1);
        let cross_len = cross.length();
        if cross_len <= 1e-300 {
            continue;
        }
        let beta = edge_angle(cross_len, r0.dot(r1));
        sum += beta * n.dot(cross) / cross_len;
    }
    (sum / (2.0 * PI)).abs()
}

/// Solid angle subtended by triangle `t` at `x`, steradians (Van Oosterom and Strackee 1983).
pub fn triangle_solid_angle(x: DVec3, t: &[DVec3; 3]) -> f64 {
    let (a, b, c) = (t[0] - x, t[1] - x, t[2] - x);
    let (la, lb, lc) = (a.length(), b.length(), c.length());
    let numerator = a.dot(b.cross(c)).abs();
    let denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    2.0 * edge_angle(numerator, denominator)
}

/// The angle between two vectors from `|a x b|` (`y`, not negative) and `a . b` (`x`), in
/// [0, pi]: `y.atan2(x)` to within 3e-8 rad, about three times faster (Lambert's contour
/// integral takes one per edge, and it was an eighth of a bake's time in the libm call).
/// Hastings' minimax polynomial for atan on [0, 1] (Abramowitz and Stegun 4.4.49, error at
/// most 2e-8), reflected to the octant.
#[inline]
pub fn edge_angle(y: f64, x: f64) -> f64 {
    let ax = x.abs();
    let (lo, hi) = if ax < y { (ax, y) } else { (y, ax) };
    if hi == 0.0 {
        return 0.0;
    }
    let t = lo / hi;
    let s = t * t;
    let mut a = t
        * (1.0
            + s * (-0.333_331_452_8
                + s * (0.199_935_508_5
                    + s * (-0.142_088_994_4
                        + s * (0.106_562_639_3
                            + s * (-0.075_289_640_0
                                + s * (0.042_909_613_8
                                    + s * (-0.016_165_736_7 + s * 0.002_866_225_7))))))));
    if ax < y {
        a = std::f64::consts::FRAC_PI_2 - a;
    }
    if x < 0.0 {
        a = PI - a;
    }
    a
}

/// Area-to-polygon form factor from triangle `receiver` (unit normal `n`) to the convex
/// polygon `source` facing it, by the midpoint rule over `4^level` equal sub-triangles of the
/// receiver with the exact inner integral. Points behind the source's front see nothing.
pub fn area_to_polygon(
    receiver: &[DVec3; 3],
    n: DVec3,
    source: &[DVec3],
    source_normal: DVec3,
    level: u32,
) -> f64 {
    mean_over_receiver(receiver, level, |x| {
        point_to_front_polygon(x, n, source, source_normal)
    })
}

/// The midpoint rule over the `4^level` sub-triangles of `receiver` (`subtriangle_centroids`):
/// the mean of `f` at their centroids.
pub fn mean_over_receiver(receiver: &[DVec3; 3], level: u32, f: impl Fn(DVec3) -> f64) -> f64 {
    let mut points = Vec::with_capacity(1 << (2 * level));
    subtriangle_centroids(receiver, level, &mut points);
    points.iter().map(|&x| f(x)).sum::<f64>() / points.len() as f64
}

/// `point_to_polygon` where `x` is in front of `polygon` (unit normal `polygon_normal`,
/// `in_front`), else 0: the polygon sends nothing backwards.
#[inline]
pub fn point_to_front_polygon(x: DVec3, n: DVec3, polygon: &[DVec3], polygon_normal: DVec3) -> f64 {
    if in_front(polygon_normal, polygon[0], x, polygon) {
        point_to_polygon(x, n, polygon)
    } else {
        0.0
    }
}

/// A point nearer a polygon's plane than this share of its distance to the polygon's corners
/// is in the plane: it sees none of it. Ray hit points carry `f32` rounding, about 1e-7 of
/// their coordinates: with 1e-9, a gather ray's hit on the lower face of the conference room's
/// double-sided luminous ceiling, 3e-8 m above the plane, saw the upper face's light as the
/// whole hemisphere (pi times its luminance, counted where no light arrives).
pub const IN_PLANE_SHARE: f64 = 1e-6;

/// True when `x` is in front of the plane of `polygon` (through `origin`, unit normal `n`) by
/// more than `IN_PLANE_SHARE` of its distance to the corners: a point in the plane sees none
/// of it.
#[inline]
pub fn in_front(n: DVec3, origin: DVec3, x: DVec3, polygon: &[DVec3]) -> bool {
    let scale2 = polygon
        .iter()
        .map(|v| (*v - x).length_squared())
        .fold(0.0, f64::max);
    clear_of_plane(n.dot(x - origin), scale2)
}

/// A point at signed `height` over a plane, `scale2` the squared distance to the farthest of
/// what it looks at in the plane, is in front of it by more than `IN_PLANE_SHARE` of that.
#[inline]
pub fn clear_of_plane(height: f64, scale2: f64) -> bool {
    height > 0.0 && height * height > IN_PLANE_SHARE * IN_PLANE_SHARE * scale2
}

/// Centroids of the `4^level` sub-triangles of the midpoint subdivision of `t`.
pub fn subtriangle_centroids(t: &[DVec3; 3], level: u32, out: &mut Vec<DVec3>) {
    if level == 0 {
        out.push((t[0] + t[1] + t[2]) / 3.0);
        return;
    }
    let (ab, bc, ca) = (
        (t[0] + t[1]) * 0.5,
        (t[1] + t[2]) * 0.5,
        (t[2] + t[0]) * 0.5,
    );
    for child in [[t[0], ab, ca], [ab, t[1], bc], [ca, bc, t[2]], [bc, ca, ab]] {
        subtriangle_centroids(&child, level - 1, out);
    }
}

/// Hemisphere rays of every element: `rays_per_element`, `EMITTER_RAY_FACTOR` times that for
/// emitters, and for an element whose first-bounce flux (`first_bounce_power`) is more than
/// twice the mean element's, rays in proportion to it (each then carries at most twice the flux
/// of an average base ray), at most 16 times the base. The rays the power asks for add up to
/// half the base rays at most.
pub fn ray_budget(
    mesh: &Mesh,
    direct_illuminance: &[Rgb],
    settings: &FormFactorSettings,
) -> Vec<u32> {
    let power = first_bounce_power(mesh, direct_illuminance);
    let base = settings.rays_per_element.max(1);
    let total: f64 = power.iter().sum();
    let quantum = 2.0 * total / (base as f64 * power.len().max(1) as f64);
    mesh.elements
        .iter()
        .zip(power)
        .map(|(e, p)| {
            let own = if e.emission.max_element() > 0.0 {
                base * EMITTER_RAY_FACTOR
            } else {
                base
            };
            let by_power = if quantum > 0.0 && p.is_finite() {
                (p / quantum).ceil().min(base as f64 * 16.0) as u32
            } else {
                0
            };
            own.max(by_power)
        })
        .collect()
}

/// Each element's first-bounce flux, lm: what it emits and reflects of its direct light,
/// `A (pi L_em + R E_direct)` (photometric).
fn first_bounce_power(mesh: &Mesh, direct_illuminance: &[Rgb]) -> Vec<f64> {
    mesh.elements
        .iter()
        .zip(direct_illuminance)
        .map(|(e, d)| luminance(e.emission * PI + e.reflectance * *d) * e.area_m2)
        .collect()
}

/// Compute every element's row, element `i` casting `budget[i]` hemisphere rays
/// (`ray_budget`). `progress` is called with the number of rows done.
pub fn compute(
    mesh: &Mesh,
    vis: &Visibility,
    budget: &[u32],
    direct_illuminance: &[Rgb],
    settings: &FormFactorSettings,
    progress: &(dyn Fn(u64) + Sync),
) -> FormFactors {
    let n = mesh.elements.len();
    let tree = Hierarchy::build(mesh);
    let hemisphere_rays = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let mut rows = Rows::default();
    // Each element's row is its own (rays keyed by the element): under MPI each rank casts
    // its share of the rows and all ranks then hold all of them (`Rows::gathered`), so that
    // the links, the balancing and the solve are the one process's on every rank.
    let mine = crate::cluster::share_of(crate::cluster::rank(), crate::cluster::size(), n);
    for first in (mine.start..mine.end).step_by(ROWS_A_CHUNK) {
        let part: Vec<Row> = (first as u32..(first + ROWS_A_CHUNK).min(mine.end) as u32)
            .into_par_iter()
            .map(|i| {
                let row = element_row(mesh, vis, i, budget[i as usize], &tree.rank, settings);
                hemisphere_rays.fetch_add(row.rays as u64, Ordering::Relaxed);
                let d = done.fetch_add(1, Ordering::Relaxed) + 1;
                if d % 1024 == 0 {
                    progress(d);
                }
                row
            })
            .collect();
        rows.extend(part);
    }
    let mut rows = rows.gathered();
    let hemisphere_rays = AtomicU64::new(crate::cluster::sum_u64(hemisphere_rays.into_inner()));
    progress(n as u64);
    let escape = std::mem::take(&mut rows.escape);
    let back = std::mem::take(&mut rows.back);
    let mut oracle = Oracle::new(&tree, mesh, direct_illuminance, settings.link_share);
    let chains = tree.chains();
    oracle.usable = receiving_clusters(&tree, &chains, &rows, &oracle);
    let receiving = oracle.usable.clone();
    let sampled_links = rows.entries.len() as u64;
    let targets: Vec<f64> = rows
        .target
        .iter()
        .enumerate()
        .map(|(i, t)| t * tree.area_m2[i])
        .collect();
    let (cells, weight) = link_cells(&tree, &chains, rows, &oracle);
    drop(chains);
    let (out_ptr, out_cols, mut out_vals) = symmetrise(cells, &weight);
    // K_pq = A_p F_pq to G_pq = K_pq / (A_p A_q).
    for p in 0..tree.len() {
        for k in out_ptr[p] as usize..out_ptr[p + 1] as usize {
            let q = out_cols[k] as usize;
            out_vals[k] = (out_vals[k] as f64 / (tree.area_m2[p] * tree.area_m2[q])) as f32;
        }
    }
    let links = CsMatI::new((tree.len(), tree.len()), out_ptr, out_cols, out_vals);
    let mut transport = Transport {
        hierarchy: tree,
        links,
        scale: vec![1.0; n],
    };
    let closure_error = balance(&mut transport, &targets);
    let row_sums = transport.row_sums();
    let areas = &transport.hierarchy.area_m2[..n];
    let row_sum_weighted: f64 = row_sums.iter().zip(areas).map(|(s, a)| s * a).sum();
    let total_area: f64 = areas.iter().sum();
    let cluster_links = transport
        .links
        .outer_iterator()
        .enumerate()
        .map(|(p, row)| {
            if p >= n {
                row.nnz() as u64
            } else {
                row.indices().iter().filter(|&&q| q as usize >= n).count() as u64
            }
        })
        .sum();
    FormFactors {
        escape,
        back,
        stats: FormFactorStats {
            links: transport.links(),
            cluster_links,
            clusters: (transport.hierarchy.len() - n) as u64,
            receiving_clusters: receiving.iter().skip(n).filter(|&&r| r).count() as u64,
            sampled_links,
            hemisphere_rays: hemisphere_rays.into_inner(),
            closure_error,
            mean_row_sum: row_sum_weighted / total_area.max(f64::MIN_POSITIVE),
        },
        transport,
    }
}

/// Hierarchical radiosity's refinement oracle: may two nodes link as one?
struct Oracle {
    /// Per node: it may link as one (`receiving_clusters`).
    usable: Vec<bool>,
    /// Per node, its area times the spread of its elements' first-bounce radiance `R E_direct
    /// / pi`, over pi: the radiance error of taking its mean, seen across a unit gap, cd/m2
    /// times m2. Kept as one product so that the oracle divides nothing.
    spread_power: Vec<f64>,
    /// Error a link may make in a receiver's radiance, cd/m2: `BF_SHARE` of the scene's
    /// area-weighted mean first-bounce radiance.
    allowed: f64,
    link_share: f64,
}

/// A link may err by this share of the scene's mean first-bounce radiance (see `Oracle`).
const BF_SHARE: f64 = 0.01;

impl Oracle {
    fn new(tree: &Hierarchy, mesh: &Mesh, direct_illuminance: &[Rgb], link_share: f64) -> Oracle {
        let total = tree.len();
        let (mut lo, mut hi) = (vec![f64::MAX; total], vec![f64::MIN; total]);
        let mut mean = 0.0;
        for (l, e) in mesh.elements.iter().enumerate() {
            let b = luminance(e.reflectance * direct_illuminance[l]) / PI;
            lo[l] = b;
            hi[l] = b;
            mean += b * e.area_m2;
        }
        for node in tree.upward() {
            let up = tree.parent[node];
            if up != NONE {
                let up = up as usize;
                lo[up] = lo[up].min(lo[node]);
                hi[up] = hi[up].max(hi[node]);
            }
        }
        let area: f64 = tree.area_m2[..tree.leaves].iter().sum();
        Oracle {
            usable: vec![true; total],
            spread_power: (0..total)
                .map(|k| tree.area_m2[k] * (hi[k] - lo[k]) / PI)
                .collect(),
            allowed: BF_SHARE * mean / area.max(f64::MIN_POSITIVE),
            link_share,
        }
    }

    /// Nodes `a` and `b` may link as one: both may (`usable`), the larger radius is within
    /// `link_share` of their distance (the light varies little across either), and the link
    /// errs little in what each receives from the other: a source's radiance is taken as its
    /// mean, which errs by up to its spread, times the form factor toward it, at most
    /// `A / (pi d^2)` (Hanrahan et al.'s BF refinement, with the first bounce for `B`).
    fn links(&self, tree: &Hierarchy, a: usize, b: usize) -> bool {
        if !(self.usable[a] && self.usable[b]) {
            return false;
        }
        let d2 = (tree.center[a] - tree.center[b]).length_squared();
        let r = tree.radius[a].max(tree.radius[b]);
        if r * r > self.link_share * self.link_share * d2 {
            return false;
        }
        let d = d2.sqrt();
        // One sum of the radii, so that the mirror pair decides alike to the last bit.
        let gap = (d - (tree.radius[a] + tree.radius[b])).max(f64::MIN_POSITIVE);
        let bound = self.allowed * gap * gap;
        self.spread_power[a] <= bound && self.spread_power[b] <= bound
    }
}

/// The links that carry one row's pairs: hierarchical radiosity's refinement (Hanrahan et
/// al. 1991, `Refine`) followed down the chains of clusters of the row's leaf (`chain_l`, root
/// first) and of each partner. A pair of nodes links if the oracle allows (`Oracle::links`);
/// otherwise the larger node (or the one that may not link as one) is split, toward the
/// pair's leaf. Every decision depends on the two nodes alone, so all pairs of leaves under a
/// link reach that same link, each pair is carried by exactly one link, and the pair `(h, l)`
/// gets the mirror of the link of `(l, h)`.
///
/// The partners come in the tree's order (`Hierarchy::rank`), so that neighbours share most
/// of their chains: every step of a descent before it first reaches a node the two partner
/// chains do not share saw the same two nodes as the previous descent did, and the next one
/// starts there. On the Radiance office at medium this halves the oracle's calls (122.6 M
/// against 241.7 M for 21.0 M descents in the two passes), 0.7 s of their 4.0 s.
struct RowRefinement<'a> {
    tree: &'a Hierarchy,
    oracle: &'a Oracle,
    chain_l: &'a [u32],
    /// The previous partner's chain, and where its descent ended (places on the two chains).
    previous: &'a [u32],
    end: (usize, usize),
    /// Per place `j` on `previous` that its descent reached: the place on `chain_l` it was at
    /// when it first got there.
    arrived: Vec<u16>,
}

impl<'a> RowRefinement<'a> {
    fn new(tree: &'a Hierarchy, oracle: &'a Oracle, chain_l: &'a [u32]) -> RowRefinement<'a> {
        RowRefinement {
            tree,
            oracle,
            chain_l,
            previous: &[],
            end: (0, 0),
            arrived: vec![0],
        }
    }

    /// The link of the pair with the partner whose chain is `chain_h`: its places on
    /// `chain_l` and `chain_h`.
    fn link(&mut self, chain_h: &'a [u32]) -> (usize, usize) {
        let (mut i, mut j) = (0, 0);
        if !self.previous.is_empty() {
            let reached = self.end.1;
            let shared = self
                .previous
                .iter()
                .zip(chain_h)
                .take(reached + 1)
                .take_while(|(a, b)| a == b)
                .count();
            self.previous = chain_h;
            if shared > reached {
                return self.end;
            }
            (i, j) = (self.arrived[shared] as usize, shared);
        }
        self.previous = chain_h;
        self.arrived.truncate(j + 1);
        let (tree, oracle, chain_l) = (self.tree, self.oracle, self.chain_l);
        loop {
            let (a, b) = (chain_l[i], chain_h[j]);
            let (ka, kb) = (a as usize, b as usize);
            let (leaf_a, leaf_b) = (i + 1 == chain_l.len(), j + 1 == chain_h.len());
            if leaf_a && leaf_b || oracle.links(tree, ka, kb) {
                self.end = (i, j);
                return (i, j);
            }
            // Split a, or b: the one that may not link as one, else the larger (ties by
            // index, so that the mirror pair decides alike).
            let (ok_a, ok_b) = (oracle.usable[ka], oracle.usable[kb]);
            let split_a = if leaf_a {
                false
            } else if leaf_b {
                true
            } else if ok_a != ok_b {
                !ok_a
            } else {
                (tree.radius[ka], a) > (tree.radius[kb], b)
            };
            if split_a {
                i += 1;
            } else {
                j += 1;
                self.arrived.push(i as u16);
            }
        }
    }
}

/// Which clusters may link as one. A cluster's elements share its links, so they must see
/// alike what those links carry: for each element, the share of its hemisphere (its sampled
/// pairs' factors) whose links the oracle would place at the cluster or above it (with every
/// cluster allowed). A cluster whose elements' shares spread beyond their sampling noise
/// (three standard deviations at the fewest rays among them) would carry light past an
/// occluder that shades some of them (the floor under a desk beside the open floor), and is
/// split instead. Measured on the Radiance office at medium, allowing 0.1 beyond the noise
/// (or 0.03) put the viewer error's 95th percentile at 59% (21%) against 17% without
/// clusters; allowing nothing beyond the noise, 21% and the sensors unchanged (1.14% RMS). Its elements' normals must also agree (`Hierarchy::coherent`). This
/// is the visibility part of the refinement oracle (Hanrahan et al. 1991, sec. 4), measured by
/// the rays already cast.
fn receiving_clusters(
    tree: &Hierarchy,
    chains: &Chains,
    rows: &Rows,
    oracle: &Oracle,
) -> Vec<bool> {
    let n = tree.leaves;
    // Per leaf, per node of its chain (root first), the factor its links there take; summed
    // from the root down, the share at or above each node.
    let total = tree.len();
    let (mut lo, mut hi) = (vec![f64::MAX; total], vec![f64::MIN; total]);
    let (mut weighted, mut fewest) = (vec![0.0f64; total], vec![u32::MAX; total]);
    // A chunk of leaves at a time: all leaves' shares at once were small vectors that stayed
    // resident in the allocator's heap through the form factors.
    for first in (0..rows.len()).step_by(ROWS_A_CHUNK) {
        let leaves = first..(first + ROWS_A_CHUNK).min(rows.len());
        let shares: Vec<Vec<f32>> = leaves
            .clone()
            .into_par_iter()
            .map(|l| {
                let chain_l = chains.of(l as u32);
                let mut at = vec![0.0f64; chain_l.len()];
                let mut refinement = RowRefinement::new(tree, oracle, chain_l);
                for &(h, f) in rows.of(l) {
                    let (depth, _) = refinement.link(chains.of(h));
                    at[depth] += f as f64;
                }
                let mut sum = 0.0;
                at.iter()
                    .map(|f| {
                        sum += f;
                        sum as f32
                    })
                    .collect()
            })
            .collect();
        for (l, share) in leaves.zip(&shares) {
            for (&node, &share) in chains.of(l as u32).iter().zip(share) {
                let k = node as usize;
                let share = share as f64;
                lo[k] = lo[k].min(share);
                hi[k] = hi[k].max(share);
                weighted[k] += share * tree.area_m2[l];
                fewest[k] = fewest[k].min(rows.rays[l]);
            }
        }
    }
    (0..total)
        .map(|k| {
            if k < n {
                return true;
            }
            let mean = (weighted[k] / tree.area_m2[k]).clamp(0.0, 1.0);
            let noise = 3.0 * (mean * (1.0 - mean) / fewest[k].max(1) as f64).sqrt();
            tree.coherent[k] && hi[k] - lo[k] <= noise
        })
        .collect()
}

/// One link's `K` as one row found it, filed under its unordered pair of nodes (`lo` < `hi`)
/// so that the two sides' estimates sort together: `k` > 0 is `K_lo,hi` (from `lo`'s rays),
/// `k` < 0 is `-K_hi,lo`. 12 bytes: all rows' cells are held at once.
#[derive(Clone, Copy)]
struct Cell {
    lo: u32,
    hi: u32,
    k: f32,
}

impl Cell {
    fn new(p: u32, q: u32, k: f32) -> Cell {
        if p < q {
            Cell { lo: p, hi: q, k }
        } else {
            Cell {
                lo: q,
                hi: p,
                k: -k,
            }
        }
    }

    fn pair(&self) -> u64 {
        (self.lo as u64) << 32 | self.hi as u64
    }
}

/// Rows made at once, in `compute` and `link_cells`: their per-row vectors are the only copy
/// beside the growing whole.
const ROWS_A_CHUNK: usize = 1 << 14;

/// Every row's pairs as links between the nodes the oracle allows (`RowRefinement`), `K_pq = A_l
/// F_lh` summed over the pairs each link stands for, merged within the row (`Cell`); and each
/// node's weight for `symmetrise` (its rays per square metre). Rows are taken a chunk at a
/// time: collecting all rows' cells in one parallel pass held them twice (rayon's per-thread
/// lists, then their concatenation).
fn link_cells(
    tree: &Hierarchy,
    chains: &Chains,
    mut rows: Rows,
    oracle: &Oracle,
) -> (Vec<Cell>, Vec<f64>) {
    let total = tree.len();
    let mut rays_under = vec![0.0f64; total];
    for (l, &r) in rows.rays.iter().enumerate() {
        rays_under[l] = r as f64;
    }
    for node in tree.upward() {
        let up = tree.parent[node];
        if up != NONE {
            rays_under[up as usize] += rays_under[node];
        }
    }
    let density: Vec<f64> = (0..total)
        .map(|k| rays_under[k] / tree.area_m2[k].max(f64::MIN_POSITIVE))
        .collect();
    let mut cells: Vec<Cell> = Vec::new();
    // Last chunk first, so that the rows' allocation can shrink behind it.
    let chunks = rows.len().div_ceil(ROWS_A_CHUNK);
    for c in (0..chunks).rev() {
        let first = c * ROWS_A_CHUNK;
        let parts: Vec<Vec<Cell>> = (first..(first + ROWS_A_CHUNK).min(rows.len()))
            .into_par_iter()
            .map(|l| {
                let entries = rows.of(l);
                let l = l as u32;
                let area = tree.area_m2[l as usize];
                let chain_l = chains.of(l);
                let mut refinement = RowRefinement::new(tree, oracle, chain_l);
                let mut own: Vec<(u32, u32, f32)> = entries
                    .iter()
                    .map(|&(h, f)| {
                        let chain_h = chains.of(h);
                        let (i, j) = refinement.link(chain_h);
                        (chain_l[i], chain_h[j], (area * f as f64) as f32)
                    })
                    .collect();
                own.sort_unstable_by_key(|c| (c.0, c.1));
                let mut merged: Vec<Cell> = Vec::with_capacity(own.len());
                let mut last = (NONE, NONE);
                for (p, q, k) in own {
                    if (p, q) == last {
                        merged.last_mut().expect("merged cell").k += Cell::new(p, q, k).k;
                    } else {
                        last = (p, q);
                        merged.push(Cell::new(p, q, k));
                    }
                }
                merged
            })
            .collect();
        for part in parts {
            cells.extend_from_slice(&part);
        }
        rows.entries.truncate(rows.start[first]);
        rows.entries.shrink_to_fit();
    }
    (cells, density)
}

struct Row {
    /// The row's pairs `(j, F_ij)`, in the tree's order of `j` (`Hierarchy::rank`; 8 bytes each: every element's row is held
    /// until the links are built).
    entries: Vec<(u32, f32)>,
    /// Best estimate of the row's sum.
    target: f64,
    rays: u32,
    escape: f32,
    back: f32,
}

/// Every element's row, packed in one allocation (made a chunk of `ROWS_A_CHUNK` rows at a
/// time), which `link_cells` shrinks from the end as it goes, giving the pages back: rows in
/// allocations of their own (per row, or per chunk of rows) left their freed memory resident
/// in the allocator's heap while the links were built beside it (1.9 GB more at the form
/// factors' end on the million-triangle block).
#[derive(Default)]
struct Rows {
    /// Row `l`'s pairs are `entries[start[l]..start[l + 1]]`.
    start: Vec<usize>,
    entries: Vec<(u32, f32)>,
    target: Vec<f64>,
    rays: Vec<u32>,
    escape: Vec<f32>,
    back: Vec<f32>,
}

impl Rows {
    fn extend(&mut self, part: Vec<Row>) {
        if self.start.is_empty() {
            self.start.push(0);
        }
        for row in part {
            self.entries.extend_from_slice(&row.entries);
            self.start.push(self.entries.len());
            self.target.push(row.target);
            self.rays.push(row.rays);
            self.escape.push(row.escape);
            self.back.push(row.back);
        }
    }

    fn len(&self) -> usize {
        self.rays.len()
    }

    /// Every rank's rows, in rank order (the ranks hold contiguous shares): the whole set on
    /// every rank of an MPI run, these rows alone otherwise.
    fn gathered(self) -> Rows {
        use crate::cluster::all_gather_var as all;
        if crate::cluster::size() == 1 {
            return self;
        }
        let lengths: Vec<u64> = self
            .start
            .windows(2)
            .map(|w| (w[1] - w[0]) as u64)
            .collect();
        let (columns, values): (Vec<u32>, Vec<f32>) = self.entries.iter().copied().unzip();
        let lengths = all(lengths);
        let (columns, values) = (all(columns), all(values));
        let mut start = Vec::with_capacity(lengths.len() + 1);
        start.push(0);
        for l in &lengths {
            start.push(start.last().copied().unwrap_or(0) + *l as usize);
        }
        Rows {
            start,
            entries: columns.into_iter().zip(values).collect(),
            target: all(self.target),
            rays: all(self.rays),
            escape: all(self.escape),
            back: all(self.back),
        }
    }

    fn of(&self, l: usize) -> &[(u32, f32)] {
        &self.entries[self.start[l]..self.start[l + 1]]
    }
}

/// Cast `rays` cosine-distributed rays from stratified points of element `i`: the elements
/// hit (with repeats), and how many rays escaped or met the back of a one-sided face.
fn cast_rays(mesh: &Mesh, vis: &Visibility, i: u32, rays: u32, seed: u64) -> (Vec<u32>, u32, u32) {
    let e = &mesh.elements[i as usize];
    let direction_rotation = hash_offset(seed ^ (i as u64).wrapping_mul(0x9E37_79B9));
    let mut hits: Vec<u32> = Vec::with_capacity(rays as usize);
    let (mut escaped, mut back) = (0u32, 0u32);
    for k in 0..rays {
        let (a, b) = hash_offset(seed.wrapping_add(((i as u64) << 32) | k as u64));
        let (u, v) = triangle_sample(a, b);
        let p = crate::math::barycentric_point(&e.corners, u, v);
        let (d1, d2) = r2_point(k, direction_rotation);
        let direction = cosine_direction(e.normal, d1, d2);
        match vis.intersect(vis.offset(p, e.normal), direction) {
            None => escaped += 1,
            Some(hit) => {
                let face = mesh.face_seen(hit.triangle, direction);
                if face == NONE {
                    back += 1;
                } else {
                    hits.push(mesh.element_at_hit(face, hit.u, hit.v));
                }
            }
        }
    }
    (hits, escaped, back)
}

/// Element `i`'s row from `rays` rays, its pairs in the tree's order of the partners (`rank`,
/// as `RowRefinement` takes them).
fn element_row(
    mesh: &Mesh,
    vis: &Visibility,
    i: u32,
    rays: u32,
    rank: &[u32],
    settings: &FormFactorSettings,
) -> Row {
    let (mut hits, escaped, back) = cast_rays(mesh, vis, i, rays, settings.seed);
    hits.sort_unstable_by_key(|&j| rank[j as usize]);
    let mut entries = Vec::new();
    let mut k = 0;
    while k < hits.len() {
        let j = hits[k];
        let mut count = 0u32;
        while k < hits.len() && hits[k] == j {
            count += 1;
            k += 1;
        }
        if j != i {
            entries.push((j, (count as f64 / rays as f64) as f32));
        }
    }
    // The rays' share that reached any element estimates the row's sum (exactly 1 in a closed
    // room, whatever the noise in the individual counts).
    let reached = rays - escaped - back;
    Row {
        entries,
        target: (reached as f64 / rays as f64).min(1.0),
        rays,
        escape: escaped as f32 / rays as f32,
        back: back as f32 / rays as f32,
    }
}

/// No leaf's links are scaled by more than this (or less than its inverse) in balancing: a
/// row that would need more has links that miss what its rays saw, and scaling them up would
/// make a bright spot of it and of what it lights.
const MAX_SCALE: f64 = 2.0;

/// Scale the links so that each leaf's row sums to its target `T_l = A_l target_l` while
/// they stay symmetric: symmetric Sinkhorn-Knopp, `s_l <- sqrt(s_l T_l / sum_h K_lh s_h)`,
/// with the sums taken through the hierarchy (`Transport::apply` on `s` with unit scales).
/// Leaves the scales in `transport.scale` and returns the worst relative row error left.
fn balance(transport: &mut Transport, targets: &[f64]) -> f64 {
    const HELD_SHARE: f64 = 0.25;
    let n = targets.len();
    let areas: Vec<f64> = transport.hierarchy.area_m2[..n].to_vec();
    let mut scale = vec![1.0f64; n];
    transport.scale = vec![1.0; n];
    let mut worst = f64::INFINITY;
    for _ in 0..60 {
        let gathered = transport.apply(&scale);
        let sums: Vec<f64> = gathered.iter().zip(&areas).map(|(g, a)| g * a).collect();
        let balanced = |i: usize| sums[i] > 0.0 && targets[i] > 0.0;
        // Rows held at a bound cannot reach their targets; the rest decide when to stop: when
        // each is within 1e-6 of its target, or when together they miss less of the flux than
        // `HELD_SHARE` of what the held rows miss (on the Radiance office at medium the free
        // rows' miss fell from 2.8e-2 of the flux to 1.1e-4 in 20 iterations and to 1.8e-5 in
        // 60, while the 826 held rows missed 4.3e-4 throughout).
        let (mut free, mut free_miss, mut held_miss) = (0.0f64, 0.0f64, 0.0f64);
        worst = 0.0;
        for i in (0..n).filter(|&i| balanced(i)) {
            let miss = (scale[i] * sums[i] - targets[i]).abs();
            worst = worst.max(miss / targets[i]);
            if scale[i] > 1.0 / MAX_SCALE && scale[i] < MAX_SCALE {
                free = free.max(miss / targets[i]);
                free_miss += miss;
            } else {
                held_miss += miss;
            }
        }
        if free < 1e-6 || free_miss < HELD_SHARE * held_miss {
            break;
        }
        for i in 0..n {
            if balanced(i) {
                scale[i] = (scale[i] * targets[i] / sums[i])
                    .sqrt()
                    .clamp(1.0 / MAX_SCALE, MAX_SCALE);
            }
        }
    }
    transport.scale = scale.iter().map(|&s| s as f32).collect();
    worst
}

/// Impose reciprocity: combine the two estimates `K_pq` (from `p`'s rays) and `K_qp` (from
/// `q`'s) of each pair of nodes, weighted by their inverse variance. A sampled estimate from
/// `N_p` rays has variance `A_p^2 F_pq / N_p`, so its weight is `N_p / A_p`, the node's rays per
/// square metre: a tiny element's own rays know its pairs far better than a large neighbour's
/// rare hits on it. A pair that only one side
/// found counts the other side's estimate as zero, at that side's weight, as it is.
///
/// The symmetric `K` is then balanced (`balance`), so that each row sums to its own estimate:
/// reciprocity and closure at once, which is what energy conservation needs.
fn symmetrise(mut cells: Vec<Cell>, weight: &[f64]) -> (Vec<u32>, Vec<u32>, Vec<f32>) {
    let n = weight.len();
    cells.par_sort_unstable_by_key(Cell::pair);
    // One cell per pair, in place: the weighted mean of the two sides' sums.
    let mut kept = 0;
    let mut r = 0;
    while r < cells.len() {
        let (lo, hi) = (cells[r].lo, cells[r].hi);
        let (mut from_lo, mut from_hi) = (0.0f64, 0.0f64);
        while r < cells.len() && (cells[r].lo, cells[r].hi) == (lo, hi) {
            let k = cells[r].k as f64;
            if k > 0.0 {
                from_lo += k;
            } else {
                from_hi -= k;
            }
            r += 1;
        }
        // Each side's estimate weighs its node's rays per square metre, whether it found
        // the pair or not.
        let (wa, wb) = (weight[lo as usize], weight[hi as usize]);
        let k = (wa * from_lo + wb * from_hi) / (wa + wb);
        if k > 0.0 {
            cells[kept] = Cell {
                lo,
                hi,
                k: k as f32,
            };
            kept += 1;
        }
    }
    cells.truncate(kept);
    cells.shrink_to_fit();
    // Both orientations of every pair, in CSR. Each row holds its columns below it (pairs
    // `(lo, i)`) before those above (`(i, hi)`); filled from the rows' ends with the pairs
    // taken last first, each row comes out sorted, and the pairs already taken are given back
    // a block at a time (the output's untouched pages are not yet resident): holding all the
    // pairs beside the whole output was the form factors' peak.
    let mut out_ptr = vec![0u32; n + 1];
    for c in &cells {
        out_ptr[c.lo as usize + 1] += 1;
        out_ptr[c.hi as usize + 1] += 1;
    }
    for i in 0..n {
        out_ptr[i + 1] += out_ptr[i];
    }
    let mut end: Vec<u32> = out_ptr[1..].to_vec();
    let mut out_cols = vec![0u32; 2 * cells.len()];
    let mut out_vals = vec![0f32; 2 * cells.len()];
    const BLOCK: usize = 1 << 20;
    while !cells.is_empty() {
        let from = cells.len().saturating_sub(BLOCK);
        for c in cells[from..].iter().rev() {
            for (row, col) in [(c.hi, c.lo), (c.lo, c.hi)] {
                end[row as usize] -= 1;
                let at = end[row as usize] as usize;
                out_cols[at] = col;
                out_vals[at] = c.k;
            }
        }
        cells.truncate(from);
        cells.shrink_to_fit();
    }
    (out_ptr, out_cols, out_vals)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(z: f64) -> [[DVec3; 3]; 2] {
        let (a, b, c, d) = (
            DVec3::new(0.0, 0.0, z),
            DVec3::new(1.0, 0.0, z),
            DVec3::new(1.0, 1.0, z),
            DVec3::new(0.0, 1.0, z),
        );
        [[a, b, c], [a, c, d]]
    }

    #[test]
    fn point_under_coaxial_square() {
        // Differential area to a parallel square centred above it: closed form
        // F = (2/pi) [ X/sqrt(1+X^2) atan(Y/sqrt(1+X^2)) + Y/sqrt(1+Y^2) atan(X/sqrt(1+Y^2)) ]
        // with X = Y = a/(2h) for each quarter, times 4 quarters / 4 (Howell C-11 quarters).
        let h = 1.0;
        let poly = [
            DVec3::new(-0.5, -0.5, h),
            DVec3::new(0.5, -0.5, h),
            DVec3::new(0.5, 0.5, h),
            DVec3::new(-0.5, 0.5, h),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &poly);
        // Corner-of-rectangle factor (Howell B-5): a = b = 0.5, c = 1 -> four of them.
        let (x, y) = (0.5 / h, 0.5 / h);
        let quarter = (1.0 / (2.0 * PI))
            * (x / (1.0 + x * x).sqrt() * (y / (1.0 + x * x).sqrt()).atan()
                + y / (1.0 + y * y).sqrt() * (x / (1.0 + y * y).sqrt()).atan());
        // Within the edge angle's polynomial (3e-8 rad per edge, four edges over 2 pi).
        assert!((f - 4.0 * quarter).abs() < 2e-8, "{f} vs {}", 4.0 * quarter);
    }

    #[test]
    fn clipping_keeps_only_the_front_half() {
        // A vertical square straddling the receiver's plane counts only above it: exactly half
        // of the factor of the same square lifted to sit wholly above (by symmetry).
        let poly = [
            DVec3::new(-0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, -0.5),
            DVec3::new(0.5, 1.0, 0.5),
            DVec3::new(-0.5, 1.0, 0.5),
        ];
        let f = point_to_polygon(DVec3::ZERO, DVec3::Z, &poly);
        assert!(f > 0.0);
        let upper = [
            DVec3::new(-0.5, 1.0, 0.0),
            DVec3::new(0.5, 1.0, 0.0),
            DVec3::new(0.5, 1.0, 0.5),
            DVec3::new(-0.5, 1.0, 0.5),
        ];
        assert!((f - point_to_polygon(DVec3::ZERO, DVec3::Z, &upper)).abs() < 1e-12);
    }

    #[test]
    fn parallel_unit_squares_match_the_closed_form() {
        // Howell C-11: unit squares facing at distance 1, F = 0.199825.
        let bottom = square(0.0);
        let top = square(1.0);
        let mut f = 0.0;
        for r in &bottom {
            for s in &top {
                let src: Vec<DVec3> = vec![s[0], s[2], s[1]];
                f += area_to_polygon(r, DVec3::Z, &src, -DVec3::Z, 4) * 0.5;
            }
        }
        assert!((f - 0.199825).abs() / 0.199825 < 0.005, "{f}");
    }

    #[test]
    fn edge_angle_matches_atan2() {
        // Against the library's atan2 over every octant and down to tiny angles: within the
        // polynomial's stated 2e-8 rad (and a little rounding).
        let mut worst = 0.0f64;
        for i in 0..=20_000 {
            let phi = PI * i as f64 / 20_000.0;
            for r in [1e-6, 1.0, 3e5] {
                let (y, x) = (r * phi.sin().abs(), r * phi.cos());
                worst = worst.max((edge_angle(y, x) - y.atan2(x)).abs());
            }
        }
        for k in 0..60 {
            let y = 10f64.powi(-k / 4);
            worst = worst.max((edge_angle(y, 1.0) - y.atan2(1.0)).abs() / y.max(1e-300).min(1.0));
            worst = worst.max((edge_angle(y, -1.0) - y.atan2(-1.0)).abs());
        }
        assert_eq!(edge_angle(0.0, 0.0), 0.0);
        assert!(worst < 3e-8, "worst {worst}");
    }
}
