//! Contact segments on each receiver from the triangles that touch, rest on or pierce it (within
//! the tolerance), and covers; candidates from a bounding-volume tree of the grown boxes.

use super::frame::Frame;
use super::settings::ConformSettings;
use crate::math::{triangle_area, DVec2, DVec3};
use crate::scene::{Scene, Triangle};
use rayon::prelude::*;
use std::collections::HashMap;

/// A bounding-volume tree over boxes: median splits of their centres along the longest
/// axis, up to `BoxTree::LEAF` boxes a leaf. Until a1e53d2 the contact search swept the
/// boxes sorted along x, and each receiver walked every box of its x slab: in a 6 x 5 block
/// of office copies, the five rooms of a column, and the split took 27.8 s against 30 times
/// the single office's 0.34 s.
pub(super) struct BoxTree {
    pub(super) nodes: Vec<BoxNode>,
    pub(super) items: Vec<u32>,
}

pub(super) struct BoxNode {
    pub(super) lo: DVec3,
    pub(super) hi: DVec3,
    /// Range of `items` under the node.
    pub(super) start: u32,
    pub(super) end: u32,
    /// Children, or `u32::MAX` for a leaf.
    pub(super) left: u32,
    pub(super) right: u32,
}

impl BoxTree {
    pub(super) const LEAF: usize = 8;

    pub(super) fn new(boxes: &[(DVec3, DVec3)]) -> BoxTree {
        let mut tree = BoxTree {
            nodes: Vec::new(),
            items: (0..boxes.len() as u32).collect(),
        };
        if !boxes.is_empty() {
            tree.build(boxes, 0, boxes.len());
        }
        tree
    }

    pub(super) fn build(&mut self, boxes: &[(DVec3, DVec3)], start: usize, end: usize) -> u32 {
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
    pub(super) fn overlapping(
        &self,
        boxes: &[(DVec3, DVec3)],
        lo: DVec3,
        hi: DVec3,
        out: &mut Vec<u32>,
    ) {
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
// Long: one parallel pass per receiver whose candidates, segments and covers share its frame.
pub(super) fn contact_segments(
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
    // sort-and-sweep this search used until a1e53d2, so that the pieces are the same to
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
pub(super) struct Cover {
    pub(super) corners: [DVec2; 3],
    pub(super) sides: [bool; 2],
    /// In the receiver's plane (within the contact tolerance), not parallel over a gap.
    pub(super) coincident: bool,
}

/// Which sides of receiver `a` (area `area_a`, index `i`) the coplanar triangle `b` (index `j`)
/// covers, given `b`'s mean offset from `a`'s plane along `a`'s normal and its facing.
pub(super) fn covered_by(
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
pub(super) fn width(p: &[DVec3; 3]) -> f64 {
    let longest = (0..3)
        .map(|k| (p[(k + 1) % 3] - p[k]).length())
        .fold(0.0, f64::max);
    if longest > 0.0 {
        2.0 * triangle_area(p[0], p[1], p[2]) / longest
    } else {
        0.0
    }
}

pub(super) fn area(t: &Triangle) -> f64 {
    let [a, b, c] = t.positions;
    triangle_area(a, b, c)
}

/// The surfaces of the scene (glTF primitives in their nodes, by material), with their areas: which of two
/// coplanar surfaces lies on top when neither is in front of the other.
pub(super) struct Surfaces {
    pub(super) index: HashMap<(u32, u32, u32, u32), (f64, usize)>,
}

impl Surfaces {
    pub(super) fn of_scene(scene: &Scene) -> Surfaces {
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
    pub(super) fn of(&self, t: &Triangle) -> (f64, usize) {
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
pub(super) const COVER_GAP_SHARE: f64 = 0.05;

/// Another triangle, as a possible contact of a receiver.
pub(super) struct Other<'a> {
    pub(super) positions: &'a [DVec3; 3],
    pub(super) double_sided: bool,
    /// Glazing: light passes through it, so it covers nothing beyond the contact tolerance.
    pub(super) transmits: bool,
}

/// The contacts of triangle `b` on the receiver of `frame`, as segments in the frame, clipped to
/// the receiver and not lying along its edges; and `b` as a cover when it lies in the plane
/// (within `tol`, or parallel within `COVER_GAP_SHARE` of its width).
// Long: one pair's geometry (piercing, touching, coplanar, parallel cover) tested in order on shared intersections.
pub(super) fn contact(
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
pub(super) fn clip(frame: &Frame, mut p: DVec2, mut q: DVec2, tol: f64) -> Option<[DVec2; 2]> {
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
pub(super) fn dedupe(segments: Vec<[DVec2; 2]>, tol: f64) -> Vec<[DVec2; 2]> {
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
