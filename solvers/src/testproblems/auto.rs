//! An [`Nlp`] from its functions alone: a problem written once, generically
//! over the number type, gets its gradient and Jacobian from dual numbers
//! (one pass per variable) and its Lagrangian Hessian from hyper-dual
//! numbers (one pass per entry of the lower triangle). Exact to round-off,
//! and meant for small problems: the classic test set of [`super::classic`].

use num_dual::{Dual64, DualNum, HyperDual64};

use crate::error::{check_finite, EvalError, Quantity};
use crate::nlp::{JacobianStructure, LagrangianHessian, Nlp, NlpDims};
use crate::sparse::SparsityPattern;

/// A problem's functions in this crate's form: `min f(x)` subject to
/// `c(x) = 0`, `g(x) ≤ 0` and the bounds.
pub trait Functions {
    /// Writes `f(x)`, `c(x)` and `g(x)`; `c` and `g` come zeroed, of the
    /// problem's sizes.
    fn eval<T: DualNum<Primitive = f64> + Copy>(&self, x: &[T], c: &mut [T], g: &mut [T]) -> T;
}

/// The NLP of a [`Functions`] with its sizes, bounds and start.
pub struct AutoNlp<P> {
    pub functions: P,
    pub dims: NlpDims,
    pub lo: Vec<f64>,
    pub hi: Vec<f64>,
    pub x0: Vec<f64>,
}

impl<P: Functions> AutoNlp<P> {
    /// The problem of `functions` of sizes `dims` without bounds, started
    /// at the origin.
    pub fn unbounded(functions: P, dims: NlpDims) -> Self {
        let n = dims.n_vars;
        Self {
            functions,
            dims,
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
            x0: vec![0.0; n],
        }
    }

    /// Evaluates at `x` lifted to `T` by `lift(j, x_j)`.
    fn lifted<T: DualNum<Primitive = f64> + Copy>(
        &self,
        x: &[f64],
        lift: impl Fn(usize, f64) -> T,
    ) -> Result<(T, Vec<T>, Vec<T>), EvalError> {
        let xs: Vec<T> = x.iter().enumerate().map(|(j, &v)| lift(j, v)).collect();
        let mut c = vec![T::zero(); self.dims.n_eq];
        let mut g = vec![T::zero(); self.dims.n_ineq];
        let f = self.functions.eval(&xs, &mut c, &mut g);
        Ok((f, c, g))
    }

    /// The dual numbers of one pass seeded on variable `j`.
    fn column(&self, x: &[f64], j: usize) -> Result<(Dual64, Vec<Dual64>, Vec<Dual64>), EvalError> {
        self.lifted(x, |i, v| Dual64::new(v, if i == j { 1.0 } else { 0.0 }))
    }
}

impl<P: Functions> Nlp for AutoNlp<P> {
    fn dims(&self) -> NlpDims {
        self.dims
    }
    fn lower_bounds(&self) -> &[f64] {
        &self.lo
    }
    fn upper_bounds(&self) -> &[f64] {
        &self.hi
    }
    fn initial_point(&self) -> Vec<f64> {
        self.x0.clone()
    }
    fn objective(&self, x: &[f64]) -> Result<f64, EvalError> {
        let (f, _, _) = self.lifted(x, |_, v| v)?;
        check_finite(Quantity::Objective, &[f])?;
        Ok(f)
    }
    fn gradient(&self, x: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        for (j, out) in grad.iter_mut().enumerate() {
            *out = self.column(x, j)?.0.eps;
        }
        check_finite(Quantity::Gradient, grad)
    }
    fn constraints(&self, x: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
        let (_, cv, gv) = self.lifted(x, |_, v| v)?;
        c.copy_from_slice(&cv);
        g.copy_from_slice(&gv);
        check_finite(Quantity::Equalities, c)?;
        check_finite(Quantity::Inequalities, g)
    }
    fn jacobian_structure(&self) -> JacobianStructure {
        JacobianStructure {
            eq: SparsityPattern::dense(self.dims.n_eq, self.dims.n_vars),
            ineq: SparsityPattern::dense(self.dims.n_ineq, self.dims.n_vars),
        }
    }
    fn jacobian_values(&self, x: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        let n = self.dims.n_vars;
        for j in 0..n {
            let (_, c, g) = self.column(x, j)?;
            // Dense patterns are row-major.
            for (i, ci) in c.iter().enumerate() {
                jc[i * n + j] = ci.eps;
            }
            for (i, gi) in g.iter().enumerate() {
                jg[i * n + j] = gi.eps;
            }
        }
        check_finite(Quantity::Jacobian, jc)?;
        check_finite(Quantity::Jacobian, jg)
    }
    fn hessian(&self) -> Option<&dyn LagrangianHessian> {
        Some(self)
    }
}

impl<P: Functions> LagrangianHessian for AutoNlp<P> {
    fn hessian_structure(&self) -> SparsityPattern {
        SparsityPattern::lower_triangle(self.dims.n_vars)
    }
    fn hessian_values(
        &self,
        x: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        values: &mut [f64],
    ) -> Result<(), EvalError> {
        let n = self.dims.n_vars;
        let mut k = 0;
        for i in 0..n {
            for j in 0..=i {
                let seed = |l: usize, v: f64| {
                    let one = |m: usize| if l == m { 1.0 } else { 0.0 };
                    HyperDual64::new(v, one(i), one(j), 0.0)
                };
                let (f, c, g) = self.lifted(x, seed)?;
                let mut h = sigma * f.eps1eps2;
                h += c
                    .iter()
                    .zip(lambda)
                    .map(|(a, l)| l * a.eps1eps2)
                    .sum::<f64>();
                h += g.iter().zip(mu).map(|(a, m)| m * a.eps1eps2).sum::<f64>();
                values[k] = h;
                k += 1;
            }
        }
        check_finite(Quantity::Hessian, values)
    }
}
