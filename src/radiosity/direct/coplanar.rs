//! Coplanar pieces of one emitting surface joined into one source, integrated over its outline
//! (`outline::Outline`).

use super::emitter::Emitter;
use super::outline::Outline;
use crate::math::{DVec3, Rgb};

/// An outline is kept only where it has fewer edges than this share of its pieces' (3 each):
/// else the pieces cost less one by one than their outline does.
pub(super) const OUTLINE_EDGE_SHARE: f64 = 0.5;

/// An outline holds at most this many pieces.
pub(super) const MAX_OUTLINE_PIECES: usize = 256;

/// Emissive pieces (each with its smoothing region, `mesh::Face::region`) joined where they
/// lie in one plane of one region, face the same way and emit the same luminance (to 1e-6):
/// such a group becomes one emitter over its outline (`radiosity::outline`), when that saves
/// edges. The pieces' order is kept otherwise.
// Long: one grouping pass whose keys, groups and outlines share the patches' planes.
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
                    face: em.face,
                });
            }
            Some(_) => {}
        }
    }
    (emitters, outlines)
}
