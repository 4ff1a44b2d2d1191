//! Each receiver re-triangulated along its segments and its neighbours' edge points by a
//! constrained Delaunay triangulation (`spade`), so that neighbours keep sharing their edges.

use super::frame::Frame;
use crate::math::{triangle_area, DVec2, DVec3};
use crate::scene::{Scene, Triangle};
use spade::{ConstrainedDelaunayTriangulation, Point2, Triangulation};
use std::collections::HashMap;

/// Run `f` with the panics of the triangulation (spade asserts on some degenerate constraint
/// sets; `conform` catches them, keeps the triangle whole and counts it in
/// `ConformStats::failures`) kept off the terminal: a caught panic is not the user's business,
/// and the default hook printed a backtrace for each (two on the conference room at medium).
/// Every other panic still reaches the hook that was installed before.
pub(super) fn quiet_triangulation<T>(f: impl FnOnce() -> T) -> T {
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

/// The key of an undirected edge: its endpoints' quantised positions, in order.
pub(super) type EdgeKey = ([i64; 3], [i64; 3]);

pub(super) fn quantise(p: DVec3, quantum: f64) -> [i64; 3] {
    (p / quantum).round().as_i64vec3().to_array()
}

/// The edge `a b` as a key and its endpoints in key order.
pub(super) fn edge_key(a: DVec3, b: DVec3, quantum: f64) -> (EdgeKey, DVec3, DVec3) {
    let (ka, kb) = (quantise(a, quantum), quantise(b, quantum));
    if ka <= kb {
        ((ka, kb), a, b)
    } else {
        ((kb, ka), b, a)
    }
}

/// Quantum of the edge keys: far below any contact, far above rounding.
pub(super) fn key_quantum(tol: f64) -> f64 {
    tol * 1e-3
}

/// Where contacts end on triangles' edges: per edge, the parameters (from the edge's first
/// endpoint in key order) of the points every triangle along that edge must have.
pub(super) fn edge_points(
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
pub(super) fn edge_points_of(
    t: &Triangle,
    points: &HashMap<EdgeKey, Vec<f64>>,
    tol: f64,
) -> Vec<DVec3> {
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

/// The receiver's constrained Delaunay triangulation in its frame.
type Cdt = ConstrainedDelaunayTriangulation<Point2<f64>>;

/// Re-triangulate triangle `t` in its plane with `segments` as constraints and `boundary` points
/// on its edges; `None` when the triangulation fails.
pub(super) fn split(
    t: &Triangle,
    frame: &Frame,
    segments: &[[DVec2; 2]],
    boundary: &[DVec3],
    tol: f64,
    spacing: f64,
) -> Option<(Vec<Triangle>, Vec<[DVec3; 2]>)> {
    let (cdt, exact) = triangulate(t, frame, segments, boundary, tol, spacing)?;
    let out = pieces(&cdt, &exact, t, frame);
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

/// The triangulation of `t`'s corners, its `boundary` points, the `segments` as constraints
/// and an interior grid at `spacing`, points nearer than `tol` taken as one; with the world
/// positions of the vertices that must keep theirs exactly (corners, edge points).
fn triangulate(
    t: &Triangle,
    frame: &Frame,
    segments: &[[DVec2; 2]],
    boundary: &[DVec3],
    tol: f64,
    spacing: f64,
) -> Option<(Cdt, HashMap<usize, DVec3>)> {
    let mut cdt: Cdt = ConstrainedDelaunayTriangulation::new();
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
    let mut place = |cdt: &mut Cdt, q: DVec2| {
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
    Some((cdt, exact))
}

/// The triangulation's faces inside `t` as pieces of it: wound like `t`, with its material,
/// source and interpolated texture coordinates; faces of no area left out.
fn pieces(cdt: &Cdt, exact: &HashMap<usize, DVec3>, t: &Triangle, frame: &Frame) -> Vec<Triangle> {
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
    out
}

/// Points on a square grid of `spacing` (in the frame) inside the receiver, at least a quarter
/// of the spacing from its edges and from every segment.
pub(super) fn interior_grid(frame: &Frame, segments: &[[DVec2; 2]], spacing: f64) -> Vec<DVec2> {
    let c = frame.corners;
    let (lo, hi) = (c[0].min(c[1]).min(c[2]), c[0].max(c[1]).max(c[2]));
    // Negated on purpose: NaN fails the comparison and is refused too (docs/decisions.md).
    #[allow(clippy::neg_cmp_op_on_partial_ord)]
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
