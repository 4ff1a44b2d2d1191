//! Reciprocity and closure imposed together: symmetrised pairs weighted by inverse variance,
//! then rows balanced to their targets (symmetric Sinkhorn-Knopp) across levels.

use crate::radiosity::hierarchy::Transport;
use rayon::prelude::*;

/// One link's `K` as one row found it, filed under its unordered pair of nodes (`lo` < `hi`)
/// so that the two sides' estimates sort together: `k` > 0 is `K_lo,hi` (from `lo`'s rays),
/// `k` < 0 is `-K_hi,lo`. 12 bytes: all rows' cells are held at once.
#[derive(Clone, Copy)]
pub(super) struct Cell {
    pub(super) lo: u32,
    pub(super) hi: u32,
    pub(super) k: f32,
}

impl Cell {
    pub(super) fn new(p: u32, q: u32, k: f32) -> Cell {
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

    pub(super) fn pair(&self) -> u64 {
        (self.lo as u64) << 32 | self.hi as u64
    }
}

/// No leaf's links are scaled by more than this (or less than its inverse) in balancing: a
/// row that would need more has links that miss what its rays saw, and scaling them up would
/// make a bright spot of it and of what it lights.
pub(super) const MAX_SCALE: f64 = 2.0;

/// Scale the links so that each leaf's row sums to its target `T_l = A_l target_l` while
/// they stay symmetric: symmetric Sinkhorn-Knopp, `s_l <- sqrt(s_l T_l / sum_h K_lh s_h)`,
/// with the sums taken through the hierarchy (`Transport::apply` on `s` with unit scales).
/// Leaves the scales in `transport.scale` and returns the worst relative row error left.
pub(super) fn balance(transport: &mut Transport, targets: &[f64]) -> f64 {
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
// Long: one sort-and-merge of the two sides' estimates of each pair; its cursors share the loop.
pub(super) fn symmetrise(mut cells: Vec<Cell>, weight: &[f64]) -> (Vec<u32>, Vec<u32>, Vec<f32>) {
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
