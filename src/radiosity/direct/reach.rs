//! Where large emitter groups' light can reach (`grid::Reach`), so that the cut does not open
//! groups behind walls: rays from each node by power and the cosine law, followed to the first
//! opaque surface.

use super::grid::{Grid, Reach, CELL_M};
use super::light::{DirectLight, Reaches};
use super::tree::SMALL_GROUP;
use crate::math::{hash_offset, r2_point, DVec3};
use crate::radiosity::visibility::Visibility;
use rayon::prelude::*;
use std::sync::Arc;

/// A tree node of at least this many members keeps its reach (`reach`): below it, opening the
/// node costs less than the test saves.
pub(super) const REACH_MEMBERS: u32 = 4 * SMALL_GROUP;

/// Rays shot from each node of `REACH_MEMBERS` to twice that many members: a cell no ray came
/// within one cell of receives about 1/16384 of the group's flux or less, in expectation.
pub(super) const REACH_RAYS: u32 = 16_384;

/// What finding the reaches cost: groups, rays, bytes held.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ReachSummary {
    /// Emitter groups that keep a reach.
    pub groups: usize,
    /// Rays cast to find their reach.
    pub rays: u64,
    /// Bytes the reaches hold.
    pub bytes: usize,
}

/// Distance along unit `d` from `o` (inside the box `lo`-`hi`) to where it leaves the box.
pub(super) fn box_exit(o: DVec3, d: DVec3, lo: DVec3, hi: DVec3) -> f64 {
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

impl DirectLight {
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
        let max_cells = super::grid::MAX_BYTES * 8 / groups.max(1);
        let pad = DVec3::splat(CELL_M);
        let shot: Vec<(usize, Option<Reach>)> = (0..count)
            .into_par_iter()
            .filter(|&i| (REACH_MEMBERS..2 * REACH_MEMBERS).contains(&members(i)))
            .map(|i| {
                (
                    i,
                    self.shoot(vis, &grid, i, [lo - pad, hi + pad], max_cells),
                )
            })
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

    /// The reach of node `i` from its own rays (see `with_reach`), within `bounds` (the
    /// lower and upper corners, metres).
    pub(super) fn shoot(
        &self,
        vis: &Visibility,
        grid: &Grid,
        i: usize,
        bounds: [DVec3; 2],
        max_cells: usize,
    ) -> Option<Reach> {
        let [lo, hi] = bounds;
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
    pub(super) fn unreached(&self, node: u32, cell: Option<[i64; 3]>) -> bool {
        let Some(c) = cell else { return false };
        matches!(self.reaches.node.get(node as usize), Some(Some(r)) if !r.contains(c))
    }

    /// The reach grid's cell of `x`, when there are reaches.
    #[inline]
    pub(super) fn reach_cell(&self, x: DVec3) -> Option<[i64; 3]> {
        self.reaches.grid.map(|g| g.cell_of(x))
    }
}
