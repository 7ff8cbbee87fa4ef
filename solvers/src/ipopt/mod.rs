//! IPOPT, the field's reference interior-point solver, as a backend
//! (docs/formulation.md §4.4), through its C interface loaded at run time
//! ([`ffi`]).
//!
//! IPOPT gets the NLP as every backend does: `f`, `∇f`, the constraints
//! `(c, g)` as its `g` with bounds `c = 0` and `−∞ < g ≤ 0`, their sparse
//! Jacobian, the exact Lagrangian Hessian `σ∇²f + Σλᵢ∇²cᵢ + Σμᵢ∇²gᵢ`
//! (lower triangle) and the variable bounds as its `x` bounds. Its sign
//! conventions are the suite's (`∇f + J_cᵀλ + J_gᵀμ − z_L + z_U = 0`,
//! `μ, z ≥ 0`), so its multipliers are taken as they are, except those of
//! fixed variables (`lo = hi`), which IPOPT makes parameters and returns
//! no multiplier for: theirs are what the Lagrangian gradient leaves.
//!
//! - **Time limit**: the wall-time limit is checked in IPOPT's
//!   intermediate callback, once per iteration (its `max_cpu_time` counts
//!   CPU time).
//! - **History**: the same callback records each iteration (objective,
//!   IPOPT's primal and dual infeasibility, barrier parameter, step sizes,
//!   line-search trials) and hands it to the observer.
//! - **Threads**: solves are serialized by a process-wide lock. IPOPT
//!   itself keeps no global state, but the MUMPS it is usually built with
//!   (its sequential version's MPI stand-in, and older MUMPS builds'
//!   Fortran statics) is not safe to run twice at once, and a library's
//!   build cannot be told from outside. `dataset --solver ipopt` on two
//!   threads therefore runs IPOPT's solves one after the other; the time
//!   a solve waits for the lock is not in its own time or deadline.
//! - **Options files**: IPOPT reads `ipopt.opt` from the working
//!   directory if there is one; this backend sets `option_file_name` to
//!   the empty name, which opens none, so only the settings decide.

mod callbacks;
pub mod ffi;
pub mod settings;
mod status;
mod version;

use std::ffi::CString;
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;

pub use ffi::{INSTALL_HINT, LIBRARY_VARIABLE};
pub use settings::{HessianApproximation, IpoptSettings, LinearSolver, MuStrategy};
pub use version::version;

use callbacks::Context;
use settings::OptionValue;
use status::Outcome;

use crate::nlp::Nlp;
use crate::observer::Observer;
use crate::options::{Deadline, SolveOptions};
use crate::result::{Iterations, Multipliers, SolveResult};

/// IPOPT's infinity: bounds at or beyond ±1e19 are none
/// (`nlp_lower_bound_inf`, `nlp_upper_bound_inf`).
const INFINITY: f64 = 1e20;

/// Serializes every call into the library (see the module doc).
static LOCK: Mutex<()> = Mutex::new(());

fn lock() -> MutexGuard<'static, ()> {
    // A panic while the lock was held was caught inside a callback or
    // ended that solve; the library holds no state of it.
    LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// Whether the library can be loaded (for tests and the suite's checks
/// before a bench starts); `Err` says what was tried and how to install it.
pub fn available() -> Result<(), String> {
    ffi::library().map(|_| ())
}

/// Solves `nlp` from `w0` (and the multipliers `warm`, with IPOPT's
/// `warm_start_init_point`) by IPOPT. `Err` for invalid settings, a
/// missing library, or an option or problem IPOPT refuses.
pub fn solve(
    nlp: &dyn Nlp,
    w0: &[f64],
    warm: Option<&Multipliers>,
    settings: &IpoptSettings,
    options: &SolveOptions,
    observer: &mut dyn Observer,
) -> Result<SolveResult, String> {
    settings.validate()?;
    crate::options::check_start(nlp, w0, options)?;
    let settings = settings.resolved(nlp.hessian().is_some())?;
    let lib = ffi::library()?;
    let exact = settings.hessian_approximation == HessianApproximation::Exact;
    let mut opts = settings.options(&options.tolerances, exact);
    if warm.is_some() {
        opts.push(("warm_start_init_point", OptionValue::Str("yes")));
    }
    let _guard = lock();
    let run = Run {
        nlp,
        w0,
        warm,
        options: &opts,
        exact,
        deadline: Deadline::new(options.max_time),
        output_file: None,
    };
    let t0 = Instant::now();
    let raw = run.call(lib, observer)?;
    let (status, mut message) = match status::outcome(raw.code, raw.ctx_timed_out) {
        Outcome::Status(s) => (s, format!("IPOPT: {}", status::name(raw.code))),
        Outcome::Refused => {
            return Err(format!(
                "IPOPT refused the problem or its options: {} (code {})",
                status::name(raw.code),
                raw.code
            ))
        }
    };
    if let Some(f) = &raw.failure {
        message.push_str(&format!("; a failed evaluation: {f}"));
    }
    let mut m = raw.multipliers;
    fixed_variable_multipliers(nlp, &raw.w, &mut m);
    // The last iteration IPOPT reported (its `iter_count`).
    let last = raw.history.last().map_or(0, |r| r.outer);
    let iterations = Iterations {
        outer: last,
        inner: last,
        qp: 0,
    };
    Ok(SolveResult::finished(
        status,
        message,
        raw.w,
        m,
        iterations,
        raw.history,
        t0,
    ))
}

/// One call of `IpoptSolve`, from problem creation to its freeing.
struct Run<'a> {
    nlp: &'a dyn Nlp,
    w0: &'a [f64],
    warm: Option<&'a Multipliers>,
    options: &'a [(&'static str, OptionValue)],
    exact: bool,
    deadline: Deadline,
    /// A file IPOPT writes its output to, at print level 5.
    output_file: Option<&'a std::path::Path>,
}

/// What `IpoptSolve` returned.
struct Raw {
    code: i32,
    w: Vec<f64>,
    multipliers: Multipliers,
    history: Vec<crate::result::IterationRecord>,
    ctx_timed_out: bool,
    failure: Option<String>,
}

/// `Index` of a size, or the error that the problem is too large.
fn index(n: usize, what: &str) -> Result<ffi::Index, String> {
    ffi::Index::try_from(n).map_err(|_| {
        format!(
            "IPOPT takes at most {} {what}, the problem has {n}",
            ffi::Index::MAX
        )
    })
}

impl Run<'_> {
    /// Creates the problem, sets the options, solves and frees it. The
    /// caller holds the lock.
    fn call(&self, lib: &ffi::Ipopt, observer: &mut dyn Observer) -> Result<Raw, String> {
        let nlp = self.nlp;
        let d = nlp.dims();
        let m = d.n_eq + d.n_ineq;
        let jacobian = nlp.jacobian_structure();
        let hessian = match (self.exact, nlp.hessian()) {
            (true, Some(h)) => Some((h, h.hessian_structure())),
            _ => None,
        };
        let nele_jac = index(jacobian.eq.nnz() + jacobian.ineq.nnz(), "Jacobian entries")?;
        let nele_hess = index(
            hessian.as_ref().map_or(0, |(_, p)| p.nnz()),
            "Hessian entries",
        )?;
        let clip = |v: f64| v.clamp(-INFINITY, INFINITY);
        let x_l: Vec<f64> = nlp.lower_bounds().iter().map(|&v| clip(v)).collect();
        let x_u: Vec<f64> = nlp.upper_bounds().iter().map(|&v| clip(v)).collect();
        let g_l: Vec<f64> = (0..m)
            .map(|i| if i < d.n_eq { 0.0 } else { -INFINITY })
            .collect();
        let g_u = vec![0.0; m];
        // SAFETY: the arrays have the lengths given; IPOPT copies them.
        let problem = unsafe {
            (lib.create)(
                index(d.n_vars, "variables")?,
                x_l.as_ptr(),
                x_u.as_ptr(),
                index(m, "constraints")?,
                g_l.as_ptr(),
                g_u.as_ptr(),
                nele_jac,
                nele_hess,
                0,
                callbacks::eval_f,
                callbacks::eval_g,
                callbacks::eval_grad_f,
                callbacks::eval_jac_g,
                callbacks::eval_h,
            )
        };
        if problem.is_null() {
            return Err("IPOPT could not create the problem".into());
        }
        let problem = Owned { lib, problem };
        problem.set_options(self.options)?;
        if let Some(path) = self.output_file {
            problem.output_file(path)?;
        }
        // SAFETY: a valid problem and callback.
        unsafe { (lib.set_intermediate)(problem.problem, callbacks::intermediate) };

        let mut ctx = Context {
            nlp,
            n_eq: d.n_eq,
            jacobian,
            hessian,
            deadline: self.deadline,
            observer,
            history: Vec::new(),
            timed_out: false,
            failure: None,
        };
        let mut x = self.w0.to_vec();
        let mut g = vec![0.0; m];
        let mut obj = 0.0;
        let (mut mult_g, mut z_l, mut z_u) = match self.warm {
            Some(w) => (
                w.lambda.iter().chain(&w.mu).copied().collect(),
                w.z_lo.clone(),
                w.z_hi.clone(),
            ),
            None => (vec![0.0; m], vec![0.0; d.n_vars], vec![0.0; d.n_vars]),
        };
        // SAFETY: every array has the problem's length, and `ctx` outlives
        // the call; the callbacks reach it through the user-data pointer.
        let code = unsafe {
            (lib.solve)(
                problem.problem,
                x.as_mut_ptr(),
                g.as_mut_ptr(),
                &mut obj,
                mult_g.as_mut_ptr(),
                z_l.as_mut_ptr(),
                z_u.as_mut_ptr(),
                (&mut ctx as *mut Context<'_>).cast(),
            )
        };
        let mu = mult_g.split_off(d.n_eq);
        Ok(Raw {
            code,
            w: x,
            multipliers: Multipliers {
                lambda: mult_g,
                mu,
                z_lo: z_l,
                z_hi: z_u,
            },
            history: ctx.history,
            ctx_timed_out: ctx.timed_out,
            failure: ctx.failure,
        })
    }
}

/// An `IpoptProblem`, freed when dropped.
struct Owned<'l> {
    lib: &'l ffi::Ipopt,
    problem: ffi::Problem,
}

impl Owned<'_> {
    fn set_options(&self, options: &[(&'static str, OptionValue)]) -> Result<(), String> {
        // No options file (see the module doc): an empty name opens none.
        let no_file = [("option_file_name", OptionValue::Str(""))];
        for (name, value) in no_file.iter().chain(options) {
            let key = CString::new(*name).expect("option names have no NUL");
            // SAFETY: a valid problem and NUL-terminated strings.
            let ok = unsafe {
                match value {
                    OptionValue::Num(v) => (self.lib.num_option)(self.problem, key.as_ptr(), *v),
                    OptionValue::Int(v) => (self.lib.int_option)(self.problem, key.as_ptr(), *v),
                    OptionValue::Str(s) => {
                        let v = CString::new(*s).expect("option values have no NUL");
                        (self.lib.str_option)(self.problem, key.as_ptr(), v.as_ptr())
                    }
                }
            };
            if ok == 0 {
                return Err(format!("IPOPT refused the option {name} = {value}"));
            }
        }
        Ok(())
    }

    fn output_file(&self, path: &std::path::Path) -> Result<(), String> {
        let name = CString::new(path.to_string_lossy().as_bytes())
            .map_err(|_| "the output file's name holds a NUL".to_string())?;
        // SAFETY: a valid problem and a NUL-terminated name.
        if unsafe { (self.lib.output_file)(self.problem, name.as_ptr(), 5) } == 0 {
            return Err(format!("IPOPT cannot open {}", path.display()));
        }
        Ok(())
    }
}

impl Drop for Owned<'_> {
    fn drop(&mut self) {
        // SAFETY: created by CreateIpoptProblem, freed once.
        unsafe { (self.lib.free)(self.problem) }
    }
}

impl std::fmt::Display for OptionValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            OptionValue::Num(v) => write!(f, "{v:e}"),
            OptionValue::Int(v) => write!(f, "{v}"),
            OptionValue::Str(s) => write!(f, "\"{s}\""),
        }
    }
}

/// Fills the bound multipliers of the fixed variables (`lo = hi`) from the
/// Lagrangian gradient `r = ∇f + J_cᵀλ + J_gᵀμ` at `w`: stationarity
/// there reads `r − z_lo + z_hi = 0`, so `z_hi = max(−r, 0)` and
/// `z_lo = max(r, 0)`. Left as they are if the gradient cannot be
/// evaluated (the common evaluator then reports that).
fn fixed_variable_multipliers(nlp: &dyn Nlp, w: &[f64], m: &mut Multipliers) {
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    if !(0..w.len()).any(|j| lo[j] == hi[j]) {
        return;
    }
    let mut r = vec![0.0; w.len()];
    if nlp
        .lagrangian_gradient(w, 1.0, &m.lambda, &m.mu, &mut r)
        .is_err()
    {
        return;
    }
    for j in 0..w.len() {
        if lo[j] == hi[j] {
            m.z_lo[j] = r[j].max(0.0);
            m.z_hi[j] = (-r[j]).max(0.0);
        }
    }
}
