//! A mesh that conforms to where surfaces meet (Baum, Mann, Smith and Winget 1991, "Making
//! radiosity usable"): every scene triangle is split along the lines where other surfaces touch,
//! rest on or pierce it, so that no element straddles a contact; and the sides of triangles that
//! no light can reach (the floor under a closed box, a face inside another) are found and left
//! out of the mesh.
//!
//! Contacts, on a receiver triangle A from another triangle B, with a tolerance `tol` relative to
//! the scene (gaps under it count as contact):
//! - B pierces A's plane, or one of B's edges lies within `tol` of it: the segment where B meets
//!   the plane, clipped to A;
//! - B lies in A's plane (within `tol`, a picture on a wall), or parallel to it nearer than
//!   `COVER_GAP_SHARE` of B's width (a luminaire panel just under a ceiling): B's edges, clipped
//!   to A, and B a cover.
//!
//! Segments along A's own edges (neighbours of the same surface) are no contacts.
//!
//! Each receiver is then re-triangulated in its plane by a constrained Delaunay triangulation
//! (`spade`) of its corners, the segments (split where they cross) and the points that its
//! neighbours' contacts put on its edges, so that neighbours keep sharing their edges exactly
//! (no T-junction appears where none was). Texture coordinates are interpolated.
//!
//! A side of a triangle is hidden when another surface with a lit side facing the same way lies
//! on it (a coplanar cover, as a picture on a wall: of two coplanar layers the smaller surface is
//! on top, consistently), or when at each of its 7 sample points (inset) at least 15 of 16 cosine
//! rays meet the backs of one-sided surfaces (inside or under a closed one-sided box). A cavity closed by double-sided surfaces is not hidden: it is solved, and being
//! closed it stays dark.

use crate::math::{cosine_direction, hash_offset, r2_point, triangle_area, DVec2, DVec3};
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use crate::scene::{Scene, Triangle};
use rayon::prelude::*;
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;

/// What the conforming split did.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ConformStats {
    /// Gaps below this are contacts, metres.
    pub tolerance_m: f64,
    /// Contact segments found on receivers (both ways for a mutual contact).
    pub contact_segments: usize,
    /// Hard shadow boundaries of point-like lights put into the mesh.
    pub shadow_segments: usize,
    /// Input triangles split, and the triangles they became.
    pub triangles_split: usize,
    pub pieces: usize,
    /// Triangles whose split failed (degenerate input): kept whole.
    pub failures: usize,
    /// Triangle sides left out of the mesh because no light reaches them.
    pub hidden_sides: usize,
}

/// One receiver triangle's frame: origin at its first corner, `e1` along its first edge, `e2`
/// in its plane with `e1 x e2` its normal.
struct Frame {
    origin: DVec3,
    e1: DVec3,
    e2: DVec3,
    normal: DVec3,
    /// The corners in the frame.
    corners: [DVec2; 3],
}

impl Frame {
    fn of(p: &[DVec3; 3]) -> Option<Frame> {
        let normal = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
        let e1 = (p[1] - p[0]).normalize_or_zero();
        if normal == DVec3::ZERO || e1 == DVec3::ZERO {
            return None;
        }
        let e2 = normal.cross(e1);
        let mut f = Frame {
            origin: p[0],
            e1,
            e2,
            normal,
            corners: [DVec2::ZERO; 3],
        };
        f.corners = p.map(|q| f.local(q));
        Some(f)
    }

    fn local(&self, q: DVec3) -> DVec2 {
        let d = q - self.origin;
        DVec2::new(d.dot(self.e1), d.dot(self.e2))
    }

    fn world(&self, q: DVec2) -> DVec3 {
        self.origin + self.e1 * q.x + self.e2 * q.y
    }

    /// Barycentric coordinates (of corners 1 and 2) of a point of the plane.
    fn barycentric(&self, q: DVec2) -> (f64, f64) {
        let [a, b, c] = self.corners;
        let (v0, v1, v2) = (b - a, c - a, q - a);
        let d = v0.x * v1.y - v1.x * v0.y;
        let u = (v2.x * v1.y - v1.x * v2.y) / d;
        let v = (v0.x * v2.y - v2.x * v0.y) / d;
        (u, v)
    }
}

/// The scene split along its contacts.
pub struct Conformed {
    pub scene: Scene,
    /// Per triangle of `scene`, its front and back side covered by a surface lying on it.
    pub covered: Vec<[bool; 2]>,
    /// Per triangle of `scene`: covered by a surface in its own plane (a picture on a wall),
    /// where a ray could meet either layer. A triangle covered only across a gap (the ceiling
    /// over a panel hung 1 mm under it) still stops rays: without it the slot around the
    /// panel let the sky into a closed box (issue 13).
    pub coincident: Vec<bool>,
    /// The edges along contacts and shadow boundaries: light may jump across them, so smoothing
    /// regions end there.
    pub discontinuities: Vec<[DVec3; 2]>,
    /// Per triangle of `scene`, the input triangle it is (a piece of), facing the same way.
    pub origin: Vec<u32>,
    pub stats: ConformStats,
}

/// When a contact splits a triangle.
#[derive(Debug, Clone, Copy)]
pub struct ConformSettings {
    /// Gaps narrower than this are contacts, metres.
    pub tolerance_m: f64,
    /// Only triangles with an edge longer than this are split: a smaller one is about one
    /// element anyway, and its straddling error as small as it is.
    pub min_receiver_edge_m: f64,
    /// Contact segments shorter than this are ignored (a leg's tip on a floor), metres.
    pub min_segment_m: f64,
    /// Spacing of the points put inside a split triangle so that its pieces are compact (the
    /// base element size), metres.
    pub grid_spacing_m: f64,
}

/// Split the scene's triangles along their contacts. Triangles without contacts are kept as
/// they are, in order; a split one is replaced, in place, by its pieces.
pub fn conform(
    scene: &Scene,
    settings: &ConformSettings,
    shadows: &[Vec<[DVec3; 2]>],
) -> Conformed {
    let tolerance_m = settings.tolerance_m;
    let mut stats = ConformStats {
        tolerance_m,
        ..Default::default()
    };
    let frames: Vec<Option<Frame>> = scene
        .triangles
        .iter()
        .map(|t| Frame::of(&t.positions))
        .collect();
    let contacts = contact_segments(scene, &frames, settings);
    let (mut segments, covers): (Vec<Vec<[DVec2; 2]>>, Vec<Vec<Cover>>) =
        contacts.into_iter().unzip();
    stats.contact_segments = segments.iter().map(Vec::len).sum();
    // Shadow boundaries join the contacts as constraints, clipped to their receivers.
    for (i, list) in shadows.iter().enumerate() {
        let Some(frame) = &frames[i] else { continue };
        let mut added = Vec::new();
        for [p, q] in list {
            if let Some(s) = clip(frame, frame.local(*p), frame.local(*q), tolerance_m) {
                if s[0].distance(s[1]) >= settings.min_segment_m {
                    added.push(s);
                }
            }
        }
        stats.shadow_segments += added.len();
        let mut all = std::mem::take(&mut segments[i]);
        all.extend(added);
        segments[i] = dedupe(all, tolerance_m);
    }
    let edge_points = edge_points(scene, &frames, &segments, tolerance_m);
    #[allow(clippy::type_complexity)]
    let pieces: Vec<Option<(Vec<Triangle>, Vec<[DVec3; 2]>)>> = quiet_triangulation(|| {
        (0..scene.triangles.len())
            .into_par_iter()
            .map(|i| {
                let frame = frames[i].as_ref()?;
                let boundary = edge_points_of(&scene.triangles[i], &edge_points, tolerance_m);
                if segments[i].is_empty() && boundary.is_empty() {
                    return None;
                }
                // A triangulation that fails on degenerate input keeps the triangle whole.
                std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                    split(
                        &scene.triangles[i],
                        frame,
                        &segments[i],
                        &boundary,
                        tolerance_m,
                        settings.grid_spacing_m,
                    )
                }))
                .ok()
                .flatten()
                .or(Some((Vec::new(), Vec::new())))
            })
            .collect()
    });
    let mut out = scene.clone();
    out.triangles.clear();
    let mut covered = Vec::with_capacity(scene.triangles.len());
    let mut coincident = Vec::with_capacity(scene.triangles.len());
    let mut origin = Vec::with_capacity(scene.triangles.len());
    let mut discontinuities = Vec::new();
    for (i, t) in scene.triangles.iter().enumerate() {
        let first = out.triangles.len();
        match &pieces[i] {
            Some((p, edges)) if !p.is_empty() => {
                stats.triangles_split += 1;
                stats.pieces += p.len();
                out.triangles.extend(p.iter().cloned());
                discontinuities.extend(edges.iter().copied());
            }
            Some(_) => {
                stats.failures += 1;
                out.triangles.push(t.clone());
            }
            None => out.triangles.push(t.clone()),
        }
        for piece in &out.triangles[first..] {
            origin.push(i as u32);
            let (sides, under) = match &frames[i] {
                Some(frame) => covered_sides(frame, piece, &covers[i], tolerance_m),
                None => ([false; 2], false),
            };
            covered.push(sides);
            coincident.push(under);
        }
    }
    Conformed {
        scene: out,
        covered,
        coincident,
        discontinuities,
        origin,
        stats,
    }
}

/// Which sides of `piece` (of the receiver of `frame`) lie under a cover: its centroid inside
/// the cover's triangle, by more than `tol`; and whether a cover in its plane is among them.
fn covered_sides(frame: &Frame, piece: &Triangle, covers: &[Cover], tol: f64) -> ([bool; 2], bool) {
    let (mut sides, mut coincident) = ([false; 2], false);
    let [a, b, c] = piece.positions;
    let centre = frame.local((a + b + c) / 3.0);
    for cover in covers {
        let [p, q, r] = cover.corners;
        let inside = [(p, q), (q, r), (r, p)].iter().all(|&(u, v)| {
            let edge = v - u;
            let d = (centre - u).perp_dot(edge) / edge.length().max(f64::MIN_POSITIVE);
            d.abs() > tol && d.signum() == (r - p).perp_dot(q - p).signum()
        });
        if inside {
            sides[0] |= cover.sides[0];
            sides[1] |= cover.sides[1];
            coincident |= cover.coincident && (cover.sides[0] || cover.sides[1]);
        }
    }
    (sides, coincident)
}

/// Run `f` with the panics of the triangulation (spade asserts on some degenerate constraint
/// sets; `conform` catches them, keeps the triangle whole and counts it in
/// `ConformStats::failures`) kept off the terminal: a caught panic is not the user's business,
/// and the default hook printed a backtrace for each (two on the conference room at medium).
/// Every other panic still reaches the hook that was installed before.
fn quiet_triangulation<T>(f: impl FnOnce() -> T) -> T {
    // The hook's type is left to inference: its name changed in Rust 1.81 (`PanicHookInfo`)
    // and the crate's minimum is older.
    let previous = std::sync::Arc::new(std::panic::take_hook());
    let inner = previous.clone();
    std::panic::set_hook(Box::new(move |info| {
        let from_spade = info.location().is_some_and(|l| l.file().contains("spade"));
        if !from_spade {
            (*inner)(info);
        }
    }));
    let out = f();
    drop(std::panic::take_hook());
    std::panic::set_hook(Box::new(move |info| (*previous)(info)));
    out
}

/// A bounding-volume tree over boxes: median splits of their centres along the longest
/// axis, up to `BoxTree::LEAF` boxes a leaf. Until session 11 the contact search swept the
/// boxes sorted along x, and each receiver walked every box of its x slab: in a 6 x 5 block
/// of office copies, the five rooms of a column, and the split took 27.8 s against 30 times
/// the single office's 0.34 s.
struct BoxTree {
    nodes: Vec<BoxNode>,
    items: Vec<u32>,
}

struct BoxNode {
    lo: DVec3,
    hi: DVec3,
    /// Range of `items` under the node.
    start: u32,
    end: u32,
    /// Children, or `u32::MAX` for a leaf.
    left: u32,
    right: u32,
}

impl BoxTree {
    const LEAF: usize = 8;

    fn new(boxes: &[(DVec3, DVec3)]) -> BoxTree {
        let mut tree = BoxTree {
            nodes: Vec::new(),
            items: (0..boxes.len() as u32).collect(),
        };
        if !boxes.is_empty() {
            tree.build(boxes, 0, boxes.len());
        }
        tree
    }

    fn build(&mut self, boxes: &[(DVec3, DVec3)], start: usize, end: usize) -> u32 {
        let slice = &mut self.items[start..end];
        let (mut lo, mut hi) = (DVec3::splat(f64::INFINITY), DVec3::splat(f64::NEG_INFINITY));
        let (mut clo, mut chi) = (lo, hi);
        for &i in slice.iter() {
            let (a, b) = boxes[i as usize];
            lo = lo.min(a);
            hi = hi.max(b);
            clo = clo.min((a + b) * 0.5);
            chi = chi.max((a + b) * 0.5);
        }
        let index = self.nodes.len() as u32;
        self.nodes.push(BoxNode {
            lo,
            hi,
            start: start as u32,
            end: end as u32,
            left: u32::MAX,
            right: u32::MAX,
        });
        if end - start > Self::LEAF {
            let axis = crate::math::longest_axis(chi - clo);
            let mid = (end - start) / 2;
            let centre = |i: u32| {
                let (a, b) = boxes[i as usize];
                a[axis] + b[axis]
            };
            slice.select_nth_unstable_by(mid, |&a, &b| centre(a).total_cmp(&centre(b)));
            let left = self.build(boxes, start, start + mid);
            let right = self.build(boxes, start + mid, end);
            self.nodes[index as usize].left = left;
            self.nodes[index as usize].right = right;
        }
        index
    }

    /// Push the boxes that meet the closed box `lo`-`hi` onto `out`, in no order.
    fn overlapping(&self, boxes: &[(DVec3, DVec3)], lo: DVec3, hi: DVec3, out: &mut Vec<u32>) {
        let meets = |a: DVec3, b: DVec3| {
            a.x <= hi.x && b.x >= lo.x && a.y <= hi.y && b.y >= lo.y && a.z <= hi.z && b.z >= lo.z
        };
        if self.nodes.is_empty() {
            return;
        }
        let mut stack = vec![0u32];
        while let Some(k) = stack.pop() {
            let node = &self.nodes[k as usize];
            if !meets(node.lo, node.hi) {
                continue;
            }
            if node.left == u32::MAX {
                for &i in &self.items[node.start as usize..node.end as usize] {
                    let (a, b) = boxes[i as usize];
                    if meets(a, b) {
                        out.push(i);
                    }
                }
            } else {
                stack.push(node.left);
                stack.push(node.right);
            }
        }
    }
}

/// Per receiver, its contact segments and the triangles lying in its plane, in its own frame.
#[allow(clippy::type_complexity)]
fn contact_segments(
    scene: &Scene,
    frames: &[Option<Frame>],
    settings: &ConformSettings,
) -> Vec<(Vec<[DVec2; 2]>, Vec<Cover>)> {
    let tol = settings.tolerance_m;
    // Each triangle's surface, looked up once: hashing it for every candidate pair was a third
    // of the conference room's contact search (perf, 2026-12-16).
    let surfaces = Surfaces::of_scene(scene);
    let surface: Vec<(f64, usize)> = scene.triangles.iter().map(|t| surfaces.of(t)).collect();
    drop(surfaces);
    let n = scene.triangles.len();
    let boxes: Vec<(DVec3, DVec3)> = scene
        .triangles
        .iter()
        .map(|t| {
            // Grown by the contact tolerance, or by the gap under which the triangle covers a
            // parallel one, whichever is larger (`COVER_GAP_SHARE`).
            let [a, b, c] = t.positions;
            let reach = tol.max(COVER_GAP_SHARE * width(&t.positions));
            (
                a.min(b).min(c) - DVec3::splat(reach),
                a.max(b).max(c) + DVec3::splat(reach),
            )
        })
        .collect();
    // Candidates come in the order of their boxes' lower x (ties by index), the order of the
    // sort-and-sweep this search used until session 11, so that the pieces are the same to
    // the last bit; a tree finds them (`BoxTree`).
    let mut order: Vec<u32> = (0..n as u32).collect();
    order.sort_by(|&a, &b| boxes[a as usize].0.x.total_cmp(&boxes[b as usize].0.x));
    let mut rank = vec![0u32; n];
    for (r, &i) in order.iter().enumerate() {
        rank[i as usize] = r as u32;
    }
    drop(order);
    let tree = BoxTree::new(&boxes);
    (0..n)
        .into_par_iter()
        .map(|i| {
            let Some(frame) = &frames[i] else {
                return (Vec::new(), Vec::new());
            };
            let p = scene.triangles[i].positions;
            let longest = (0..3)
                .map(|k| (p[(k + 1) % 3] - p[k]).length())
                .fold(0.0, f64::max);
            // A small receiver is split only by what lies on it (a cover's outline is a total
            // discontinuity), not by what touches or pierces it.
            let small = longest <= settings.min_receiver_edge_m;
            let (lo, hi) = boxes[i];
            let mut found: Vec<[DVec2; 2]> = Vec::new();
            let mut covers: Vec<Cover> = Vec::new();
            let mut candidates = Vec::new();
            tree.overlapping(&boxes, lo, hi, &mut candidates);
            candidates.sort_unstable_by_key(|&j| rank[j as usize]);
            for j in candidates {
                let j = j as usize;
                if j == i {
                    continue;
                }
                let material = scene.material_of(j);
                let b = Other {
                    positions: &scene.triangles[j].positions,
                    double_sided: material.double_sided,
                    transmits: material.transmission > 0.0,
                };
                let areas = (surface[i], surface[j]);
                let (segments, cover) = contact(frame, &b, areas, tol);
                if small && cover.is_none() {
                    continue;
                }
                found.extend(
                    segments
                        .into_iter()
                        .filter(|s| s[0].distance(s[1]) >= settings.min_segment_m),
                );
                covers.extend(cover);
            }
            (dedupe(found, tol), covers)
        })
        .collect()
}

/// A triangle lying in a receiver's plane (within the tolerance), in the receiver's frame, and
/// which of the receiver's sides it covers: a side is covered where the other triangle lies on
/// that side of it (or, exactly in the plane, is the smaller one) and has a lit side facing the
/// same way, so that light arriving there lands on it instead.
#[derive(Clone, Copy)]
struct Cover {
    corners: [DVec2; 3],
    sides: [bool; 2],
    /// In the receiver's plane (within the contact tolerance), not parallel over a gap.
    coincident: bool,
}

/// Which sides of receiver `a` (area `area_a`, index `i`) the coplanar triangle `b` (index `j`)
/// covers, given `b`'s mean offset from `a`'s plane along `a`'s normal and its facing.
fn covered_by(
    offset: f64,
    facing: f64,
    b_double_sided: bool,
    (area_a, i): (f64, usize),
    (area_b, j): (f64, usize),
    tie: f64,
) -> [bool; 2] {
    // On a side by more than rounding, or exactly in the plane and the smaller surface (a
    // picture on its wall; the surface's index breaks a tie). Surfaces, not triangles, are
    // compared: two coplanar layers triangulated differently must agree everywhere on which is
    // on top, or both would vanish where each is under a larger triangle of the other.
    let on = |sign: f64| {
        let o = sign * offset;
        o > tie || (o.abs() <= tie && (area_b < area_a || (area_b == area_a && j < i)))
    };
    [
        on(1.0) && (b_double_sided || facing > 0.0),
        on(-1.0) && (b_double_sided || facing < 0.0),
    ]
}

/// A triangle's smallest altitude, metres.
fn width(p: &[DVec3; 3]) -> f64 {
    let longest = (0..3)
        .map(|k| (p[(k + 1) % 3] - p[k]).length())
        .fold(0.0, f64::max);
    if longest > 0.0 {
        2.0 * triangle_area(p[0], p[1], p[2]) / longest
    } else {
        0.0
    }
}

fn area(t: &Triangle) -> f64 {
    let [a, b, c] = t.positions;
    triangle_area(a, b, c)
}

/// The surfaces of the scene (glTF primitives in their nodes, by material), with their areas: which of two
/// coplanar surfaces lies on top when neither is in front of the other.
struct Surfaces {
    index: HashMap<(u32, u32, u32, u32), (f64, usize)>,
}

impl Surfaces {
    fn of_scene(scene: &Scene) -> Surfaces {
        let mut index: HashMap<(u32, u32, u32, u32), (f64, usize)> = HashMap::new();
        for t in &scene.triangles {
            let key = (
                t.source.node,
                t.source.mesh,
                t.source.primitive,
                t.material.0,
            );
            let next = index.len();
            index.entry(key).or_insert((0.0, next)).0 += area(t);
        }
        Surfaces { index }
    }

    /// The area and index of a triangle's surface.
    fn of(&self, t: &Triangle) -> (f64, usize) {
        self.index
            .get(&(
                t.source.node,
                t.source.mesh,
                t.source.primitive,
                t.material.0,
            ))
            .copied()
            .unwrap_or((area(t), usize::MAX))
    }
}

/// A parallel triangle nearer to a receiver than this share of its own width (its smallest
/// altitude) covers it even beyond the contact tolerance: a luminaire panel 1 cm under a
/// ceiling, a picture standing off its wall. Why the share is safe: under a parallel cover of
/// width w at gap g the light reaching the covered part through the slits around it is, on
/// average, g / w of what an open surface there receives (the point-to-half-plane configuration
/// factor 0.5 (1 - x / sqrt(x^2 + g^2)) integrates to g / 2 per edge), so leaving that part out
/// loses at most 5% of its light, while meshing across the outline put the dark of the covered
/// part into the lit vertices beside it (the shared Cornell box's ceiling around its light: the
/// viewer's largest errors, 44%).
const COVER_GAP_SHARE: f64 = 0.05;

/// Another triangle, as a possible contact of a receiver.
struct Other<'a> {
    positions: &'a [DVec3; 3],
    double_sided: bool,
    /// Glazing: light passes through it, so it covers nothing beyond the contact tolerance.
    transmits: bool,
}

/// The contacts of triangle `b` on the receiver of `frame`, as segments in the frame, clipped to
/// the receiver and not lying along its edges; and `b` as a cover when it lies in the plane
/// (within `tol`, or parallel within `COVER_GAP_SHARE` of its width).
fn contact(
    frame: &Frame,
    other: &Other,
    areas: ((f64, usize), (f64, usize)),
    tol: f64,
) -> (Vec<[DVec2; 2]>, Option<Cover>) {
    let b = other.positions;
    let d: [f64; 3] = b.map(|p| (p - frame.origin).dot(frame.normal));
    let s: [i32; 3] = d.map(|x| {
        if x > tol {
            1
        } else if x < -tol {
            -1
        } else {
            0
        }
    });
    let facing = (b[1] - b[0])
        .cross(b[2] - b[0])
        .normalize_or_zero()
        .dot(frame.normal);
    let near_parallel = || {
        let gap = COVER_GAP_SHARE * width(b);
        !other.transmits
            && facing.abs() >= 0.99
            && (s.iter().all(|&x| x >= 0) || s.iter().all(|&x| x <= 0))
            && d.iter().all(|x| x.abs() <= gap)
    };
    let mut raw: Vec<[DVec3; 2]> = Vec::new();
    let mut cover = None;
    if s == [0, 0, 0] || near_parallel() {
        // In the receiver's plane: its edges (a coplanar overlap's outline).
        if facing.abs() < 0.99 {
            return (Vec::new(), None);
        }
        for k in 0..3 {
            raw.push([b[k], b[(k + 1) % 3]]);
        }
        let offset = (d[0] + d[1] + d[2]) / 3.0;
        cover = Some(Cover {
            coincident: s == [0, 0, 0],
            corners: b.map(|p| frame.local(p)),
            sides: covered_by(
                offset,
                facing,
                other.double_sided,
                areas.0,
                areas.1,
                tol * 1e-3,
            ),
        });
    } else {
        // Where b meets the plane: its vertices on it and its edges' crossings.
        let mut points: Vec<DVec3> = Vec::new();
        for k in 0..3 {
            if s[k] == 0 {
                points.push(b[k]);
            }
            let l = (k + 1) % 3;
            if s[k] * s[l] < 0 {
                let t = d[k] / (d[k] - d[l]);
                points.push(b[k] + (b[l] - b[k]) * t);
            }
        }
        if points.len() < 2 {
            return (Vec::new(), None);
        }
        // The two farthest apart span the crossing.
        let (mut best, mut pair) = (0.0, (0, 1));
        for x in 0..points.len() {
            for y in x + 1..points.len() {
                let len = (points[x] - points[y]).length_squared();
                if len > best {
                    (best, pair) = (len, (x, y));
                }
            }
        }
        raw.push([points[pair.0], points[pair.1]]);
    }
    let segments = raw
        .into_iter()
        .filter_map(|[p, q]| clip(frame, frame.local(p), frame.local(q), tol))
        .collect();
    (segments, cover)
}

/// Clip the segment `p q` to the receiver triangle (2D); `None` when nothing longer than `tol`
/// is left or what is left runs along one of the triangle's edges.
fn clip(frame: &Frame, mut p: DVec2, mut q: DVec2, tol: f64) -> Option<[DVec2; 2]> {
    let c = frame.corners;
    for k in 0..3 {
        let (a, b) = (c[k], c[(k + 1) % 3]);
        let edge = b - a;
        let inward = DVec2::new(-edge.y, edge.x).normalize_or_zero();
        let (dp, dq) = ((p - a).dot(inward), (q - a).dot(inward));
        // Along this edge (the neighbour's side of a shared edge), or outside it: no contact.
        if (dp.abs() <= tol && dq.abs() <= tol) || (dp < 0.0 && dq < 0.0) {
            return None;
        }
        // Cyrus-Beck: the end outside moves to the edge.
        if dp < 0.0 {
            p = p + (q - p) * (dp / (dp - dq));
        } else if dq < 0.0 {
            q = q + (p - q) * (dq / (dq - dp));
        }
    }
    ((q - p).length() > tol).then_some([p, q])
}

/// Drop segments that repeat another within `tol` (a contact found from two triangles of one
/// quad, say).
fn dedupe(segments: Vec<[DVec2; 2]>, tol: f64) -> Vec<[DVec2; 2]> {
    let mut out: Vec<[DVec2; 2]> = Vec::new();
    for s in segments {
        let same = |o: &[DVec2; 2]| {
            (o[0].distance(s[0]) <= tol && o[1].distance(s[1]) <= tol)
                || (o[0].distance(s[1]) <= tol && o[1].distance(s[0]) <= tol)
        };
        if !out.iter().any(same) {
            out.push(s);
        }
    }
    out
}

/// The key of an undirected edge: its endpoints' quantised positions, in order.
type EdgeKey = ([i64; 3], [i64; 3]);

fn quantise(p: DVec3, quantum: f64) -> [i64; 3] {
    (p / quantum).round().as_i64vec3().to_array()
}

/// The edge `a b` as a key and its endpoints in key order.
fn edge_key(a: DVec3, b: DVec3, quantum: f64) -> (EdgeKey, DVec3, DVec3) {
    let (ka, kb) = (quantise(a, quantum), quantise(b, quantum));
    if ka <= kb {
        ((ka, kb), a, b)
    } else {
        ((kb, ka), b, a)
    }
}

/// Quantum of the edge keys: far below any contact, far above rounding.
fn key_quantum(tol: f64) -> f64 {
    tol * 1e-3
}

/// Where contacts end on triangles' edges: per edge, the parameters (from the edge's first
/// endpoint in key order) of the points every triangle along that edge must have.
fn edge_points(
    scene: &Scene,
    frames: &[Option<Frame>],
    segments: &[Vec<[DVec2; 2]>],
    tol: f64,
) -> HashMap<EdgeKey, Vec<f64>> {
    let quantum = key_quantum(tol);
    let mut out: HashMap<EdgeKey, Vec<f64>> = HashMap::new();
    for (i, segs) in segments.iter().enumerate() {
        let Some(frame) = &frames[i] else { continue };
        let p = scene.triangles[i].positions;
        for s in segs {
            for q in s {
                for k in 0..3 {
                    let (a2, b2) = (frame.corners[k], frame.corners[(k + 1) % 3]);
                    let edge = b2 - a2;
                    let t = (*q - a2).dot(edge) / edge.length_squared();
                    let off = (a2 + edge * t).distance(*q);
                    if off > tol || t * edge.length() <= tol || (1.0 - t) * edge.length() <= tol {
                        continue;
                    }
                    let (key, lo, _) = edge_key(p[k], p[(k + 1) % 3], quantum);
                    let t = if lo == p[k] { t } else { 1.0 - t };
                    let list = out.entry(key).or_default();
                    let len = edge.length();
                    if !list.iter().any(|&u| (u - t).abs() * len <= tol) {
                        list.push(t);
                    }
                }
            }
        }
    }
    out
}

/// The points contacts put on the edges of triangle `t`, in world space (computed from each
/// edge's endpoints in key order, so that both triangles along an edge get the same bits).
fn edge_points_of(t: &Triangle, points: &HashMap<EdgeKey, Vec<f64>>, tol: f64) -> Vec<DVec3> {
    let mut out = Vec::new();
    if points.is_empty() {
        return out;
    }
    let p = t.positions;
    for k in 0..3 {
        let (key, lo, hi) = edge_key(p[k], p[(k + 1) % 3], key_quantum(tol));
        if let Some(list) = points.get(&key) {
            out.extend(list.iter().map(|&u| lo + (hi - lo) * u));
        }
    }
    out
}

/// Re-triangulate triangle `t` in its plane with `segments` as constraints and `boundary` points
/// on its edges; `None` when the triangulation fails.
fn split(
    t: &Triangle,
    frame: &Frame,
    segments: &[[DVec2; 2]],
    boundary: &[DVec3],
    tol: f64,
    spacing: f64,
) -> Option<(Vec<Triangle>, Vec<[DVec3; 2]>)> {
    let mut cdt: ConstrainedDelaunayTriangulation<Point2<f64>> =
        ConstrainedDelaunayTriangulation::new();
    // World positions of the vertices that must keep theirs exactly (corners, edge points).
    let mut exact: HashMap<usize, DVec3> = HashMap::new();
    for k in 0..3 {
        let c = frame.corners[k];
        let v = cdt.insert(Point2::new(c.x, c.y)).ok()?;
        exact.insert(v.index(), t.positions[k]);
    }
    // Points closer than the tolerance are one point: no sliver between near-twins.
    let mut placed: Vec<(DVec2, spade::handles::FixedVertexHandle)> = Vec::new();
    for k in 0..3 {
        placed.push((
            frame.corners[k],
            spade::handles::FixedVertexHandle::from_index(k),
        ));
    }
    let mut place = |cdt: &mut ConstrainedDelaunayTriangulation<Point2<f64>>, q: DVec2| {
        if let Some(&(_, v)) = placed.iter().find(|(p, _)| p.distance(q) <= tol) {
            return Some(v);
        }
        let v = cdt.insert(Point2::new(q.x, q.y)).ok()?;
        placed.push((q, v));
        Some(v)
    };
    for &q in boundary {
        let v = place(&mut cdt, frame.local(q))?;
        exact.entry(v.index()).or_insert(q);
    }
    for s in segments {
        let a = place(&mut cdt, s[0])?;
        let b = place(&mut cdt, s[1])?;
        if a != b {
            cdt.add_constraint_and_split(a, b, |p| p);
        }
    }
    // Well-shaped pieces: without points inside, the triangulation fans out from each contact
    // point to the far corners, and a long sliver carries that point's light along its whole
    // length (dark streaks on a wall from a cabinet's corners). A grid of points at the base
    // element spacing, none near an edge or a constraint, keeps the pieces compact.
    for q in interior_grid(frame, segments, spacing) {
        place(&mut cdt, q)?;
    }
    let longest = (0..3)
        .map(|k| (t.positions[(k + 1) % 3] - t.positions[k]).length())
        .fold(0.0, f64::max);
    let mut out = Vec::new();
    for face in cdt.inner_faces() {
        let vs = face.vertices();
        let local: [DVec2; 3] = vs.map(|v| {
            let p = v.position();
            DVec2::new(p.x, p.y)
        });
        let centre = (local[0] + local[1] + local[2]) / 3.0;
        let (u, v) = frame.barycentric(centre);
        if u < -1e-9 || v < -1e-9 || u + v > 1.0 + 1e-9 {
            continue;
        }
        let world: [DVec3; 3] = [0, 1, 2].map(|k| {
            exact
                .get(&vs[k].fix().index())
                .copied()
                .unwrap_or_else(|| frame.world(local[k]))
        });
        let area = triangle_area(world[0], world[1], world[2]);
        // Also drops a NaN area.
        if area.partial_cmp(&(1e-10 * longest * longest)) != Some(std::cmp::Ordering::Greater) {
            continue;
        }
        // Wound like the receiver (the frame's e1 x e2 is its normal, and the faces are
        // counter-clockwise in it).
        let winding = (world[1] - world[0])
            .cross(world[2] - world[0])
            .dot(frame.normal);
        let (world, local) = if winding >= 0.0 {
            (world, local)
        } else {
            (
                [world[0], world[2], world[1]],
                [local[0], local[2], local[1]],
            )
        };
        let uvs = t
            .uvs
            .iter()
            .map(|set| {
                local.map(|q| {
                    let (u, v) = frame.barycentric(q);
                    set[0] * (1.0 - u - v) + set[1] * u + set[2] * v
                })
            })
            .collect();
        out.push(Triangle {
            positions: world,
            uvs,
            material: t.material,
            source: t.source,
        });
    }
    // The constraint edges, where the light may jump: the mesh keeps its smoothing regions
    // apart across them.
    let mut edges = Vec::new();
    for e in cdt.undirected_edges() {
        if !e.is_constraint_edge() {
            continue;
        }
        let [a, b] = e.vertices();
        let world =
            |v: spade::handles::VertexHandle<'_, Point2<f64>, (), spade::CdtEdge<()>, ()>| {
                let q = v.position();
                exact
                    .get(&v.fix().index())
                    .copied()
                    .unwrap_or_else(|| frame.world(DVec2::new(q.x, q.y)))
            };
        edges.push([world(a), world(b)]);
    }
    (!out.is_empty()).then_some((out, edges))
}

/// Hard shadow boundaries (discontinuity meshing, Heckbert 1992; Lischinski, Tampieri and
/// Greenberg 1992): per receiver triangle, the segments where the shadows of occluders' silhouette
/// edges fall on it, from every point, spot and directional light (the sun's 0.27 degree disk
/// gives a penumbra a hundredth of the occluder's distance wide, centred on this line). Area
/// sources get none: their penumbrae are left to adaptive refinement.
///
/// An edge is a silhouette seen from a light when the two triangles that share it fold to the
/// same side of the plane through the edge and the light (whatever their winding), or when it
/// bounds its surface. Its shadow is found by rays from the light past points along it; each
/// receiver so met gets the edge projected from the light onto its plane (`clip` trims it to
/// the receiver later). Edges shorter than `min_segment_m` cast none.
pub fn shadow_segments(
    scene: &Scene,
    vis: &Visibility,
    settings: &ConformSettings,
) -> Vec<Vec<[DVec3; 2]>> {
    let n = scene.triangles.len();
    let mut out: Vec<Vec<[DVec3; 2]>> = vec![Vec::new(); n];
    let sources: Vec<Source> = scene
        .lights
        .iter()
        .map(|l| match *l {
            Light::Point { position, .. }
            | Light::Spot { position, .. }
            | Light::Goniometric { position, .. } => Source::At(position),
            Light::Directional { direction, .. } => Source::Along(direction.normalize_or_zero()),
        })
        .collect();
    if sources.is_empty() {
        return out;
    }
    let edges = shared_edges(scene, key_quantum(settings.tolerance_m));
    let found: Vec<(usize, [DVec3; 2])> = sources
        .iter()
        .flat_map(|source| {
            edges
                .par_iter()
                .filter(|e| e.a.distance(e.b) >= settings.min_segment_m)
                .flat_map_iter(|e| edge_shadow(scene, vis, source, e))
                .collect::<Vec<_>>()
        })
        .collect();
    for (r, s) in found {
        out[r].push(s);
    }
    out
}

/// Where light comes from: a point, or a direction of travel.
#[derive(Clone, Copy)]
enum Source {
    At(DVec3),
    Along(DVec3),
}

impl Source {
    /// Unit direction of travel of the light through `x`.
    fn through(self, x: DVec3) -> DVec3 {
        match self {
            Source::At(p) => (x - p).normalize_or_zero(),
            Source::Along(d) => d,
        }
    }
}

/// An edge of the scene with the third corners of the triangles that share it.
struct SharedEdge {
    a: DVec3,
    b: DVec3,
    thirds: Vec<DVec3>,
    triangles: Vec<u32>,
}

/// Every edge of the scene once, welded at `quantum`.
fn shared_edges(scene: &Scene, quantum: f64) -> Vec<SharedEdge> {
    let mut map: HashMap<EdgeKey, SharedEdge> = HashMap::new();
    for (t, tri) in scene.triangles.iter().enumerate() {
        let p = tri.positions;
        for k in 0..3 {
            let (key, a, b) = edge_key(p[k], p[(k + 1) % 3], quantum);
            let e = map.entry(key).or_insert(SharedEdge {
                a,
                b,
                thirds: Vec::new(),
                triangles: Vec::new(),
            });
            e.thirds.push(p[(k + 2) % 3]);
            e.triangles.push(t as u32);
        }
    }
    let mut edges: Vec<SharedEdge> = map.into_values().collect();
    // A fixed order, so that the bake does not depend on the hash map's.
    edges.sort_by(|x, y| {
        (x.a.x, x.a.y, x.a.z, x.b.x, x.b.y, x.b.z)
            .partial_cmp(&(y.a.x, y.a.y, y.a.z, y.b.x, y.b.y, y.b.z))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    edges
}

/// The shadow of edge `e` from `source` on the receivers it falls on, if `e` is a silhouette.
fn edge_shadow(
    scene: &Scene,
    vis: &Visibility,
    source: &Source,
    e: &SharedEdge,
) -> Vec<(usize, [DVec3; 2])> {
    let mid = (e.a + e.b) * 0.5;
    let toward = -source.through(mid);
    let plane = (e.b - e.a).cross(toward);
    if plane.length_squared() == 0.0 {
        return Vec::new();
    }
    let side = |x: DVec3| (x - e.a).dot(plane).signum();
    let silhouette = e.thirds.len() != 2 || side(e.thirds[0]) == side(e.thirds[1]);
    if !silhouette {
        return Vec::new();
    }
    let mut receivers: Vec<usize> = Vec::new();
    for t in [0.1, 0.3, 0.5, 0.7, 0.9] {
        let x = e.a + (e.b - e.a) * t;
        let d = source.through(x);
        // From just past the edge, away from the light.
        let Some(hit) = vis.intersect(x + d * (3.0 * vis.epsilon_at(x)), d) else {
            continue;
        };
        let r = hit.triangle as usize;
        if !e.triangles.contains(&hit.triangle) && !receivers.contains(&r) {
            receivers.push(r);
        }
    }
    receivers
        .into_iter()
        .filter_map(|r| {
            let [r0, r1, r2] = scene.triangles[r].positions;
            let n = (r1 - r0).cross(r2 - r0).normalize_or_zero();
            let project = |x: DVec3| {
                let d = source.through(x);
                let along = d.dot(n);
                if along.abs() < 1e-9 {
                    return None;
                }
                let s = (r0 - x).dot(n) / along;
                (s > 0.0).then(|| x + d * s)
            };
            Some((r, [project(e.a)?, project(e.b)?]))
        })
        .collect()
}

/// Points on a square grid of `spacing` (in the frame) inside the receiver, at least a quarter
/// of the spacing from its edges and from every segment.
fn interior_grid(frame: &Frame, segments: &[[DVec2; 2]], spacing: f64) -> Vec<DVec2> {
    let c = frame.corners;
    let (lo, hi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
    if !(spacing > 0.0) || ((hi - lo) / spacing).max_element() > 1e3 {
        return Vec::new();
    }
    let margin = 0.25 * spacing;
    let distance = |q: DVec2, a: DVec2, b: DVec2| {
        let ab = b - a;
        let t = ((q - a).dot(ab) / ab.length_squared().max(f64::MIN_POSITIVE)).clamp(0.0, 1.0);
        q.distance(a + ab * t)
    };
    let mut out = Vec::new();
    let mut y = (lo.y / spacing).floor() * spacing;
    while y <= hi.y {
        let mut x = (lo.x / spacing).floor() * spacing;
        while x <= hi.x {
            let q = DVec2::new(x, y);
            let clear = (0..3).all(|k| distance(q, c[k], c[(k + 1) % 3]) > margin)
                && segments.iter().all(|s| distance(q, s[0], s[1]) > margin);
            let (u, v) = frame.barycentric(q);
            if clear && u > 0.0 && v > 0.0 && u + v < 1.0 {
                out.push(q);
            }
            x += spacing;
        }
        y += spacing;
    }
    out
}

/// Per triangle, its front and back side: hidden from all light (see the module's
/// documentation). A back side counts only for double-sided materials.
pub fn hidden_sides(
    scene: &Scene,
    vis: &Visibility,
    covered: &[[bool; 2]],
    seed: u64,
) -> Vec<[bool; 2]> {
    let normals: Vec<DVec3> = scene
        .triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.positions;
            (b - a).cross(c - a).normalize_or_zero()
        })
        .collect();
    // A ray meets a lit side: double-sided, or against the front normal.
    let lit = |t: u32, d: DVec3| {
        scene.material_of(t as usize).double_sided || d.dot(normals[t as usize]) < 0.0
    };
    (0..scene.triangles.len())
        .into_par_iter()
        .map(|i| {
            let double = scene.material_of(i).double_sided;
            let n = normals[i];
            let mut sides = [false; 2];
            for (side, normal) in [(0, n), (1, -n)] {
                if side == 1 && !double {
                    continue;
                }
                if normal == DVec3::ZERO {
                    continue;
                }
                if covered.get(i).is_some_and(|c| c[side]) {
                    sides[side] = true;
                    continue;
                }
                let key =
                    seed ^ ((i as u64) << 1 | side as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15);
                sides[side] = seven_points(&scene.triangles[i].positions)
                    .iter()
                    .all(|&p| point_hidden(vis, p, normal, key, &lit));
            }
            sides
        })
        .collect()
}

/// The 7 sample points of a triangle (`math::seven_points`), pulled a hundredth of the way
/// toward the centroid so that none lies on an edge.
fn seven_points(p: &[DVec3; 3]) -> [DVec3; 7] {
    let c = (p[0] + p[1] + p[2]) / 3.0;
    crate::math::seven_points(p).map(|q| q + (c - q) * 0.01)
}

/// Whether no light reaches point `p` facing `n`: at least 15 of 16 cosine rays meet unlit
/// sides. (Covers are found exactly, by geometry, in `conform`: a ray dropped onto the point
/// could meet either of two coplanar layers.)
fn point_hidden(
    vis: &Visibility,
    p: DVec3,
    n: DVec3,
    key: u64,
    lit: &(dyn Fn(u32, DVec3) -> bool + Sync),
) -> bool {
    const RAYS: u32 = 16;
    let origin = vis.offset(p, n);
    let rotation = hash_offset(key);
    let mut unlit = 0;
    for k in 0..RAYS {
        let (a, b) = r2_point(k, rotation);
        let d = cosine_direction(n, a, b);
        match vis.intersect(origin, d) {
            Some(hit) if !lit(hit.triangle, d) => unlit += 1,
            _ => {}
        }
        if k + 1 - unlit > 1 {
            return false;
        }
    }
    unlit >= RAYS - 1
}
