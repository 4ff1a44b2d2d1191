//! The radiosity system and its two solvers.
//!
//! Per colour channel, element radiance is `L_i = L_em,i + L_r,i` with the reflected part
//! `L_r,i = b_i + R_i sum_j F_ij L_r,j`, where `b_i = R_i E_direct,i / pi` is the first bounce
//! of all direct light (computed exactly in `radiosity::direct`, so emitters are "shot first") and the
//! sum carries every further bounce: `(I - R F) L_r = b`.
//!
//! Both solvers stop at the same relative residual `|b - (I - R F) L_r| / |b|`, in the
//! area-weighted L1 norm summed over channels (a norm of reflected flux).

pub mod block;
pub mod gauss_seidel;
pub mod progressive;

use crate::math::Rgb;
use crate::radiosity::hierarchy::Transport;
use rayon::prelude::*;

/// Which solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum SolverKind {
    /// Gauss-Seidel sweeps over the elements, the clusters' links gathered once a sweep.
    GaussSeidel,
    /// Progressive refinement (Cohen, Chen, Wallace, Greenberg 1988): shoot the nodes (elements
    /// or clusters) with the most unshot flux.
    Progressive,
}

/// The linear system `(I - R F) x = b`.
pub struct System<'a> {
    /// The transport operator `F`.
    pub transport: &'a Transport,
    /// Each element's diffuse reflectance.
    pub reflectance: &'a [Rgb],
    /// The first bounce `b`, cd/m2 per channel.
    pub source: &'a [Rgb],
    /// Each element's area, m2.
    pub areas: &'a [f64],
}

/// When to stop.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct SolveSettings {
    /// Relative residual to reach.
    pub tolerance: f64,
    /// Gauss-Seidel sweeps, or progressive shots as a multiple of the element count, at most.
    pub max_iterations: u32,
}

/// One entry of the residual history.
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct ResidualStep {
    /// Sweep (Gauss-Seidel) or shot (progressive) number.
    pub step: u64,
    /// The relative residual after it.
    pub residual: f64,
}

/// The solved reflected radiance and how the solve went.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Solution {
    /// Reflected radiance per element, cd/m2 per channel.
    #[serde(skip)]
    pub reflected: Vec<Rgb>,
    /// The solver that ran.
    pub solver: SolverKind,
    /// Sweeps or shots.
    pub iterations: u64,
    /// Whether it reached its tolerance.
    pub converged: bool,
    /// True relative residual of the returned solution.
    pub residual: f64,
    /// The residual after each step.
    pub history: Vec<ResidualStep>,
}

impl System<'_> {
    /// Elements (unknowns).
    pub fn len(&self) -> usize {
        self.source.len()
    }

    /// Whether there are no elements.
    pub fn is_empty(&self) -> bool {
        self.source.is_empty()
    }

    /// Area-weighted L1 norm summed over channels.
    pub fn norm(&self, v: &[Rgb]) -> f64 {
        self.norm_of(v.iter().copied())
    }

    /// `norm` of values as they come.
    fn norm_of(&self, v: impl Iterator<Item = Rgb>) -> f64 {
        v.zip(self.areas)
            .map(|(c, a)| a * (c.x.abs() + c.y.abs() + c.z.abs()))
            .sum()
    }

    /// `R F x`.
    pub fn apply(&self, x: &[Rgb]) -> Vec<Rgb> {
        let mut y = self.transport.apply(x);
        y.par_iter_mut()
            .zip(self.reflectance)
            .for_each(|(v, r)| *v = *r * *v);
        y
    }

    /// Relative residual `|b - (I - R F) x| / |b|`.
    pub fn residual(&self, x: &[Rgb]) -> f64 {
        let b_norm = self.norm(self.source);
        if b_norm == 0.0 {
            return 0.0;
        }
        // Summed as it goes (no vector of the residual beside `R F x`).
        let y = self.apply(x);
        let r = y
            .iter()
            .enumerate()
            .map(|(i, g)| self.source[i] + *g - x[i]);
        self.norm_of(r) / b_norm
    }
}

/// Solve with the chosen solver.
pub fn solve(system: &System, kind: SolverKind, settings: &SolveSettings) -> Solution {
    solve_with(system, kind, settings, &mut |_, _, _| {})
}

/// Solve, showing `progress` the current reflected radiance, the sweep (Gauss-Seidel) or shot
/// (progressive, every twentieth of the element count) and the relative residual (the unshot
/// share for progressive) as it goes: what a preview writes.
pub fn solve_with(
    system: &System,
    kind: SolverKind,
    settings: &SolveSettings,
    progress: &mut dyn FnMut(&[Rgb], u64, f64),
) -> Solution {
    match kind {
        SolverKind::GaussSeidel => gauss_seidel::solve(system, settings, progress),
        SolverKind::Progressive => progressive::solve(system, settings, progress),
    }
}
