//! Gauss-Seidel on many right-hand sides at once: `x = b + R F x` for every column of `b`,
//! each with the reflectance of its colour channel. The annual daylight coefficients solve one
//! column per sky patch, sun bin and channel over the same `F`; sweeping all columns of a block
//! together reads each row of `F` once per sweep instead of once per column.

use crate::radiosity::hierarchy::Transport;
use crate::radiosity::mesh::NONE;

/// The solved columns, row-major like the right-hand sides.
pub struct BlockSolution {
    /// The solution, column-interleaved per element.
    pub x: Vec<f32>,
    /// Sweeps made.
    pub sweeps: u64,
    /// The tolerance was met before the sweep limit.
    pub converged: bool,
}

/// Gauss-Seidel on several right-hand sides at once (`rhs` row-major, one column per entry
/// of `channel`, the colour channel whose reflectance that column bounces with):
/// `x_i = b_i + rho_i sum_j F_ij x_j` until the relative change of a sweep is below
/// `tolerance`. As in `gauss_seidel`, the clusters' links are gathered once a sweep.
// Long: the sweeps over many columns share the pulled, pushed and gathered buffers.
pub fn solve(
    transport: &Transport,
    rho: &[[f32; 3]],
    channel: &[usize],
    rhs: &[f32],
    tolerance: f64,
) -> BlockSolution {
    let tree = &transport.hierarchy;
    let (n, total) = (rho.len(), tree.len());
    let columns = channel.len();
    let mut x = rhs.to_vec();
    let mut acc = vec![0.0f32; columns];
    let mut pulled = vec![0.0f32; total * columns];
    let mut down = vec![0.0f32; (total - n) * columns];
    for sweep in 1..=10_000u64 {
        // Pull: P_q = sum s_h A_h x_h up the tree; the clusters' rows, then down the tree.
        transport.pull_columns(&x, columns, &mut pulled);
        transport.cluster_rows_down(&pulled, columns, &mut down);
        let (mut change, mut total_abs) = (0.0f64, 0.0f64);
        for i in 0..n {
            let up = tree.parent[i];
            if up == NONE {
                acc.iter_mut().for_each(|a| *a = 0.0);
            } else {
                let up = (up as usize - n) * columns;
                acc.copy_from_slice(&down[up..up + columns]);
            }
            let row = transport.links.outer_view(i).expect("row");
            for (&j, &f) in row.indices().iter().zip(row.data()) {
                let j = j as usize;
                if j < n {
                    let w = f * transport.scale[j] * tree.area_m2[j] as f32;
                    for (a, v) in acc.iter_mut().zip(&x[j * columns..(j + 1) * columns]) {
                        *a += w * v;
                    }
                } else {
                    for (a, v) in acc.iter_mut().zip(&pulled[j * columns..(j + 1) * columns]) {
                        *a += f * v;
                    }
                }
            }
            let s = transport.scale[i];
            let xi = &mut x[i * columns..(i + 1) * columns];
            let bi = &rhs[i * columns..(i + 1) * columns];
            for (((v, b), a), &ch) in xi.iter_mut().zip(bi).zip(&acc).zip(channel) {
                let next = b + rho[i][ch] * s * a;
                change += (next - *v).abs() as f64;
                total_abs += next.abs() as f64;
                *v = next;
            }
        }
        if total_abs == 0.0 || change <= tolerance * total_abs {
            return BlockSolution {
                x,
                sweeps: sweep,
                converged: true,
            };
        }
    }
    BlockSolution {
        x,
        sweeps: 10_000,
        converged: false,
    }
}
