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

use super::lbfgs::Lbfgs;
use super::merit::{Merit, Point};
use super::newton::Newton;
use crate::error::EvalError;
use crate::nlp::Nlp;

/// Iterations at least between two factorizations for newly freed
/// variables: each costs `O(n³)`, and the free set changes at most
/// iterations while the bounds' activity settles. A gap of 1 and of 15
/// took more inner iterations in all on serial3r-line (4 702 and 3 327
/// against 2 817) and as many on pkm-line (926, 899 against 900).
pub const REFACTOR_GAP: usize = 5;

/// The preconditioner's state, allocated once per solve.
pub struct Preconditioner {
    newton: Newton,
    refresh: usize,
    /// The free set of the last factorization (empty: none yet).
    factored: Vec<bool>,
    /// Whether the last factorization succeeded.
    usable: bool,
    /// The iteration of the last assembly and of the last factorization.
    assembled_at: usize,
    factored_at: usize,
    /// `v` off the factored free set (a buffer).
    off: Vec<f64>,
}

impl Preconditioner {
    /// `None` when the problem provides no Hessian.
    pub fn new(nlp: &dyn Nlp, refresh: usize) -> Option<Self> {
        let n = nlp.dims().n_vars;
        Some(Self {
            newton: Newton::new(nlp)?,
            refresh: refresh.max(1),
            factored: Vec::with_capacity(n),
            usable: false,
            assembled_at: 0,
            factored_at: 0,
            off: vec![0.0; n],
        })
    }

    /// Forgets the factorization (a new subproblem starts).
    pub fn reset(&mut self) {
        self.factored.clear();
    }

    /// Makes the preconditioner current for iteration `it` at `p`:
    /// assembles and factors `∇²Φ` at the start of a subproblem and every
    /// `refresh` iterations (clearing the L-BFGS pairs, which belong to the
    /// old matrix), and factors it again for newly freed variables.
    /// Returns whether a factorization is usable.
    pub fn update(
        &mut self,
        nlp: &dyn Nlp,
        p: &Point,
        merit: &mut Merit,
        free: &[bool],
        it: usize,
        lbfgs: &mut Lbfgs,
    ) -> Result<bool, EvalError> {
        let refresh = self.factored.is_empty() || it >= self.assembled_at + self.refresh;
        if refresh {
            self.newton.assemble(nlp, p, merit)?;
            self.assembled_at = it;
            lbfgs.reset();
        }
        let newly_freed = free.iter().zip(&self.factored).any(|(&f, &f0)| f && !f0);
        if refresh || (newly_freed && it >= self.factored_at + REFACTOR_GAP) {
            self.factored.clear();
            self.factored.extend_from_slice(free);
            self.factored_at = it;
            self.usable = self.newton.factor_free(free);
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
            ok = newton.apply_inverse(v);
            for j in 0..v.len() {
                if !(free[j] && factored[j]) {
                    v[j] = off[j];
                }
            }
        });
        ok && d.iter().all(|x| x.is_finite())
    }
}
