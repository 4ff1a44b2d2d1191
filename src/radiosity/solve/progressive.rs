//! Progressive refinement (Cohen, Chen, Wallace, Greenberg 1988) over the link hierarchy:
//! shoot the unshot flux of the nodes that hold the most of it, brightest first.
//!
//! Each node `q` (an element or a cluster) shoots through its own links what its elements
//! received since it last shot: `U_q = P_q - S_q`, its pulled flux (`Transport::pull`) less what
//! it has sent. A shot adds `G_pq U_q` to each receiver `p`, pushed down to `p`'s elements
//! (`dx_l = R_l s_l sum_{p above l} dY_p`). Shots go in rounds: each round shoots the nodes
//! that hold half of the unshot flux, then pushes what they sent and pulls what the elements
//! now hold, so a round costs one pull and one push however many nodes it shoots. Element by
//! element shooting with element-level columns (the solver this replaces) took 11 to 16 times
//! Gauss-Seidel's time, a heap update per link.
//!
//! The residual of the current solution is `r_l = R_l s_l sum_{p above l} sum_q G_pq U_q`, so
//! its norm is at most `sum_q |U_q| c_q` with `c_q = sum_p G_pq W_p`, `W_p` the scaled area
//! under `p` (reflectances are below 1): stopping on that bound guarantees the stated residual;
//! the true residual is computed once at the end.

use super::{ResidualStep, Solution, SolveSettings, SolverKind, System};
use crate::math::Rgb;
use rayon::prelude::*;

/// Each round shoots the brightest nodes holding this share of the unshot flux.
const ROUND_SHARE: f64 = 0.5;

/// Shoot until the bound on the residual falls to `settings.tolerance` of the first bounce,
/// showing `progress` the state after every round.
// Long: the shooting rounds share the unshot flux, the residual bound and the progress shown.
pub fn solve(
    system: &System,
    settings: &SolveSettings,
    progress: &mut dyn FnMut(&[Rgb], u64, f64),
) -> Solution {
    let t = system.transport;
    let tree = &t.hierarchy;
    let (n, total) = (system.len(), tree.len());
    let mut x: Vec<Rgb> = system.source.to_vec();
    let mut sent = vec![Rgb::ZERO; total];
    let weight = t.pull(&vec![1.0f64; n]);
    let reach: Vec<f64> = (0..total)
        .into_par_iter()
        .map(|q| t.gather(q, &weight))
        .collect();
    let l1 = |u: &Rgb| u.x.abs() + u.y.abs() + u.z.abs();
    let b_norm = system.norm(system.source);
    let relative = |bound: f64| if b_norm > 0.0 { bound / b_norm } else { 0.0 };
    let max_shots = settings.max_iterations as u64 * total.max(1) as u64;
    let mut history = vec![ResidualStep {
        step: 0,
        residual: 1.0,
    }];
    let mut shots = 0u64;
    loop {
        let pulled = t.pull(&x);
        let unshot: Vec<Rgb> = pulled.iter().zip(&sent).map(|(p, s)| *p - *s).collect();
        let power: Vec<f64> = unshot.iter().zip(&reach).map(|(u, c)| l1(u) * c).collect();
        let bound: f64 = power.iter().sum();
        history.push(ResidualStep {
            step: shots,
            residual: relative(bound),
        });
        if relative(bound) <= settings.tolerance || shots >= max_shots || bound == 0.0 {
            break;
        }
        // The brightest nodes that hold `ROUND_SHARE` of it.
        let mut order: Vec<u32> = (0..total as u32)
            .filter(|&q| power[q as usize] > 0.0)
            .collect();
        order.par_sort_unstable_by(|&a, &b| {
            power[b as usize]
                .total_cmp(&power[a as usize])
                .then(a.cmp(&b))
        });
        let mut taken = 0.0;
        let mut chosen = Vec::new();
        for q in order {
            if taken >= ROUND_SHARE * bound {
                break;
            }
            taken += power[q as usize];
            chosen.push(q);
        }
        let mut received = vec![Rgb::ZERO; total];
        for &q in &chosen {
            let q = q as usize;
            let u = unshot[q];
            sent[q] += u;
            let row = t.links.outer_view(q).expect("row in range");
            for (&p, &g) in row.indices().iter().zip(row.data()) {
                received[p as usize] += u * g as f64;
            }
        }
        shots += chosen.len() as u64;
        // Push the received light down the tree to the leaves.
        for (l, r) in t.push(received).into_iter().enumerate() {
            x[l] += system.reflectance[l] * r * t.scale[l] as f64;
        }
        progress(&x, shots, relative(bound));
    }
    let residual = system.residual(&x);
    Solution {
        reflected: x,
        solver: SolverKind::Progressive,
        iterations: shots,
        converged: residual <= settings.tolerance,
        residual,
        history,
    }
}
