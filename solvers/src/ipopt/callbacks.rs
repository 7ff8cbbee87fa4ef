//! The callbacks IPOPT calls, and the state they share: the NLP as IPOPT
//! sees it (`g = (c, g)` with the equalities first), the deadline, the
//! observer and the history.
//!
//! Every callback catches a panic (unwinding into C is undefined) and an
//! evaluation error, keeps the first for the result's message, and
//! answers IPOPT with `false`, which IPOPT treats as a failed evaluation
//! (it cuts the step back, or stops).

use std::panic::{catch_unwind, AssertUnwindSafe};

use super::ffi::{CbBool, Index, Number, UserData};
use crate::nlp::{LagrangianHessian, Nlp};
use crate::observer::Observer;
use crate::options::Deadline;
use crate::result::IterationRecord;
use crate::sparse::SparsityPattern;
use crate::JacobianStructure;

/// What the callbacks share, behind IPOPT's user-data pointer.
pub(super) struct Context<'a> {
    pub nlp: &'a dyn Nlp,
    pub n_eq: usize,
    pub jacobian: JacobianStructure,
    /// The Hessian and its lower-triangle pattern (exact Hessian only).
    pub hessian: Option<(&'a dyn LagrangianHessian, SparsityPattern)>,
    pub deadline: Deadline,
    pub observer: &'a mut dyn Observer,
    pub history: Vec<IterationRecord>,
    /// The solve was stopped from the intermediate callback because the
    /// deadline passed.
    pub timed_out: bool,
    /// The first evaluation that failed, or panicked, with its reason.
    pub failure: Option<String>,
}

impl Context<'_> {
    fn fail(&mut self, what: &str, why: String) {
        if self.failure.is_none() {
            self.failure = Some(format!("{what}: {why}"));
        }
    }
}

/// Runs `body` on the context behind `user`, turning an error or a panic
/// into IPOPT's `false`.
fn guarded(
    user: UserData,
    what: &str,
    body: impl FnOnce(&mut Context<'_>) -> Result<(), crate::EvalError>,
) -> CbBool {
    // SAFETY: `user` is the `&mut Context` that `run` handed to
    // `IpoptSolve`, alive for the whole solve; IPOPT calls back on the
    // solving thread, one callback at a time.
    let ctx = unsafe { &mut *(user as *mut Context<'_>) };
    match catch_unwind(AssertUnwindSafe(|| body(&mut *ctx))) {
        Ok(Ok(())) => 1,
        Ok(Err(e)) => {
            ctx.fail(what, e.to_string());
            0
        }
        Err(panic) => {
            let why = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "a panic".into());
            ctx.fail(what, format!("panicked: {why}"));
            0
        }
    }
}

/// A slice of IPOPT's, empty where IPOPT passes null with a zero length.
///
/// # Safety
/// `p` points to `len` valid numbers, or `len` is 0.
unsafe fn slice<'a, T>(p: *const T, len: usize) -> &'a [T] {
    if len == 0 || p.is_null() {
        &[]
    } else {
        std::slice::from_raw_parts(p, len)
    }
}

/// # Safety
/// As [`slice`], for writing.
unsafe fn slice_mut<'a, T>(p: *mut T, len: usize) -> &'a mut [T] {
    if len == 0 || p.is_null() {
        &mut []
    } else {
        std::slice::from_raw_parts_mut(p, len)
    }
}

/// Writes a sparsity pattern's positions into IPOPT's index arrays (C
/// style, 0-based).
fn write_structure(
    entries: impl Iterator<Item = (usize, usize)>,
    rows: &mut [Index],
    cols: &mut [Index],
) {
    for ((r, c), (ri, ci)) in entries.zip(rows.iter_mut().zip(cols.iter_mut())) {
        *ri = r as Index;
        *ci = c as Index;
    }
}

pub(super) unsafe extern "C" fn eval_f(
    n: Index,
    x: *const Number,
    _new_x: CbBool,
    obj: *mut Number,
    user: UserData,
) -> CbBool {
    guarded(user, "the objective", |ctx| {
        let v = ctx.nlp.objective(slice(x, n as usize))?;
        *obj = v;
        Ok(())
    })
}

pub(super) unsafe extern "C" fn eval_grad_f(
    n: Index,
    x: *const Number,
    _new_x: CbBool,
    grad: *mut Number,
    user: UserData,
) -> CbBool {
    guarded(user, "the gradient", |ctx| {
        let n = n as usize;
        ctx.nlp.gradient(slice(x, n), slice_mut(grad, n))
    })
}

pub(super) unsafe extern "C" fn eval_g(
    n: Index,
    x: *const Number,
    _new_x: CbBool,
    m: Index,
    g: *mut Number,
    user: UserData,
) -> CbBool {
    guarded(user, "the constraints", |ctx| {
        let (c, g) = slice_mut(g, m as usize).split_at_mut(ctx.n_eq);
        ctx.nlp.constraints(slice(x, n as usize), c, g)
    })
}

pub(super) unsafe extern "C" fn eval_jac_g(
    n: Index,
    x: *const Number,
    _new_x: CbBool,
    _m: Index,
    nele: Index,
    rows: *mut Index,
    cols: *mut Index,
    values: *mut Number,
    user: UserData,
) -> CbBool {
    guarded(user, "the Jacobian", |ctx| {
        let nele = nele as usize;
        let s = &ctx.jacobian;
        if values.is_null() {
            let eq = s.eq.rows.iter().zip(&s.eq.cols).map(|(&r, &c)| (r, c));
            let ineq = s.ineq.rows.iter().zip(&s.ineq.cols);
            let all = eq.chain(ineq.map(|(&r, &c)| (ctx.n_eq + r, c)));
            write_structure(all, slice_mut(rows, nele), slice_mut(cols, nele));
            return Ok(());
        }
        let (jc, jg) = slice_mut(values, nele).split_at_mut(s.eq.nnz());
        ctx.nlp.jacobian_values(slice(x, n as usize), jc, jg)
    })
}

pub(super) unsafe extern "C" fn eval_h(
    n: Index,
    x: *const Number,
    _new_x: CbBool,
    obj_factor: Number,
    m: Index,
    lambda: *const Number,
    _new_lambda: CbBool,
    nele: Index,
    rows: *mut Index,
    cols: *mut Index,
    values: *mut Number,
    user: UserData,
) -> CbBool {
    guarded(user, "the Hessian", |ctx| {
        let nele = nele as usize;
        let Some((h, pattern)) = &ctx.hessian else {
            return Err(crate::EvalError::NotProvided(crate::Quantity::Hessian));
        };
        if values.is_null() {
            let all = pattern
                .rows
                .iter()
                .zip(&pattern.cols)
                .map(|(&r, &c)| (r, c));
            write_structure(all, slice_mut(rows, nele), slice_mut(cols, nele));
            return Ok(());
        }
        let (lam, mu) = slice(lambda, m as usize).split_at(ctx.n_eq);
        h.hessian_values(
            slice(x, n as usize),
            obj_factor,
            lam,
            mu,
            slice_mut(values, nele),
        )
    })
}

pub(super) unsafe extern "C" fn intermediate(
    alg_mod: Index,
    iter_count: Index,
    obj_value: Number,
    inf_pr: Number,
    inf_du: Number,
    mu: Number,
    _d_norm: Number,
    _regularization: Number,
    alpha_du: Number,
    alpha_pr: Number,
    ls_trials: Index,
    user: UserData,
) -> CbBool {
    let mut go_on = true;
    let ok = guarded(user, "the iteration callback", |ctx| {
        let record = IterationRecord {
            outer: iter_count.max(0) as usize,
            inner: 1,
            objective: obj_value,
            primal_infeasibility: inf_pr,
            stationarity: inf_du,
            penalty: None,
            multiplier_norm: None,
            step: (iter_count > 0).then_some(alpha_pr),
            note: (alg_mod == 1).then(|| "restoration phase".to_string()),
            barrier: Some(mu),
            dual_step: (iter_count > 0).then_some(alpha_du),
            trials: (iter_count > 0).then_some(ls_trials.max(0) as usize),
        };
        ctx.observer.observe(&record);
        ctx.history.push(record);
        if ctx.deadline.passed() {
            ctx.timed_out = true;
            go_on = false;
        }
        Ok(())
    });
    CbBool::from(ok == 1 && go_on)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_null_pointer_with_no_entries_is_an_empty_slice() {
        // SAFETY: length 0.
        let s: &[f64] = unsafe { slice(std::ptr::null(), 0) };
        assert!(s.is_empty());
    }
}
