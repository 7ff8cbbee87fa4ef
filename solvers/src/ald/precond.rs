//! The preconditioner of L-BFGS (`inner = "preconditioned"`): the initial
//! matrix of the two-loop recursion is `H_0 = (∇²Φ_FF + δI)⁻¹`, the
//! generalized Hessian of the augmented Lagrangian ([`Newton`]) on the free
//! variables, assembled and factored every `refresh` iterations; the
//! L-BFGS pairs gathered since the last refresh correct it in between.
//!
//! Why: at the bundled problems' solutions the reduced Hessian is flat or
//! ill-conditioned (condition up to 2e5 after scaling by the bound ranges)
//! and the penalty term `ρ JᵀJ` adds eigenvalues of order `ρ`; from a
//! diagonal initial matrix, L-BFGS then needs thousands of iterations per
//! subproblem (5 000, the cap, three times in five on pkm-line). The
//! Hessian carries that curvature at the cost of one assembly per
//! `refresh` steps, where a Newton iteration pays it at every step.
//!
//! The free set changes as variables reach or leave their bounds. A
//! variable that becomes fixed needs no new factorization: the factor of
//! the larger set, applied to the vector restricted to the current free
//! variables and the result restricted again, is positive definite on
//! them. A variable freed outside the factored set gets the Jacobi scaling
//! `1/|∇²Φ_jj|` until the set is factored again, which happens at the next
//! iteration that finds one at least [`REFACTOR_GAP`] iterations after the
//! last factorization (or at the next refresh).
//!
//! Near a wall-time limit, an assembly or a factorization that would not
//! end before it (judged by what the last one took) is not started: the
//! last factorization stays in use ([`Deadline::allows`]).

use std::time::{Duration, Instant};

use super::lbfgs::Lbfgs;
use super::merit::{Merit, Point};
use super::newton::{Newton, ShiftScale};
use crate::dense::{cholesky_in_place, cholesky_solve, dot};
use crate::error::EvalError;
use crate::nlp::Nlp;
use crate::options::Deadline;

/// Iterations at least between two factorizations for newly freed
/// variables: each costs `O(n³)`, and the free set changes at most
/// iterations while the bounds' activity settles. Over nine nearby starts
/// of each bundled problem (`bench --instances 9`, at 45744b8) no gap was
/// clearly better: 1, 10, 15 and 30 took 15 204, 14 670, 14 229 and
/// 14 853 inner iterations (the twelve means summed) against 15 346, in
/// 2.19–2.47 s against 2.29 s (the twelve median wall times summed): less
/// than the drift between runs of one setting on that machine (2.22–2.94 s).
pub const REFACTOR_GAP: usize = 5;

/// The preconditioner's state, allocated once per solve.
pub struct Preconditioner {
    newton: Newton,
    refresh: usize,
    /// The free set of the last factorization (empty: none yet).
    factored: Vec<bool>,
    /// Whether the subproblem has a factorization, and the last one succeeded.
    usable: bool,
    /// The iteration of the last assembly and of the last factorization.
    assembled_at: usize,
    factored_at: usize,
    /// `v` off the factored free set (a buffer).
    off: Vec<f64>,
    /// What the last assembly and the last factorization took.
    assembly_time: Duration,
    factor_time: Duration,
    /// The Jacobi scales of the assembled diagonal (a buffer).
    scales: Vec<f64>,
    /// The projected variant's `B⁻¹Qᵀ` (`m × n`), `QB⁻¹Qᵀ` factored and
    /// a multiplier buffer: sized at the first use.
    w: Vec<f64>,
    s: Vec<f64>,
    t: Vec<f64>,
}

impl Preconditioner {
    /// `None` when the problem provides no Hessian.
    pub fn new(nlp: &dyn Nlp, refresh: usize) -> Option<Self> {
        let n = nlp.dims().n_vars;
        Some(Self {
            newton: Newton::new(nlp, ShiftScale::Own)?,
            refresh: refresh.max(1),
            factored: Vec::with_capacity(n),
            usable: false,
            assembled_at: 0,
            factored_at: 0,
            off: vec![0.0; n],
            assembly_time: Duration::ZERO,
            factor_time: Duration::ZERO,
            scales: vec![0.0; n],
            w: Vec::new(),
            s: Vec::new(),
            t: Vec::new(),
        })
    }

    /// What the last assembly and factorization took together.
    pub fn last_cost(&self) -> Duration {
        self.assembly_time + self.factor_time
    }

    /// Forgets the factorization (a new subproblem starts).
    pub fn reset(&mut self) {
        self.factored.clear();
        self.usable = false;
    }

    /// Makes the preconditioner current for iteration `it` at `p`:
    /// assembles and factors `∇²Φ` at the start of a subproblem and every
    /// `refresh` iterations (clearing the L-BFGS pairs, which belong to the
    /// old matrix), and factors it again for newly freed variables; none of
    /// this if it would not end before `deadline`. Returns whether a
    /// factorization is usable.
    #[allow(clippy::too_many_arguments)]
    pub fn update(
        &mut self,
        nlp: &dyn Nlp,
        p: &Point,
        merit: &mut Merit,
        free: &[bool],
        it: usize,
        lbfgs: &mut Lbfgs,
        deadline: &Deadline,
    ) -> Result<bool, EvalError> {
        let due = self.factored.is_empty() || it >= self.assembled_at + self.refresh;
        let refresh = due && deadline.allows(self.assembly_time + self.factor_time);
        if refresh {
            let t = Instant::now();
            self.newton.assemble(nlp, p, merit)?;
            self.assembly_time = t.elapsed();
            self.assembled_at = it;
            lbfgs.reset();
            // A subproblem's first assembly also gives L-BFGS's Jacobi
            // scales (for the iterations without a usable factorization).
            let newton = &self.newton;
            if self.factored.is_empty()
                && super::scales_from_diagonal(|j| newton.diagonal(j), &mut self.scales)
            {
                lbfgs.set_scales(&self.scales);
            }
        }
        let newly_freed = free.iter().zip(&self.factored).any(|(&f, &f0)| f && !f0);
        if refresh
            || (newly_freed
                && it >= self.factored_at + REFACTOR_GAP
                && deadline.allows(self.factor_time))
        {
            let t = Instant::now();
            self.factored.clear();
            self.factored.extend_from_slice(free);
            self.factored_at = it;
            self.usable = self.newton.factor_free(free);
            self.factor_time = t.elapsed();
        }
        Ok(self.usable)
    }

    /// `d = H q` on the free variables (zero elsewhere): the two-loop
    /// recursion of `lbfgs` with the initial matrix of the last
    /// factorization, restricted to `free`. `false` if the solve fails.
    pub fn apply(&mut self, lbfgs: &mut Lbfgs, q: &[f64], d: &mut [f64], free: &[bool]) -> bool {
        let Self {
            newton,
            factored,
            off,
            ..
        } = self;
        let mut ok = true;
        lbfgs.apply_with(q, d, |v| {
            ok = inverse(newton, factored, free, off, v);
        });
        ok && d.iter().all(|x| x.is_finite())
    }

    /// The projected variant's `d = H q`: the two-loop recursion with the
    /// initial matrix `M = B⁻¹ − B⁻¹Qᵀ(QB⁻¹Qᵀ)⁻¹QB⁻¹`, `B⁻¹` that of
    /// [`Preconditioner::apply`] and `Q` the equalities' Jacobian on the
    /// free variables (`q_rows`, `m × n`). `M v` is the step that
    /// minimizes `½ dᵀBd − vᵀd` on the tangent space `Qd = 0`: the
    /// preconditioner's curvature within the space the directions of ALDP
    /// live in. `false` if a solve fails.
    pub fn apply_tangent(
        &mut self,
        lbfgs: &mut Lbfgs,
        q: &[f64],
        d: &mut [f64],
        free: &[bool],
        q_rows: &[f64],
        m: usize,
    ) -> bool {
        let n = q.len();
        let Self {
            newton,
            factored,
            off,
            w,
            s,
            t,
            ..
        } = self;
        // W = B⁻¹Qᵀ (row i: B⁻¹ q_i) and the Schur complement S = QW.
        w.resize(m * n, 0.0);
        s.resize(m * m, 0.0);
        t.resize(m, 0.0);
        for i in 0..m {
            let wi = &mut w[i * n..(i + 1) * n];
            wi.copy_from_slice(&q_rows[i * n..(i + 1) * n]);
            if !inverse(newton, factored, free, off, wi) {
                return false;
            }
        }
        for a in 0..m {
            for b in 0..=a {
                let v = dot(&q_rows[a * n..(a + 1) * n], &w[b * n..(b + 1) * n]);
                s[a * m + b] = v;
                s[b * m + a] = v;
            }
        }
        if !cholesky_in_place(s, m) {
            return false;
        }
        let mut ok = true;
        lbfgs.apply_with(q, d, |v| {
            ok = inverse(newton, factored, free, off, v);
            for (i, ti) in t.iter_mut().enumerate() {
                *ti = dot(&q_rows[i * n..(i + 1) * n], v);
            }
            cholesky_solve(s, m, t);
            for (i, &ti) in t.iter().enumerate() {
                for (vj, wj) in v.iter_mut().zip(&w[i * n..(i + 1) * n]) {
                    *vj -= ti * wj;
                }
            }
        });
        ok && d.iter().all(|x| x.is_finite())
    }
}

/// `v ← B⁻¹ v` on the free variables (zero elsewhere): the factor of the
/// last factorization on the free variables it covers, the Jacobi scaling
/// `1/|∇²Φ_jj|` on those freed since. `false` if the solve fails.
fn inverse(
    newton: &mut Newton,
    factored: &[bool],
    free: &[bool],
    off: &mut [f64],
    v: &mut [f64],
) -> bool {
    for j in 0..v.len() {
        off[j] = if free[j] && !factored[j] {
            v[j] / newton.diagonal(j).abs().max(1e-12)
        } else {
            0.0
        };
        if !(free[j] && factored[j]) {
            v[j] = 0.0;
        }
    }
    let ok = newton.apply_inverse(v);
    for j in 0..v.len() {
        if !(free[j] && factored[j]) {
            v[j] = off[j];
        }
    }
    ok
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::testproblems::{BoxQp, Hs071};

    /// A subproblem's first assembly sets L-BFGS's Jacobi scales to those
    /// the outer loop formed from a Hessian of its own before, bit for bit:
    /// HS071 with its equality and an active inequality in the diagonal.
    #[test]
    fn the_first_assembly_sets_the_jacobi_scales_of_the_same_hessian() {
        let nlp = Hs071::new();
        let (mut merit, p) = super::super::merit::hs071_test_point(&nlp, true);
        let expected = super::super::jacobi_scales(&nlp, &mut merit, &p).unwrap();
        let mut lbfgs = Lbfgs::new(5, 4);
        let mut pc = Preconditioner::new(&nlp, 30).unwrap();
        let free = [true; 4];
        pc.update(
            &nlp,
            &p,
            &mut merit,
            &free,
            0,
            &mut lbfgs,
            &Deadline::new(None),
        )
        .unwrap();
        for (j, (&d, &s)) in lbfgs.diagonal().iter().zip(&expected).enumerate() {
            assert_eq!(d.to_bits(), (s * s).to_bits(), "variable {j}");
        }
        assert!(expected.iter().any(|&s| s != expected[0]), "{expected:?}");
    }

    /// The box QP on `[−10, 10]²` at its initial point with `Φ` and `∇Φ`
    /// evaluated (the equality terms on or off), an empty L-BFGS memory and
    /// a preconditioner refreshed every 30 iterations.
    fn at_the_box_qps_start(equalities: bool) -> (BoxQp, Merit, Point, Lbfgs, Preconditioner) {
        let nlp = BoxQp::with_box([-10.0; 2], [10.0; 2]);
        let mut merit = Merit::new(0, 0, 1.0, equalities);
        let mut p = Point::new(2, 0, 0);
        p.w = nlp.initial_point();
        merit.value(&nlp, &mut p).unwrap();
        merit.gradient(&nlp, &mut p).unwrap();
        let pc = Preconditioner::new(&nlp, 30).unwrap();
        (nlp, merit, p, Lbfgs::new(5, 2), pc)
    }

    /// With no L-BFGS pairs, the projected variant's direction `M v` is
    /// the minimizer of `½dᵀHd − vᵀd` on the tangent space `Qd = 0`. On the
    /// box quadratic (`H = [[2, 1.9], [1.9, 2]]`) with `Q = (1, 2)` the
    /// space is spanned by `z = (2, −1)`, so `M v = z (zᵀv)/(zᵀHz)`; the
    /// plain direction `H⁻¹v` projected orthogonally onto it is not that.
    #[test]
    fn the_projected_variants_direction_minimizes_the_hessians_model_on_the_tangent_space() {
        let (nlp, mut merit, p, mut lbfgs, mut pc) = at_the_box_qps_start(false);
        let free = [true, true];
        let none = Deadline::new(None);
        assert!(pc
            .update(&nlp, &p, &mut merit, &free, 0, &mut lbfgs, &none)
            .unwrap());
        let (q_rows, v) = ([1.0, 2.0], [0.7, -0.3]);
        let mut d = [0.0; 2];
        assert!(pc.apply_tangent(&mut lbfgs, &v, &mut d, &free, &q_rows, 1));
        let z = [2.0, -1.0];
        let zhz = 2.0 * 4.0 - 2.0 * 1.9 * 2.0 + 2.0;
        let t = (z[0] * v[0] + z[1] * v[1]) / zhz;
        for j in 0..2 {
            assert!((d[j] - t * z[j]).abs() < 1e-12, "{d:?}");
        }
        assert!((d[0] + 2.0 * d[1]).abs() < 1e-12);
        // The plain direction, projected orthogonally onto Qd = 0, differs.
        let mut plain = [0.0; 2];
        assert!(pc.apply(&mut lbfgs, &v, &mut plain, &free));
        let s = (plain[0] + 2.0 * plain[1]) / 5.0;
        let projected = [plain[0] - s, plain[1] - 2.0 * s];
        assert!((projected[0] - d[0]).abs() > 1e-3, "{projected:?} {d:?}");
    }

    /// Near the deadline a due refresh is skipped and the last
    /// factorization stays in use; a new subproblem then has none until
    /// the limit allows an assembly again.
    #[test]
    fn a_refresh_that_would_end_past_the_deadline_keeps_the_last_factorization() {
        let (nlp, mut merit, p, mut lbfgs, mut pc) = at_the_box_qps_start(true);
        let free = [true, true];
        let none = Deadline::new(None);
        let hour = Deadline::new(Some(Duration::from_secs(3600)));
        assert!(pc
            .update(&nlp, &p, &mut merit, &free, 0, &mut lbfgs, &none)
            .unwrap());
        assert_eq!(pc.assembled_at, 0);
        // The last assembly took two hours: with one left, none is started.
        pc.assembly_time = Duration::from_secs(7200);
        assert!(pc
            .update(&nlp, &p, &mut merit, &free, 30, &mut lbfgs, &hour)
            .unwrap());
        assert_eq!(pc.assembled_at, 0, "the due refresh was skipped");
        pc.reset();
        assert!(!pc
            .update(&nlp, &p, &mut merit, &free, 0, &mut lbfgs, &hour)
            .unwrap());
        // Without a limit the refresh happens.
        assert!(pc
            .update(&nlp, &p, &mut merit, &free, 30, &mut lbfgs, &none)
            .unwrap());
        assert_eq!(pc.assembled_at, 30);
    }
}
