//! Hard shadow lines of point, spot and directional lights: silhouette edges projected from the
//! light onto the receivers.

use super::settings::ConformSettings;
use super::split::edge_key;
use super::split::key_quantum;
use super::split::EdgeKey;
use crate::math::DVec3;
use crate::radiosity::visibility::Visibility;
use crate::scene::light::Light;
use crate::scene::Scene;
use rayon::prelude::*;
use std::collections::HashMap;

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
pub(super) enum Source {
    At(DVec3),
    Along(DVec3),
}

impl Source {
    /// Unit direction of travel of the light through `x`.
    pub(super) fn through(self, x: DVec3) -> DVec3 {
        match self {
            Source::At(p) => (x - p).normalize_or_zero(),
            Source::Along(d) => d,
        }
    }
}

/// An edge of the scene with the third corners of the triangles that share it.
pub(super) struct SharedEdge {
    pub(super) a: DVec3,
    pub(super) b: DVec3,
    pub(super) thirds: Vec<DVec3>,
    pub(super) triangles: Vec<u32>,
}

/// Every edge of the scene once, welded at `quantum`.
pub(super) fn shared_edges(scene: &Scene, quantum: f64) -> Vec<SharedEdge> {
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
pub(super) fn edge_shadow(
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
