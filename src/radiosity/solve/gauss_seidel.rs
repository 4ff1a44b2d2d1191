//! Gauss-Seidel sweeps: `x_i <- b_i + R_i sum_j F_ij x_j`, in place, element by element. The
//! links of the clusters above the elements are gathered once at the start of a sweep (a pull
//! and a push, `Transport::inherited`), each element's own links with the values of this sweep:
//! Gauss-Seidel on the element links, Jacobi on the cluster links. Converges because every
//! reflectance is below 1 and every row of `F` sums to at most 1, so `R F` has spectral radius
//! below 1.

use super::{ResidualStep, Solution, SolveSettings, SolverKind, System};
use crate::math::Rgb;

/// Sweep until the relative residual reaches `settings.tolerance` or the sweep budget is spent,
/// showing `progress` each sweep's state.
pub fn solve(
    system: &System,
    settings: &SolveSettings,
    progress: &mut dyn FnMut(&[Rgb], u64, f64),
) -> Solution {
    let n = system.len();
    let mut x: Vec<Rgb> = system.source.to_vec();
    let mut history = Vec::new();
    let mut residual = system.residual(&x);
    history.push(ResidualStep { step: 0, residual });
    let mut sweeps = 0u64;
    while residual > settings.tolerance && sweeps < settings.max_iterations as u64 {
        let t = system.transport;
        let pulled = t.pull(&x);
        let inherited = t.inherited(&pulled);
        for i in 0..n {
            // A planar element never sees itself; F_ii is zero, so no division is needed.
            let gathered = (inherited[i] + t.gather_current(i, &x, &pulled)) * t.scale[i] as f64;
            x[i] = system.source[i] + system.reflectance[i] * gathered;
        }
        // Before the residual, which pulls and gathers again: the two at once were the bake's
        // peak on the million-triangle block.
        drop((pulled, inherited));
        sweeps += 1;
        residual = system.residual(&x);
        history.push(ResidualStep {
            step: sweeps,
            residual,
        });
        progress(&x, sweeps, residual);
    }
    Solution {
        reflected: x,
        solver: SolverKind::GaussSeidel,
        iterations: sweeps,
        converged: residual <= settings.tolerance,
        residual,
        history,
    }
}
