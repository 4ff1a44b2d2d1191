//! Where a group of emitters' light can go: the cells of a uniform grid that rays shot from its
//! members pass through, grown by one cell on every side.
//!
//! The direct light's cut through the emitter tree (`direct::DirectLight`) opens a group that is
//! too near to be summed as points, whatever lies between. In a building of closed rooms every
//! point's cut held the next rooms' lamps, opened down to single fittings, and all of that work
//! ended in blocked shadow rays: 458 s of the million-triangle block's 679 s at draft. A group
//! whose reach does not hold a point's cell is not opened there: its light is taken as blocked,
//! and its unshadowed light is the group's point-source sum (what the ratio of shadowed to
//! unshadowed light at vertices and in closed-form element averages needs to stay consistent).
//!
//! The test is a sampled one, like the shadow rays it replaces: a cell no ray came within one
//! cell of receives at most about `1 / rays` of the group's flux per cell in expectation (rays
//! leave the members in proportion to their power and the cosine law), so what culling loses is
//! of that order and lies where the group's light is faint. This is the "light's reach" of
//! photon-map visibility caches (Ward's 1991 "adaptive shadow testing" tested sources in order
//! of their potential, Keller's instant radiosity kept a light's paths), made conservative by
//! the one-cell growth.

use crate::math::DVec3;

/// Grid spacing, metres: about a wall's thickness plus a gap, so that the grown reach of a
/// closed room ends at its neighbour's wall.
pub const CELL_M: f64 = 0.25;

/// A group's reach bigger than this many cells is not kept (its children's are): an unbounded
/// scene (a site plan seen by sky-lit lamps) would otherwise cost memory without culling.
pub const MAX_CELLS: usize = 1 << 24;

/// All groups' reaches together hold at most this many bytes (256 MB): each group's limit is
/// this over the number of groups, below `MAX_CELLS`.
pub const MAX_BYTES: usize = 1 << 28;

/// The grid: cell `floor((x - origin) / cell)` per axis.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    /// The grid's lower corner, metres.
    pub origin: DVec3,
    /// Cell size, metres.
    pub cell: f64,
}

impl Grid {
    /// The cell holding `x`, saturated to the `i32` range (a point beyond it is in no reach).
    #[inline]
    pub fn cell_of(&self, x: DVec3) -> [i64; 3] {
        let c = (x - self.origin) / self.cell;
        [c.x, c.y, c.z].map(|v| v.floor().clamp(i32::MIN as f64, i32::MAX as f64) as i64)
    }

    /// Visit every cell the segment `a`-`b` passes through, in order (Amanatides and Woo 1987,
    /// "A fast voxel traversal algorithm for ray tracing").
    pub fn walk(&self, a: DVec3, b: DVec3, mut visit: impl FnMut([i64; 3])) {
        let (pa, pb) = ((a - self.origin) / self.cell, (b - self.origin) / self.cell);
        let mut c = self.cell_of(a);
        let end = self.cell_of(b);
        let d = pb - pa;
        let (mut step, mut t_max, mut t_delta) = ([0i64; 3], [f64::INFINITY; 3], [0.0f64; 3]);
        for k in 0..3 {
            if d[k] > 0.0 {
                step[k] = 1;
                t_max[k] = ((c[k] + 1) as f64 - pa[k]) / d[k];
                t_delta[k] = 1.0 / d[k];
            } else if d[k] < 0.0 {
                step[k] = -1;
                t_max[k] = (c[k] as f64 - pa[k]) / d[k];
                t_delta[k] = -1.0 / d[k];
            }
        }
        // The cells between the ends, and a few for rounding at the boundaries.
        let limit = (0..3).map(|k| (end[k] - c[k]).abs()).sum::<i64>() + 3;
        for _ in 0..=limit {
            visit(c);
            if c == end {
                return;
            }
            let k = if t_max[0] <= t_max[1] && t_max[0] <= t_max[2] {
                0
            } else if t_max[1] <= t_max[2] {
                1
            } else {
                2
            };
            if t_max[k] > 1.0 {
                return;
            }
            c[k] += step[k];
            t_max[k] += t_delta[k];
        }
    }
}

/// The cells a group's light reaches: a box of cells and one bit per cell.
#[derive(Debug, Clone)]
pub struct Reach {
    lo: [i64; 3],
    dims: [usize; 3],
    bits: Vec<u64>,
}

impl Reach {
    /// The cells the segments pass through, grown by one cell on every side (the 26 neighbours),
    /// or `None` when that box would hold more than `max_cells` (at most `MAX_CELLS`).
    pub fn from_segments(
        grid: &Grid,
        segments: &[(DVec3, DVec3)],
        max_cells: usize,
    ) -> Option<Reach> {
        let (mut lo, mut hi) = ([i64::MAX; 3], [i64::MIN; 3]);
        for &(a, b) in segments {
            for c in [grid.cell_of(a), grid.cell_of(b)] {
                for k in 0..3 {
                    lo[k] = lo[k].min(c[k] - 1);
                    hi[k] = hi[k].max(c[k] + 1);
                }
            }
        }
        let mut reach = Reach::empty(lo, hi, max_cells)?;
        let mut core = Reach::empty(lo, hi, max_cells)?;
        for &(a, b) in segments {
            grid.walk(a, b, |c| core.set(c));
        }
        // Grow: every set cell sets its 3 x 3 x 3 block.
        for index in core.cells() {
            let c = core.cell_at(index);
            for dx in -1..=1 {
                for dy in -1..=1 {
                    for dz in -1..=1 {
                        reach.set([c[0] + dx, c[1] + dy, c[2] + dz]);
                    }
                }
            }
        }
        Some(reach)
    }

    /// The union of two reaches, or `None` when its box would hold more than `max_cells` (at
    /// most `MAX_CELLS`).
    pub fn union(a: &Reach, b: &Reach, max_cells: usize) -> Option<Reach> {
        let lo = [0, 1, 2].map(|k| a.lo[k].min(b.lo[k]));
        let hi =
            [0, 1, 2].map(|k| (a.lo[k] + a.dims[k] as i64 - 1).max(b.lo[k] + b.dims[k] as i64 - 1));
        let mut out = Reach::empty(lo, hi, max_cells)?;
        for r in [a, b] {
            for index in r.cells() {
                out.set(r.cell_at(index));
            }
        }
        Some(out)
    }

    /// Whether the reach holds cell `c`.
    #[inline]
    pub fn contains(&self, c: [i64; 3]) -> bool {
        self.index(c)
            .is_some_and(|i| self.bits[i / 64] >> (i % 64) & 1 == 1)
    }

    /// Cells held (for the tests: the direct light asks only `contains`).
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.bits.iter().map(|w| w.count_ones() as usize).sum()
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.bits.len() * 8
    }

    fn empty(lo: [i64; 3], hi: [i64; 3], max_cells: usize) -> Option<Reach> {
        if (0..3).any(|k| hi[k] < lo[k]) {
            return None;
        }
        let dims = [0, 1, 2].map(|k| (hi[k] - lo[k] + 1) as usize);
        let cells = dims[0].checked_mul(dims[1])?.checked_mul(dims[2])?;
        if cells > max_cells.min(MAX_CELLS) {
            return None;
        }
        Some(Reach {
            lo,
            dims,
            bits: vec![0; cells.div_ceil(64)],
        })
    }

    #[inline]
    fn index(&self, c: [i64; 3]) -> Option<usize> {
        let mut i = 0usize;
        for k in (0..3).rev() {
            let o = c[k] - self.lo[k];
            if o < 0 || o >= self.dims[k] as i64 {
                return None;
            }
            i = i * self.dims[k] + o as usize;
        }
        Some(i)
    }

    fn cell_at(&self, i: usize) -> [i64; 3] {
        let x = i % self.dims[0];
        let y = (i / self.dims[0]) % self.dims[1];
        let z = i / (self.dims[0] * self.dims[1]);
        [
            self.lo[0] + x as i64,
            self.lo[1] + y as i64,
            self.lo[2] + z as i64,
        ]
    }

    fn set(&mut self, c: [i64; 3]) {
        if let Some(i) = self.index(c) {
            self.bits[i / 64] |= 1 << (i % 64);
        }
    }

    /// Indices of the set cells.
    fn cells(&self) -> impl Iterator<Item = usize> + '_ {
        self.bits.iter().enumerate().flat_map(|(w, &word)| {
            let mut rest = word;
            std::iter::from_fn(move || {
                if rest == 0 {
                    return None;
                }
                let b = rest.trailing_zeros() as usize;
                rest &= rest - 1;
                Some(w * 64 + b)
            })
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid() -> Grid {
        Grid {
            origin: DVec3::ZERO,
            cell: 1.0,
        }
    }

    #[test]
    fn walk_visits_each_cell_of_a_diagonal_once_and_in_order() {
        let mut cells = Vec::new();
        grid().walk(DVec3::new(0.5, 0.5, 0.5), DVec3::new(3.5, 2.5, 0.5), |c| {
            cells.push(c)
        });
        assert_eq!(cells.first(), Some(&[0, 0, 0]));
        assert_eq!(cells.last(), Some(&[3, 2, 0]));
        // A 6-connected path: each step changes one coordinate by one.
        for w in cells.windows(2) {
            let d: i64 = (0..3).map(|k| (w[1][k] - w[0][k]).abs()).sum();
            assert_eq!(d, 1, "{cells:?}");
        }
        assert_eq!(cells.len(), 6); // 3 steps in x, 2 in y
                                    // Every cell the segment passes through: sampled densely along it.
        for i in 0..=1000 {
            let t = i as f64 / 1000.0;
            let p = DVec3::new(0.5 + 3.0 * t, 0.5 + 2.0 * t, 0.5);
            assert!(cells.contains(&grid().cell_of(p)), "{p}");
        }
    }

    #[test]
    fn reach_holds_the_path_grown_by_one_cell_and_nothing_else() {
        let g = grid();
        let r = Reach::from_segments(
            &g,
            &[(DVec3::new(0.5, 0.5, 0.5), DVec3::new(4.5, 0.5, 0.5))],
            MAX_CELLS,
        )
        .unwrap();
        // The path is 5 cells in x; grown, 7 x 3 x 3.
        assert_eq!(r.len(), 7 * 3 * 3);
        assert!(r.contains([-1, 1, -1]) && r.contains([5, -1, 1]));
        assert!(!r.contains([6, 0, 0]) && !r.contains([2, 2, 0]) && !r.contains([0, 0, -2]));
        let s = Reach::from_segments(
            &g,
            &[(DVec3::new(10.5, 0.5, 0.5), DVec3::new(10.5, 0.5, 0.5))],
            MAX_CELLS,
        )
        .unwrap();
        let u = Reach::union(&r, &s, MAX_CELLS).unwrap();
        // A union past its limit is refused (its box is 13 x 3 x 3 cells).
        assert!(Reach::union(&r, &s, 13 * 3 * 3 - 1).is_none());
        assert!(Reach::union(&r, &s, 13 * 3 * 3).is_some());
        assert_eq!(u.len(), r.len() + 27);
        assert!(u.contains([11, 1, 1]) && u.contains([0, 0, 0]) && !u.contains([7, 0, 0]));
    }

    #[test]
    fn a_reach_too_large_is_refused() {
        let g = Grid {
            origin: DVec3::ZERO,
            cell: 1e-3,
        };
        let far = DVec3::splat(1e3);
        assert!(Reach::from_segments(&g, &[(DVec3::ZERO, far)], MAX_CELLS).is_none());
    }
}
