//! What import removes or warns about once the scene is read: exact duplicates, specks, outliers.

use crate::error::Warning;
use crate::math::{triangle_area, DVec3};
use crate::scene::Scene;
use std::collections::HashMap;

/// Drop triangles that repeat another one exactly (same corners, same facing): light would
/// land on both copies where only one surface exists. Back-to-back pairs (opposite facing)
/// are two surfaces and stay.
pub(super) fn remove_duplicates(scene: &mut Scene, warnings: &mut Vec<Warning>) {
    let weld = 1e-7 * scene.diagonal().max(f64::MIN_POSITIVE);
    let key = |p: DVec3| (p / weld).round().as_i64vec3().to_array();
    let mut seen: HashMap<[[i64; 3]; 3], usize> = HashMap::new();
    let mut removed: HashMap<(u32, u32), usize> = HashMap::new();
    let before = scene.triangles.len();
    let mut kept = Vec::with_capacity(before);
    for t in scene.triangles.drain(..) {
        let k = t.positions.map(key);
        // Rotate so the smallest corner leads: one key per cyclic order (same facing).
        let lead = (0..3).min_by_key(|&i| k[i]).unwrap_or(0);
        let canonical = [k[lead], k[(lead + 1) % 3], k[(lead + 2) % 3]];
        if seen.insert(canonical, kept.len()).is_some() {
            *removed
                .entry((t.source.mesh, t.source.primitive))
                .or_default() += 1;
            continue;
        }
        kept.push(t);
    }
    scene.triangles = kept;
    let mut places: Vec<_> = removed.into_iter().collect();
    places.sort();
    for ((mesh, primitive), count) in places {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!("{count} triangles repeat another triangle exactly (same corners, same facing) and were removed"),
        ));
    }
}

/// A triangle whose longest edge is under this share of the scene's diagonal is a speck.
pub const SPECK_SHARE: f64 = 1e-5;

/// Name the vertices far outside the scene's body (`Scene::outliers`), a warning per glTF
/// primitive: the scale the bake takes (element sizes, ray offsets, the speck limit) follows the
/// body, but the stray triangles stay in the scene, and are most often an export's mistake.
pub(super) fn warn_about_outliers(scene: &Scene, warnings: &mut Vec<Warning>) {
    let mut by_primitive: std::collections::BTreeMap<(u32, u32), (usize, DVec3)> =
        std::collections::BTreeMap::new();
    for (t, c) in scene.outliers() {
        let tri = &scene.triangles[t];
        let entry = by_primitive
            .entry((tri.source.mesh, tri.source.primitive))
            .or_insert((0, tri.positions[c]));
        entry.0 += 1;
    }
    for ((mesh, primitive), (count, first)) in by_primitive {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!(
                "{count} triangle corners lie far outside the rest of the scene (the first at {:.3}, {:.3}, {:.3} m; the rest spans {:.3} to {:.3} m): a stray vertex? Sizes follow the rest (diagonal {:.2} m)",
                first.x,
                first.y,
                first.z,
                scene.body_min,
                scene.body_max,
                scene.diagonal()
            ),
        ));
    }
}

/// Drop specks: triangles whose longest edge is under `SPECK_SHARE` of the scene's diagonal
/// (0.1 mm in a 10 m room), a thousandth of the smallest element any quality makes. No mesh can
/// resolve them and their area is nothing, but each costs what any triangle costs in every
/// stage, and clusters of them make the contact search quadratic: the shared conference room
/// holds 179,200 (54% of its triangles), collapsed into a few spots of a few centimetres, and
/// its draft bake spent over 8 minutes finding their contacts with one another. The warning
/// names each primitive, how many were dropped and their area.
pub(super) fn remove_specks(scene: &mut Scene, warnings: &mut Vec<Warning>) {
    let limit = SPECK_SHARE * scene.diagonal();
    let mut removed: HashMap<(u32, u32), (usize, f64)> = HashMap::new();
    scene.triangles.retain(|t| {
        let p = t.positions;
        let longest = (0..3)
            .map(|k| (p[(k + 1) % 3] - p[k]).length())
            .fold(0.0, f64::max);
        if longest >= limit {
            return true;
        }
        let r = removed
            .entry((t.source.mesh, t.source.primitive))
            .or_default();
        r.0 += 1;
        r.1 += triangle_area(p[0], p[1], p[2]);
        false
    });
    if removed.is_empty() {
        return;
    }
    scene.update_bounds();
    let mut places: Vec<_> = removed.into_iter().collect();
    places.sort_by_key(|p| p.0);
    for ((mesh, primitive), (count, area)) in places {
        warnings.push(Warning::new(
            format!("meshes[{mesh}].primitives[{primitive}]"),
            format!(
                "{count} triangles smaller than {:.2} mm (longest edge under {SPECK_SHARE:e} of the scene's diagonal; {:.3} mm2 in all) were left out: no mesh can resolve them",
                limit * 1e3,
                area * 1e6
            ),
        ));
    }
}
