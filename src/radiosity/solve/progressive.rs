//! Progressive refinement (Cohen, Chen, Wallace, Greenberg 1988): repeatedly shoot the unshot
//! radiance `U_j` of the element with the most unshot flux `A_j |U_j|` to every element that
//! sees it, `dx_i = R_i F_ij U_j`, using column `j` of `F`.
//!
//! The residual of the current solution is `R F U`, whose norm is at most that of `U` (rows
//! of `F` sum to at most 1 and reciprocity holds), so stopping on the unshot flux guarantees the
//! stated residual; the true residual is computed once at the end.

use super::{ResidualStep, Solution, SolveSettings, SolverKind, System};
use crate::math::Rgb;

/// A max-heap of the elements by unshot flux with one entry per element and its position kept,
/// so that a shot raises its receivers' keys in place. The lazy heap it replaces pushed a new
/// entry per receiver per shot and skipped the stale ones when popped: on the office at medium
/// it grew to tens of millions of entries, and its cache misses made a shot cost 1.6 ms (572 s
/// for the solve against Gauss-Seidel's 1.1 s).
struct FluxHeap {
    /// Heap order: element indices.
    heap: Vec<u32>,
    /// Per element, its place in `heap` (`u32::MAX`: not in it).
    place: Vec<u32>,
    flux: Vec<f64>,
}

impl FluxHeap {
    fn new(flux: Vec<f64>) -> FluxHeap {
        let n = flux.len();
        let mut h = FluxHeap {
            heap: Vec::with_capacity(n),
            place: vec![u32::MAX; n],
            flux,
        };
        for i in 0..n {
            if h.flux[i] > 0.0 {
                h.place[i] = h.heap.len() as u32;
                h.heap.push(i as u32);
            }
        }
        for k in (0..h.heap.len() / 2).rev() {
            h.down(k);
        }
        h
    }

    /// `a` before `b`: more flux first, then the lower index (a deterministic order).
    fn before(&self, a: u32, b: u32) -> bool {
        let (fa, fb) = (self.flux[a as usize], self.flux[b as usize]);
        fa > fb || (fa == fb && a < b)
    }

    fn swap(&mut self, i: usize, j: usize) {
        self.heap.swap(i, j);
        self.place[self.heap[i] as usize] = i as u32;
        self.place[self.heap[j] as usize] = j as u32;
    }

    fn up(&mut self, mut k: usize) {
        while k > 0 {
            let parent = (k - 1) / 2;
            if !self.before(self.heap[k], self.heap[parent]) {
                break;
            }
            self.swap(k, parent);
            k = parent;
        }
    }

    fn down(&mut self, mut k: usize) {
        loop {
            let (l, r) = (2 * k + 1, 2 * k + 2);
            let mut top = k;
            if l < self.heap.len() && self.before(self.heap[l], self.heap[top]) {
                top = l;
            }
            if r < self.heap.len() && self.before(self.heap[r], self.heap[top]) {
                top = r;
            }
            if top == k {
                break;
            }
            self.swap(k, top);
            k = top;
        }
    }

    /// The element with the most unshot flux, taken out.
    fn pop(&mut self) -> Option<u32> {
        let top = *self.heap.first()?;
        let last = self.heap.len() - 1;
        self.swap(0, last);
        self.heap.pop();
        self.place[top as usize] = u32::MAX;
        if !self.heap.is_empty() {
            self.down(0);
        }
        Some(top)
    }

    /// Element `i`'s flux is now `flux` (never lower than before while it is in the heap:
    /// shots only add to their receivers' unshot radiance).
    fn raise(&mut self, i: usize, flux: f64) {
        debug_assert!(flux >= self.flux[i] || self.place[i] == u32::MAX);
        self.flux[i] = flux;
        match self.place[i] {
            u32::MAX => {
                if flux > 0.0 {
                    self.place[i] = self.heap.len() as u32;
                    self.heap.push(i as u32);
                    self.up(self.heap.len() - 1);
                }
            }
            // A larger key only moves up.
            k => self.up(k as usize),
        }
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
    let mut heap = FluxHeap::new((0..n).map(|i| flux(i, &unshot[i])).collect());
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
        let j = top as usize;
        let current = flux(j, &unshot[j]);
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
            heap.raise(i, after);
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
