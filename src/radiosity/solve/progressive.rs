//! Progressive refinement (Cohen, Chen, Wallace, Greenberg 1988): repeatedly shoot the unshot
//! radiance `U_j` of the element with the most unshot flux `A_j |U_j|` to every element that
//! sees it, `dx_i = R_i F_ij U_j`, using column `j` of `F`.
//!
//! The residual of the current solution is `R F U`, whose norm is at most that of `U` (rows
//! of `F` sum to at most 1 and reciprocity holds), so stopping on the unshot flux guarantees the
//! stated residual; the true residual is computed once at the end.

use super::{ResidualStep, Solution, SolveSettings, SolverKind, System};
use crate::math::Rgb;
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(PartialEq)]
struct Candidate {
    flux: f64,
    element: u32,
}

impl Eq for Candidate {}

impl PartialOrd for Candidate {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Candidate {
    fn cmp(&self, other: &Self) -> Ordering {
        self.flux
            .total_cmp(&other.flux)
            .then(other.element.cmp(&self.element))
    }
}

/// Shoot until the unshot flux falls to `settings.tolerance` of the first bounce, showing
/// `progress` the state every twentieth of the element count of shots.
pub fn solve(
    system: &System,
    settings: &SolveSettings,
    progress: &mut dyn FnMut(&[Rgb], u64, f64),
) -> Solution {
    let n = system.len();
    let columns = system.matrix.transpose_view().to_csr();
    let mut x: Vec<Rgb> = system.source.to_vec();
    let mut unshot: Vec<Rgb> = system.source.to_vec();
    let flux = |i: usize, u: &Rgb| system.areas[i] * (u.x.abs() + u.y.abs() + u.z.abs());
    let b_norm = system.norm(system.source);
    let mut unshot_norm = b_norm;
    // A max-heap with lazy deletion: stale entries are skipped when popped.
    let mut heap: BinaryHeap<Candidate> = (0..n)
        .filter(|&i| flux(i, &unshot[i]) > 0.0)
        .map(|i| Candidate {
            flux: flux(i, &unshot[i]),
            element: i as u32,
        })
        .collect();
    let max_shots = settings.max_iterations as u64 * n.max(1) as u64;
    let record_every = (n as u64 / 20).max(1);
    let mut history = vec![ResidualStep {
        step: 0,
        residual: 1.0,
    }];
    let mut shots = 0u64;
    let relative = |norm: f64| if b_norm > 0.0 { norm / b_norm } else { 0.0 };
    while relative(unshot_norm) > settings.tolerance && shots < max_shots {
        let Some(top) = heap.pop() else { break };
        let j = top.element as usize;
        let current = flux(j, &unshot[j]);
        if current <= 0.0 || (current - top.flux).abs() > 1e-12 * top.flux.max(1e-300) {
            continue; // stale
        }
        let shoot = unshot[j];
        unshot[j] = Rgb::ZERO;
        unshot_norm -= current;
        let column = columns.outer_view(j).expect("column in range");
        for (&i, &f) in column.indices().iter().zip(column.data()) {
            let i = i as usize;
            let dx = system.reflectance[i] * shoot * f as f64;
            if dx == Rgb::ZERO {
                continue;
            }
            x[i] += dx;
            let before = flux(i, &unshot[i]);
            unshot[i] += dx;
            let after = flux(i, &unshot[i]);
            unshot_norm += after - before;
            heap.push(Candidate {
                flux: after,
                element: i as u32,
            });
        }
        shots += 1;
        if shots <= 100 || shots % record_every == 0 {
            history.push(ResidualStep {
                step: shots,
                residual: relative(unshot_norm.max(0.0)),
            });
        }
        if shots % record_every == 0 {
            progress(&x, shots, relative(unshot_norm.max(0.0)));
        }
        // The running sum drifts with rounding: refresh it now and then.
        if shots % (4 * n as u64).max(1024) == 0 {
            unshot_norm = system.norm(&unshot);
        }
    }
    let residual = system.residual(&x);
    history.push(ResidualStep {
        step: shots,
        residual: relative(system.norm(&unshot)),
    });
    Solution {
        reflected: x,
        solver: SolverKind::Progressive,
        iterations: shots,
        converged: residual <= settings.tolerance,
        residual,
        history,
    }
}
