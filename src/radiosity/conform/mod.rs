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

//!
//! - `contact`: contact segments and covers; `frame`: a triangle's plane as a 2D frame.
//! - `split`: receivers re-triangulated along their segments.
//! - `shadow`: hard shadow lines of punctual lights.
//! - `hidden`: sides no light reaches.
//! - `settings`: what the split is asked and what it did.

mod contact;
mod frame;
mod hidden;
mod settings;
mod shadow;
mod split;

pub use hidden::hidden_sides;
pub use settings::{ConformSettings, ConformStats};
pub use shadow::shadow_segments;

use crate::math::{DVec2, DVec3};
use crate::scene::{Scene, Triangle};
use contact::clip;
use contact::contact_segments;
use contact::dedupe;
use contact::Cover;
use frame::Frame;
use hidden::covered_sides;
use rayon::prelude::*;
use split::edge_points;
use split::edge_points_of;
use split::quiet_triangulation;

/// The scene split along its contacts.
pub struct Conformed {
    /// The scene split along contacts.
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
    /// What the split did.
    pub stats: ConformStats,
}

/// A split triangle's pieces and the constraint edges between them (empty when its
/// triangulation failed).
type Pieces = (Vec<Triangle>, Vec<[DVec3; 2]>);

/// Shadow boundaries join the contacts as constraints, clipped to their receivers: how many
/// segments were added.
fn add_shadows(
    segments: &mut [Vec<[DVec2; 2]>],
    shadows: &[Vec<[DVec3; 2]>],
    frames: &[Option<Frame>],
    settings: &ConformSettings,
) -> usize {
    let tolerance_m = settings.tolerance_m;
    let mut count = 0;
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
        count += added.len();
        let mut all = std::mem::take(&mut segments[i]);
        all.extend(added);
        segments[i] = dedupe(all, tolerance_m);
    }
    count
}

/// Each triangle with constraints or edge points re-triangulated (`None`: kept as it is).
fn split_all(
    scene: &Scene,
    frames: &[Option<Frame>],
    segments: &[Vec<[DVec2; 2]>],
    settings: &ConformSettings,
) -> Vec<Option<Pieces>> {
    let tolerance_m = settings.tolerance_m;
    let edge_points = edge_points(scene, frames, segments, tolerance_m);
    quiet_triangulation(|| {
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
                    split::split(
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
    })
}

/// Split the scene's triangles along their contacts. Triangles without contacts are kept as
/// they are, in order; a split one is replaced, in place, by its pieces.
// Long: the conforming split's steps in order, and the scene reassembled with what each piece came from.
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
    stats.shadow_segments = add_shadows(&mut segments, shadows, &frames, settings);
    let pieces = split_all(scene, &frames, &segments, settings);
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
