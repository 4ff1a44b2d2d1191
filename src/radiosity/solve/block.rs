//! Gauss-Seidel on many right-hand sides at once: `x = b + R F x` for every column of `b`,
//! each with the reflectance of its colour channel. The annual daylight coefficients solve one
//! column per sky patch, sun bin and channel over the same `F`; sweeping all columns of a block
//! together reads each row of `F` once per sweep instead of once per column.

/// The solved columns, row-major like the right-hand sides.
pub struct BlockSolution {
    pub x: Vec<f32>,
    pub sweeps: u64,
    /// The tolerance was met before the sweep limit.
    pub converged: bool,
}

/// Gauss-Seidel on several right-hand sides at once (`rhs` row-major, one column per entry
/// of `channel`, the colour channel whose reflectance that column bounces with):
/// `x_i = b_i + rho_i sum_j F_ij x_j` until the relative change of a sweep is below
/// `tolerance`.
pub fn solve(
    matrix: &sprs::CsMatI<f32, u32>,
    rho: &[[f32; 3]],
    channel: &[usize],
    rhs: &[f32],
    tolerance: f64,
) -> BlockSolution {
    let n = rho.len();
    let columns = channel.len();
    let mut x = rhs.to_vec();
    let mut acc = vec![0.0f32; columns];
    for sweep in 1..=10_000u64 {
        let (mut change, mut total) = (0.0f64, 0.0f64);
        for i in 0..n {
            acc.iter_mut().for_each(|a| *a = 0.0);
            let row = matrix.outer_view(i).expect("row");
            for (&j, &f) in row.indices().iter().zip(row.data()) {
                let xj = &x[j as usize * columns..(j as usize + 1) * columns];
                for (a, v) in acc.iter_mut().zip(xj) {
                    *a += f * v;
                }
            }
            let xi = &mut x[i * columns..(i + 1) * columns];
            let bi = &rhs[i * columns..(i + 1) * columns];
            for (((v, b), a), &ch) in xi.iter_mut().zip(bi).zip(&acc).zip(channel) {
                let next = b + rho[i][ch] * a;
                change += (next - *v).abs() as f64;
                total += next.abs() as f64;
                *v = next;
            }
        }
        if total == 0.0 || change <= tolerance * total {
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
