//! MuJoCo's primal constraint problem, minimised by Newton's method with an exact line search (its
//! `mjSOL_NEWTON`).

use super::{Cholesky, Row, dot, zeroed};

/// Newton iterations at most (the solve usually ends in a few).
pub(crate) const NEWTON_ITERATIONS: usize = 30;

/// Iterations of the exact line search at most.
const LINE_SEARCH_ITERATIONS: usize = 20;

/// The acceleration `a` minimising MuJoCo's primal cost
/// `0.5 (a - a0)ᵀ M (a - a0) + sum 0.5 D (J a - aref)²` over the equality rows and the inequality rows
/// with `J a < aref`, `D = 1 / R`; the force of a row is `-D (J a - aref)`. The cost is piecewise
/// quadratic and convex, so Newton steps with an exact line search end on the minimum.
///
/// The solver keeps its buffers from call to call; no value in them outlives the call that fills it
/// but the solution, [`PrimalSolver::acceleration`].
#[derive(Debug, Clone, Default)]
pub(crate) struct PrimalSolver {
    /// Per row: `D = 1 / R`, the residual `J a - aref`, `J` times the Newton step, and whether the
    /// last Newton step took it as active.
    d: Vec<f64>,
    e: Vec<f64>,
    js: Vec<f64>,
    active: Vec<bool>,
    /// The rows' nonzero entries: row i's are `nonzero[nonzero_end[i - 1]..nonzero_end[i]]`.
    nonzero: Vec<(usize, f64)>,
    nonzero_end: Vec<usize>,
    /// The acceleration, `a - a0`, the gradient, the Newton step and `M` times it.
    a: Vec<f64>,
    da: Vec<f64>,
    grad: Vec<f64>,
    step: Vec<f64>,
    ms: Vec<f64>,
    /// The Hessian `M + sum D Jᵀ J` over the active rows, and its equality rows' share.
    hess: Cholesky,
    hess_eq: Vec<f64>,
}

impl PrimalSolver {
    /// The acceleration of the last [`PrimalSolver::minimise`].
    pub(crate) fn acceleration(&self) -> &[f64] {
        &self.a
    }

    /// Minimises the cost over `nt` DoFs with inertia `m` (`nt` x `nt`, row-major) and unconstrained
    /// acceleration `a0`, the equality rows first. False when the Hessian is not positive definite (a
    /// state gone non-finite).
    pub(crate) fn minimise(&mut self, rows: &[Row], m: &[f64], a0: &[f64]) -> bool {
        let nt = a0.len();
        self.prepare(rows, m, nt);
        zeroed(&mut self.e, rows.len());
        zeroed(&mut self.js, rows.len());
        zeroed(&mut self.da, nt);
        zeroed(&mut self.grad, nt);
        zeroed(&mut self.step, nt);
        zeroed(&mut self.ms, nt);
        self.a.clear();
        self.a.extend_from_slice(a0);
        zeroed(&mut self.hess.l, nt * nt);
        self.hess.n = nt;
        self.active.clear();
        self.active.resize(rows.len(), false);
        let mut full_step = false;
        for _ in 0..NEWTON_ITERATIONS {
            for (i, ei) in self.e.iter_mut().enumerate() {
                *ei = row_dot(&self.nonzero, &self.nonzero_end, i, &self.a) - rows[i].aref;
            }
            // A full Newton step on the piece of the cost where the rows it took as active are the
            // active ones ends on that piece's minimum: if they still are, it is the cost's.
            if full_step && (0..rows.len()).all(|i| is_active(rows, i, self.e[i]) == self.active[i]) {
                break;
            }
            for (i, flag) in self.active.iter_mut().enumerate() {
                *flag = is_active(rows, i, self.e[i]);
            }
            if !self.newton_step(rows, m, a0) {
                return false;
            }
            // No row active and `a` at `a0`: the minimum.
            if self.step.iter().all(|&s| s == 0.0) {
                break;
            }
            let alpha = self.line_search(rows, m);
            full_step = (alpha - 1.0).abs() <= 1e-9;
            let mut moved = 0.0f64;
            for (x, s) in self.a.iter_mut().zip(self.step.iter()) {
                *x += alpha * s;
                moved = moved.max((alpha * s).abs());
            }
            if moved <= 1e-10 * (1.0 + self.a.iter().fold(0.0f64, |m, x| m.max(x.abs()))) {
                break;
            }
        }
        true
    }

    /// The rows' `D` and nonzero entries, and the equality rows' share of the Hessian, which is the same
    /// at every iteration: they are always active.
    fn prepare(&mut self, rows: &[Row], m: &[f64], nt: usize) {
        self.d.clear();
        self.d.extend(rows.iter().map(|r| 1.0 / r.r));
        // Each row touches few DoFs (a block on the table only the block's six): the products run over
        // a row's nonzero entries, which gives the same sums as the dense ones.
        self.nonzero.clear();
        self.nonzero_end.clear();
        for r in rows {
            self.nonzero.extend(r.j.iter().copied().enumerate().filter(|&(_, x)| x != 0.0));
            self.nonzero_end.push(self.nonzero.len());
        }
        let n_eq = rows.iter().take_while(|r| !r.inequality).count();
        self.hess_eq.clear();
        self.hess_eq.extend_from_slice(m);
        for i in 0..n_eq {
            add_to_hessian(&mut self.hess_eq, entries(&self.nonzero, &self.nonzero_end, i), self.d[i], nt);
        }
    }

    /// The Newton step `-H⁻¹ g` at the current acceleration, over the rows taken as active; false when
    /// `H` is not positive definite.
    fn newton_step(&mut self, rows: &[Row], m: &[f64], a0: &[f64]) -> bool {
        let nt = a0.len();
        let n_eq = rows.iter().take_while(|r| !r.inequality).count();
        for ((d, x), y) in self.da.iter_mut().zip(self.a.iter()).zip(a0) {
            *d = x - y;
        }
        mul_m(m, &self.da, &mut self.grad);
        self.hess.l.copy_from_slice(&self.hess_eq);
        for i in 0..rows.len() {
            if !self.active[i] {
                continue;
            }
            let entries = entries(&self.nonzero, &self.nonzero_end, i);
            for &(p, jp) in entries {
                self.grad[p] += self.d[i] * self.e[i] * jp;
            }
            if i >= n_eq {
                add_to_hessian(&mut self.hess.l, entries, self.d[i], nt);
            }
        }
        for (s, g) in self.step.iter_mut().zip(self.grad.iter()) {
            *s = -g;
        }
        if !self.hess.factor() {
            return false;
        }
        self.hess.solve(&mut self.step);
        true
    }

    /// The exact line search along the Newton step on the piecewise quadratic cost: 1-D Newton from
    /// `alpha = 1`.
    fn line_search(&mut self, rows: &[Row], m: &[f64]) -> f64 {
        for (i, j) in self.js.iter_mut().enumerate() {
            *j = row_dot(&self.nonzero, &self.nonzero_end, i, &self.step);
        }
        mul_m(m, &self.step, &mut self.ms);
        let (sms, das) = (dot(&self.step, &self.ms), dot(&self.da, &self.ms));
        let (d, e, js) = (&self.d, &self.e, &self.js);
        let mut alpha = 1.0f64;
        for _ in 0..LINE_SEARCH_ITERATIONS {
            let (mut d1, mut d2) = (das + alpha * sms, sms);
            for i in 0..rows.len() {
                let ei = e[i] + alpha * js[i];
                if is_active(rows, i, ei) {
                    d1 += d[i] * ei * js[i];
                    d2 += d[i] * js[i] * js[i];
                }
            }
            let next = alpha - d1 / d2;
            if (next - alpha).abs() <= 1e-12 * alpha.abs().max(1.0) {
                alpha = next;
                break;
            }
            alpha = next;
        }
        alpha
    }
}

/// Whether row `i` is active at residual `e`: an equality always, an inequality while it pushes.
fn is_active(rows: &[Row], i: usize, e: f64) -> bool {
    !rows[i].inequality || e < 0.0
}

/// Row `i`'s nonzero entries.
fn entries<'a>(nonzero: &'a [(usize, f64)], nonzero_end: &[usize], i: usize) -> &'a [(usize, f64)] {
    &nonzero[if i == 0 { 0 } else { nonzero_end[i - 1] }..nonzero_end[i]]
}

/// Row `i` times `x`, over its nonzero entries.
fn row_dot(nonzero: &[(usize, f64)], nonzero_end: &[usize], i: usize, x: &[f64]) -> f64 {
    entries(nonzero, nonzero_end, i).iter().map(|&(k, jk)| jk * x[k]).sum::<f64>()
}

/// `out = M x`.
fn mul_m(m: &[f64], x: &[f64], out: &mut [f64]) {
    let nt = x.len();
    for (r, o) in out.iter_mut().enumerate() {
        *o = dot(&m[r * nt..(r + 1) * nt], x);
    }
}

/// Adds a row's `D Jᵀ J` (its nonzero `entries`) to the lower triangle of the `nt` x `nt` Hessian `h`,
/// the only part the Cholesky factorisation reads.
fn add_to_hessian(h: &mut [f64], entries: &[(usize, f64)], d: f64, nt: usize) {
    for &(p, jp) in entries {
        let (row, djp) = (&mut h[p * nt..(p + 1) * nt], d * jp);
        for &(q, jq) in entries.iter().take_while(|&&(q, _)| q <= p) {
            row[q] += djp * jq;
        }
    }
}
