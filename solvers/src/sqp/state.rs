//! The SQP's iteration state and its two halves (see [`crate::driver`]):
//! `judge` evaluates the point the last step reached by the common KKT
//! evaluator; `advance` builds `B` (`model_hessian`), solves the QP and
//! searches along its step (`line_search`), and moves the point and the
//! multipliers.

use super::convexify::{convexify, Convexified, Modification};
use super::qp::{self, Linearization, QpStep, QpWorkspace};
use super::{
    damped_bfgs, evaluate, filter, infeasibility_l1, land, snap_onto_bounds, timed_qp, Eval,
    ACTIVE_DUAL, BLENDS, LOCAL_PHASE, NONMONOTONE_MEMORY, QP_FORCING, RESTORATION_STEPS,
    STALL_RATIO, STALL_TIGHTENING, STALL_ZONE,
};
use super::{Convexification, Globalization, HessianKind, SqpSettings};
use crate::bounds::{bound_multipliers, on_bound};
use crate::driver::{counted, residuals, Final, Iterate, Judged, Run, Stop};
use crate::kkt::{self, KktResiduals};
use crate::nlp::{JacobianStructure, LagrangianHessian, Nlp};
use crate::options::Deadline;
use crate::result::{IterationRecord, Iterations, Multipliers, Phase, PhaseTimings, Status};
use crate::symmetric::{GramPlan, LowerPlan, Symmetric};

/// The current iterate: the point, its evaluations and derivatives.
struct Current {
    w: Vec<f64>,
    eval: Eval,
    grad: Vec<f64>,
    jc: Vec<f64>,
    jg: Vec<f64>,
}

/// `B` and what builds it: the exact Hessian's values, the Gram matrix
/// `AᵀA` of the rows taken as active, and the convexification's scratch.
struct Model {
    b: Symmetric,
    scratch: Symmetric,
    gram: Symmetric,
    gram_plans: (GramPlan, GramPlan),
    /// Where the exact Hessian's entries land in `b` (empty without one).
    hessian_plan: LowerPlan,
    /// The exact Hessian's values, and for the blends the exact and the
    /// element-wise convexified ones.
    hv: Vec<f64>,
    hv_exact: Vec<f64>,
    hv_convex: Vec<f64>,
    /// The absolute weight of `AᵀA` in `B` and the inequality rows in it.
    gram_weight: f64,
    in_gram: Vec<bool>,
    /// Whether the iterate is in the local phase ([`LOCAL_PHASE`]).
    local: bool,
    /// Whether a QP step has been taken: from then on a variable on its
    /// bound is where a QP put it ([`bound_in_gram`]).
    stepped: bool,
}

/// The share of the iterate's stationarity residual above which a placed
/// variable's pull off its bound releases it from `AᵀA`
/// ([`bound_in_gram`]).
const RELEASE_SHARE: f64 = 0.5;

/// Whether a variable at `w` with bounds `(lo, hi)` and bound multipliers
/// `z` counts as held by its bound in `AᵀA`: a multiplier above `active`,
/// or, once a QP step has been taken (`stepped`), the variable exactly on
/// the bound — where the last QP put it. Clarabel gives a bound that its
/// solution only just reaches a negligible multiplier; left out of `AᵀA`,
/// the null space held a direction that the bound blocks and along which
/// `H` curves down, no `ρ` made `H + ρAᵀA` positive definite, and the
/// step was shifted: serial3r-energy-only (single shooting) took 340
/// iterations on shifts and blends, 153 with it (docs/speed-history.md).
/// At the start no QP has placed a variable: HS034 starts on `x₁ ≥ 0`
/// with `∂f/∂x₁ = −1`, and held there its first step could not leave it.
///
/// A variable on its bound that the Lagrangian's gradient `r` (without
/// the bound multipliers) pulls off it by more than `release` (the larger
/// of the stationarity tolerance and [`RELEASE_SHARE`] of the iterate's
/// stationarity residual) is not held:
/// held, its step off the bound was damped by `ρ`, and on
/// serial3r-line-uniform at N = 100 (multiple shooting) the SQP sat at the
/// optimum with an acceleration on its bound, `r = +3.5e-6` pulling it
/// off, and stationarity 3.5e-6 for 980 iterations.
fn bound_in_gram(
    w: f64,
    (lo, hi): (f64, f64),
    (z_lo, z_hi): (f64, f64),
    (stepped, r, release): (bool, f64, f64),
    active: f64,
) -> bool {
    let placed = (on_bound(w, lo) && r > -release) || (on_bound(w, hi) && r < release);
    z_lo > active || z_hi > active || (stepped && placed)
}

impl Model {
    /// The Gram matrix `AᵀA` of the equalities, the inequalities whose
    /// multiplier is not negligible (Clarabel's duals of inactive rows are
    /// tiny but positive) and the active bounds ([`bound_in_gram`]).
    fn gram_rows(
        &mut self,
        cur: &Current,
        m: &Multipliers,
        (lo, hi): (&[f64], &[f64]),
        (r, release): (&[f64], f64),
    ) -> Result<(), Stop> {
        let model = self;
        model.gram.fill_zero();
        model.in_gram.fill(false);
        let y_max =
            m.mu.iter()
                .chain(&m.z_lo)
                .chain(&m.z_hi)
                .fold(1.0f64, |a, v| a.max(*v));
        let active = ACTIVE_DUAL * y_max;
        model
            .gram
            .add_gram(&model.gram_plans.0, &cur.jc, |_| true, 1.0);
        for (a, u) in model.in_gram.iter_mut().zip(&m.mu) {
            *a = *u > active;
        }
        let in_gram = &model.in_gram;
        model
            .gram
            .add_gram(&model.gram_plans.1, &cur.jg, |i| in_gram[i], 1.0);
        let stepped = model.stepped;
        for j in 0..cur.w.len() {
            let (w, z) = (cur.w[j], (m.z_lo[j], m.z_hi[j]));
            if bound_in_gram(w, (lo[j], hi[j]), z, (stepped, r[j], release), active) {
                model.gram.add(j, j, 1.0).map_err(pattern)?;
            }
        }
        Ok(())
    }

    /// Where only a shift makes `B` positive definite, the shift would drown
    /// the small curvatures: a blend of H with the problem's element-wise
    /// convexification C instead, if it offers one — near a solution the
    /// least of [`BLENDS`] for which `B + ρAᵀA` is positive definite,
    /// farther away C itself (shifted in turn only if even C needs it).
    /// Returns the convexification and the blend it was built from.
    #[allow(clippy::too_many_arguments)]
    fn blend(
        &mut self,
        h: &dyn LagrangianHessian,
        cur: &Current,
        m: &Multipliers,
        settings: &SqpSettings,
        convexified: Option<Convexified>,
    ) -> Result<(Option<Convexified>, Option<f64>), Stop> {
        let shifted = matches!(
            convexified.map(|c| c.modification),
            Some(Modification::Shifted { .. })
        );
        let model = self;
        if !(shifted
            && settings.convexification == Convexification::ElementWise
            && h.convex_hessian_values(&cur.w, 1.0, &m.lambda, &m.mu, &mut model.hv_convex)?)
        {
            return Ok((convexified, None));
        }
        let mut convexified = convexified;
        let mut blended = None;
        model.hv_exact.copy_from_slice(&model.hv);
        let blends: &[f64] = if model.local { &BLENDS } else { &[1.0] };
        for &t in blends {
            for ((v, x), c) in model
                .hv
                .iter_mut()
                .zip(&model.hv_exact)
                .zip(&model.hv_convex)
            {
                *v = x + t * (c - x);
            }
            model.b.fill_zero();
            model.b.add_planned(&model.hessian_plan, &model.hv);
            blended = Some(t);
            convexified = convexify(&mut model.b, &model.gram, &mut model.scratch, true);
            if matches!(
                convexified.map(|c| c.modification),
                Some(Modification::None | Modification::Augmented { .. })
            ) {
                break;
            }
        }
        Ok((convexified, blended))
    }
}

/// The SQP's state between iterations.
pub(super) struct Sqp<'a> {
    nlp: &'a dyn Nlp,
    settings: &'a SqpSettings,
    lo: &'a [f64],
    hi: &'a [f64],
    js: JacobianStructure,
    /// The exact Lagrangian Hessian (none for BFGS).
    exact: Option<&'a dyn LagrangianHessian>,
    model: Model,
    cur: Current,
    m: Multipliers,
    m_snap: Multipliers,
    /// The trial point of the line search and its evaluations.
    wt: Vec<f64>,
    trial: Eval,
    /// The Lagrangian's gradient without the bound multipliers, at the
    /// iterate (`judge` evaluates it; the bound multipliers and the Gram
    /// matrix's bounds read it).
    r: Vec<f64>,
    /// The same at the snapped point ([`Sqp::snapped`]).
    r_snap: Vec<f64>,
    /// The ℓ1 merit's penalty `ν`.
    nu: f64,
    qps: QpWorkspace,
    qp_time: std::time::Duration,
    last_step: Option<f64>,
    last_note: Option<String>,
    /// Merits of the last iterates, for the non-monotone line search.
    recent: Vec<f64>,
    flt: filter::Filter,
    stall_tolerance: f64,
    last_stationarity: f64,
    /// The residuals of the judged iterate.
    kkt: Option<KktResiduals>,
}

impl<'a> Sqp<'a> {
    /// The state at `w0` (projected into the bounds) with the multipliers
    /// `warm` (else zero); `Err` where `B`'s pattern would not fit.
    pub fn new(
        nlp: &'a dyn Nlp,
        w0: &[f64],
        warm: Option<&Multipliers>,
        settings: &'a SqpSettings,
        deadline: Deadline,
    ) -> Result<Self, String> {
        let d = nlp.dims();
        let (n, ne, ni) = (d.n_vars, d.n_eq, d.n_ineq);
        let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
        let js = nlp.jacobian_structure();
        let exact = match settings.hessian {
            HessianKind::Exact => nlp.hessian(),
            HessianKind::Bfgs => None,
        };
        let structure = exact.map(|h| h.hessian_structure());
        let hv = vec![0.0; structure.as_ref().map_or(0, |p| p.nnz())];
        // B: sparse when the exact Hessian is (multiple shooting), else
        // dense; the Gram matrix and the convexification's trial share its
        // storage.
        let mut b = match &structure {
            Some(p) => Symmetric::for_problem(n, p, &js)?,
            None => Symmetric::dense(n),
        };
        let hessian_plan = match &structure {
            Some(p) => b.plan_lower(p)?,
            None => LowerPlan::default(),
        };
        let gram = b.clone();
        let gram_plans = (
            GramPlan::new(&gram, &js.eq)?,
            GramPlan::new(&gram, &js.ineq)?,
        );
        if exact.is_none() {
            for i in 0..n {
                b.values[i * n + i] = 1.0;
            }
        }
        let w: Vec<f64> = (0..n).map(|j| w0[j].clamp(lo[j], hi[j])).collect();
        let mut m = warm
            .cloned()
            .unwrap_or_else(|| Multipliers::zeros(n, ne, ni));
        m.mu.iter_mut().for_each(|u| *u = u.max(0.0));
        let eval = || Eval {
            f: 0.0,
            c: vec![0.0; ne],
            g: vec![0.0; ni],
        };
        Ok(Self {
            nlp,
            settings,
            lo,
            hi,
            exact,
            model: Model {
                scratch: b.clone(),
                b,
                gram,
                gram_plans,
                hessian_plan,
                hv_exact: hv.clone(),
                hv_convex: hv.clone(),
                hv,
                gram_weight: 0.0,
                in_gram: vec![false; ni],
                local: false,
                stepped: false,
            },
            cur: Current {
                w,
                eval: eval(),
                grad: vec![0.0; n],
                jc: vec![0.0; js.eq.nnz()],
                jg: vec![0.0; js.ineq.nnz()],
            },
            js,
            m_snap: m.clone(),
            m,
            wt: vec![0.0; n],
            trial: eval(),
            r: vec![0.0; n],
            r_snap: vec![0.0; n],
            nu: settings.initial_merit_penalty,
            qps: QpWorkspace::until(deadline),
            qp_time: std::time::Duration::ZERO,
            last_step: None,
            last_note: None,
            recent: Vec::with_capacity(NONMONOTONE_MEMORY + 1),
            flt: filter::Filter::new(0.0),
            stall_tolerance: qp::DEFAULT_QP_TOLERANCE,
            last_stationarity: f64::INFINITY,
            kkt: None,
        })
    }

    /// Feasible but not stationary, with variables just inside bounds that
    /// the gradient pushes against (a QP's interior-point step stops short
    /// of a bound by its tolerance over the bound's dual, and more than the
    /// landing band where that dual is small): the point with them on their
    /// bounds, taken (with its residuals returned) only if it is converged.
    /// A point that cannot be evaluated is simply not taken.
    fn snapped(&mut self, run: &Run) -> Option<KktResiduals> {
        let (nlp, lo, hi) = (self.nlp, self.lo, self.hi);
        let m = &self.m;
        if !snap_onto_bounds(&self.cur.w, &self.r, lo, hi, &mut self.wt) {
            return None;
        }
        // Placed on their bounds, the variables leave the constraints by
        // as much as they moved (HS032: `x₁ = 9.4e-7` in `x₁ + x₂ + x₃ =
        // 1`, where an interior-point QP stops short of a bound whose
        // multiplier is zero): the others restore them, by least-norm
        // Gauss–Newton steps on the equalities and the active inequalities.
        let free = crate::bounds::free_variables(&self.wt, &self.r, lo, hi);
        crate::least_squares::restore(
            nlp,
            &mut self.wt,
            &free,
            run.tolerances.primal,
            RESTORATION_STEPS,
        )?;
        if nlp
            .lagrangian_gradient(&self.wt, 1.0, &m.lambda, &m.mu, &mut self.r_snap)
            .is_err()
        {
            return None;
        }
        self.m_snap.clone_from(m);
        bound_multipliers(&self.wt, &self.r_snap, lo, hi, &mut self.m_snap);
        let ks = kkt::evaluate(nlp, &self.wt, &self.m_snap)
            .ok()
            .filter(|ks| run.converged(ks))?;
        self.cur.w.copy_from_slice(&self.wt);
        std::mem::swap(&mut self.m, &mut self.m_snap);
        std::mem::swap(&mut self.r, &mut self.r_snap);
        self.last_note = Some("variables just inside bounds placed on them".to_string());
        Some(ks)
    }

    /// `B`: the exact Hessian, convexified, at the current point.
    ///
    /// At every iterate, `AᵀA` over the equalities, the inequalities with
    /// positive multipliers and the active bounds (see `convexify`): where
    /// `H + ρAᵀA` is positive definite the step is Newton's for the
    /// multipliers' active set. Where it is not, the element-wise
    /// convexification (see `Model::blend`) or a shift, without `AᵀA` far
    /// from a solution. With the augmentation only in the local phase, the
    /// far field ran on the mirror C, which converges linearly: the
    /// manipulator at N = 1000 (multiple shooting) took 11 iterations
    /// instead of 5, and the 12 bundled problems 1 245 in multiple shooting
    /// instead of 1 016.
    fn model_hessian(&mut self, primal_infeasibility: f64, release: f64) -> Result<(), Stop> {
        let Some(h) = self.exact else {
            return Ok(());
        };
        let (h, m, model) = (h, &self.m, &mut self.model);
        h.hessian_values(&self.cur.w, 1.0, &m.lambda, &m.mu, &mut model.hv)?;
        model.b.fill_zero();
        model.b.add_planned(&model.hessian_plan, &model.hv);
        model.local = primal_infeasibility <= LOCAL_PHASE;
        model.gram_rows(&self.cur, m, (self.lo, self.hi), (&self.r, release))?;
        let local = model.local;
        // Far from a solution, where no ρ makes `H + ρAᵀA` positive
        // definite, `B` is convexified without `AᵀA` (a shift on top of the
        // largest ρAᵀA drowned H there: with `convexification = "shift"`
        // pkm-line-uniform stalled at stationarity 1e-3).
        let convexified = match convexify(&mut model.b, &model.gram, &mut model.scratch, local) {
            None if !local => {
                model.gram.fill_zero();
                model.in_gram.fill(false);
                convexify(&mut model.b, &model.gram, &mut model.scratch, true)
            }
            c => c,
        };
        let (convexified, blended) = model.blend(h, &self.cur, m, self.settings, convexified)?;
        let modification = convexified.map(|c| match (c.modification, blended) {
            (Modification::None | Modification::Augmented { .. }, Some(blend)) => {
                Modification::ElementWise { blend }
            }
            (m, _) => m,
        });
        // Where B is `H + ρAᵀA` the step is Newton's, and so, with the
        // augmentation removed, are the QP's multipliers. Removing it where
        // B is a blend or shifted too made pkm-via (single shooting) crawl
        // at primal infeasibility 1e-4 for 1000 iterations instead of
        // converging.
        self.model.gram_weight = match (modification, convexified) {
            (Some(Modification::Augmented { .. }), Some(c)) => c.gram_weight,
            _ => 0.0,
        };
        match modification {
            None => {
                return Err(Stop::judged(
                    Status::NumericalError,
                    "the Lagrangian Hessian could not be made positive definite",
                ))
            }
            // Even the last blend needed a shift: B is that blend, shifted.
            Some(Modification::Shifted { rho, delta }) => {
                let (base, c) = match blended {
                    Some(t) => (
                        format!("H + {t}·(C − H)"),
                        ", C the element-wise convexified H",
                    ),
                    None => ("H".to_string(), ""),
                };
                self.last_note = Some(format!(
                    "B = {base} + {rho:.0e}·AᵀA + {delta:.0e}·I (relative){c}: \
                     the Newton step is modified"
                ))
            }
            Some(Modification::ElementWise { blend }) => {
                self.last_note = Some(format!(
                    "B = H + {blend}·(C − H), C the element-wise convexified H: \
                     the Newton step is modified"
                ))
            }
            Some(_) => {}
        }
        Ok(())
    }

    /// The QP tolerance of this iteration: a fraction of the KKT error,
    /// tightened where the stationarity stalls in the local phase.
    fn qp_tolerance(&mut self, k: &KktResiduals) -> f64 {
        if !self.model.local {
            self.stall_tolerance = qp::DEFAULT_QP_TOLERANCE;
        } else if k.stationarity <= STALL_ZONE
            && k.stationarity > STALL_RATIO * self.last_stationarity
        {
            self.stall_tolerance =
                (self.stall_tolerance * STALL_TIGHTENING).max(qp::TIGHTEST_QP_TOLERANCE);
        }
        self.last_stationarity = k.stationarity;
        (QP_FORCING * k.stationarity.max(k.primal_infeasibility)).min(self.stall_tolerance)
    }

    /// The step length the line search accepts along `step` (the trial
    /// point and its evaluations in `wt` and `trial`), or `None`: the
    /// filter first (where chosen), then the ℓ1 merit with its
    /// second-order correction when the filter rejects every length.
    fn line_search(
        &mut self,
        step: &QpStep,
        qp_tolerance: f64,
        iterations: &mut Iterations,
    ) -> Option<f64> {
        let (nlp, settings, js) = (self.nlp, self.settings, &self.js);
        let (lo, hi) = (self.lo, self.hi);
        // ℓ1 merit: penalty above the QP multipliers, directional derivative.
        let ymax = step
            .lambda
            .iter()
            .chain(&step.mu)
            .fold(0.0f64, |a, v| a.max(v.abs()));
        if self.nu < 1.1 * ymax {
            self.nu = 2.0 * ymax;
        }
        let nu = self.nu;
        let cur = &self.cur;
        let (mut lc, mut lg) = (cur.eval.c.clone(), cur.eval.g.clone());
        js.eq.mul_add(&cur.jc, &step.d, &mut lc);
        js.ineq.mul_add(&cur.jg, &step.d, &mut lg);
        let m0 = infeasibility_l1(&cur.eval.c, &cur.eval.g);
        // ∇fᵀd: the filter's switching condition; with the change of the
        // ℓ1 infeasibility, the merit's directional derivative.
        let f_slope = cur
            .grad
            .iter()
            .zip(&step.d)
            .map(|(a, b)| a * b)
            .sum::<f64>();
        let slope = f_slope + nu * (infeasibility_l1(&lc, &lg) - m0);
        let phi = cur.eval.f + nu * m0;
        // Non-monotone (watchdog) reference: the largest merit of the last
        // few iterates at the current ν, so that a full Newton step that
        // the ℓ1 merit would reject (the Maratos effect) can pass.
        self.recent.push(phi);
        if self.recent.len() > NONMONOTONE_MEMORY {
            self.recent.remove(0);
        }
        let local = self.model.local;
        let phi_ref = if local {
            self.recent.iter().copied().fold(phi, f64::max)
        } else {
            phi
        };
        let merit = |e: &Eval| e.f + nu * infeasibility_l1(&e.c, &e.g);
        let use_filter = settings.globalization == Globalization::Filter;
        let (mut verdict, mut alpha, mut accepted) = (filter::Acceptance::Rejected, 1.0, false);
        if use_filter {
            (verdict, alpha, accepted) = self.filter_search(&step.d, m0, f_slope);
        }
        let (cur, js) = (&self.cur, &self.js);
        for attempt in 0..settings.max_backtracks {
            if accepted {
                break;
            }
            land(&cur.w, &step.d, alpha, lo, hi, &mut self.wt);
            let ok = evaluate(nlp, &self.wt, &mut self.trial).is_ok();
            if ok && merit(&self.trial) <= phi_ref + settings.armijo * alpha * slope.min(0.0) {
                accepted = true;
                break;
            }
            // A rejected full step near a solution: the second-order
            // correction (Nocedal & Wright, section 18.3) re-solves the QP
            // with the constraints' curvature along `d`,
            // `J d̂ + c(w + d) − J d = 0`, and tries `w + d̂` before
            // backtracking — the remedy for the Maratos effect of the ℓ1
            // merit.
            if ok && attempt == 0 && local {
                let (mut c2, mut g2) = (self.trial.c.clone(), self.trial.g.clone());
                let minus_d: Vec<f64> = step.d.iter().map(|v| -v).collect();
                js.eq.mul_add(&cur.jc, &minus_d, &mut c2);
                js.ineq.mul_add(&cur.jg, &minus_d, &mut g2);
                let soc_lin = linearization(&self.model.b, cur, js, lo, hi, &c2, &g2);
                let soc = timed_qp(
                    &mut self.qps,
                    &soc_lin,
                    settings,
                    qp_tolerance,
                    &mut self.qp_time,
                    iterations,
                );
                if let Some(soc) = soc.filter(|s| !s.elastic) {
                    land(&cur.w, &soc.d, 1.0, lo, hi, &mut self.wt);
                    if evaluate(nlp, &self.wt, &mut self.trial).is_ok()
                        && merit(&self.trial) <= phi + settings.armijo * slope.min(0.0)
                    {
                        accepted = true;
                        self.last_note = Some("second-order correction".to_string());
                        break;
                    }
                }
            }
            alpha *= 0.5;
        }
        if verdict == filter::Acceptance::Infeasibility {
            self.flt.add(m0, cur.eval.f);
        }
        // The filter was tried and rejected every length: the merit decided.
        if use_filter && verdict == filter::Acceptance::Rejected && accepted {
            self.last_note
                .get_or_insert_with(|| "the filter rejected the step; ℓ1 merit".to_string());
        }
        accepted.then_some(alpha)
    }

    /// The filter's backtracking along `d` (from the current point, whose
    /// ℓ1 infeasibility is `m0` and whose objective's slope along `d` is
    /// `f_slope`): the filter's verdict, the step length and whether it
    /// was accepted; where no length is, the filter is reset and the merit
    /// starts again from the full step.
    fn filter_search(
        &mut self,
        d: &[f64],
        m0: f64,
        f_slope: f64,
    ) -> (filter::Acceptance, f64, bool) {
        let (nlp, cur) = (self.nlp, &self.cur);
        let mut verdict = filter::Acceptance::Rejected;
        let mut alpha = 1.0;
        for _ in 0..self.settings.max_backtracks {
            land(&cur.w, d, alpha, self.lo, self.hi, &mut self.wt);
            if evaluate(nlp, &self.wt, &mut self.trial).is_ok() {
                let theta = infeasibility_l1(&self.trial.c, &self.trial.g);
                verdict = self
                    .flt
                    .judge(m0, cur.eval.f, f_slope, alpha, theta, self.trial.f);
                if verdict != filter::Acceptance::Rejected {
                    return (verdict, alpha, true);
                }
            }
            alpha *= 0.5;
        }
        self.flt = filter::Filter::new(m0);
        (verdict, 1.0, false)
    }

    /// Moves to the accepted trial point: the multipliers by `alpha` of the
    /// way to the QP's, the derivatives there, and BFGS's `B`.
    fn take_step(&mut self, step: &QpStep, alpha: f64) -> Result<(), Stop> {
        let nlp = self.nlp;
        let m = &mut self.m;
        for (l, s) in m.lambda.iter_mut().zip(&step.lambda) {
            *l += alpha * (s - *l);
        }
        for (u, s) in m.mu.iter_mut().zip(&step.mu) {
            *u += alpha * (s - *u);
        }
        let old_w = std::mem::replace(&mut self.cur.w, self.wt.clone());
        std::mem::swap(&mut self.cur.eval, &mut self.trial);
        let cur = &mut self.cur;
        nlp.gradient(&cur.w, &mut cur.grad)?;
        nlp.jacobian_values(&cur.w, &mut cur.jc, &mut cur.jg)?;
        if self.exact.is_none() {
            let n = cur.w.len();
            let mut y_new = vec![0.0; n];
            let mut y_old = vec![0.0; n];
            nlp.lagrangian_gradient(&cur.w, 1.0, &m.lambda, &m.mu, &mut y_new)?;
            nlp.lagrangian_gradient(&old_w, 1.0, &m.lambda, &m.mu, &mut y_old)?;
            let s: Vec<f64> = (0..n).map(|j| cur.w[j] - old_w[j]).collect();
            let y: Vec<f64> = (0..n).map(|j| y_new[j] - y_old[j]).collect();
            damped_bfgs(&mut self.model.b.values, n, &s, &y);
        }
        self.last_step = Some(alpha);
        Ok(())
    }
}

/// A Hessian or Jacobian entry outside the pattern they declared.
fn pattern(e: impl std::fmt::Display) -> Stop {
    Stop::plain(
        Status::EvaluationError,
        format!("the problem's sparsity patterns are inconsistent: {e}"),
    )
}

/// The QP data at the current point, with the constraint values `c`, `g`
/// (the point's own, or the second-order correction's).
fn linearization<'s>(
    b: &'s Symmetric,
    cur: &'s Current,
    js: &'s JacobianStructure,
    lo: &'s [f64],
    hi: &'s [f64],
    c: &'s [f64],
    g: &'s [f64],
) -> Linearization<'s> {
    Linearization {
        b,
        grad: &cur.grad,
        c,
        g,
        structure: js,
        jc: &cur.jc,
        jg: &cur.jg,
        w: &cur.w,
        lo,
        hi,
    }
}

impl Iterate for Sqp<'_> {
    fn start(&mut self, _run: &mut Run) -> Result<(), Stop> {
        let (nlp, cur) = (self.nlp, &mut self.cur);
        evaluate(nlp, &cur.w, &mut cur.eval)?;
        nlp.gradient(&cur.w, &mut cur.grad)?;
        nlp.jacobian_values(&cur.w, &mut cur.jc, &mut cur.jg)?;
        self.flt = filter::Filter::new(infeasibility_l1(&cur.eval.c, &cur.eval.g));
        Ok(())
    }

    fn judge(&mut self, run: &mut Run) -> Result<Judged, Stop> {
        let (nlp, m) = (self.nlp, &mut self.m);
        nlp.lagrangian_gradient(&self.cur.w, 1.0, &m.lambda, &m.mu, &mut self.r)?;
        bound_multipliers(&self.cur.w, &self.r, self.lo, self.hi, m);
        let mut k = kkt::evaluate(nlp, &self.cur.w, m)?;
        if !run.converged(&k) && k.primal_infeasibility <= run.tolerances.primal {
            if let Some(ks) = self.snapped(run) {
                k = ks;
            }
        }
        let m = &self.m;
        let record = IterationRecord {
            outer: run.iterations.outer,
            inner: run.iterations.inner,
            objective: k.objective,
            primal_infeasibility: k.primal_infeasibility,
            stationarity: k.stationarity,
            penalty: Some(self.nu),
            multiplier_norm: Some(m.constraint_norm()),
            step: self.last_step,
            note: self.last_note.take(),
            ..Default::default()
        };
        self.kkt = Some(k.clone());
        Ok(Judged::new(k, record))
    }

    fn limit(&self, iterations: &Iterations) -> Option<String> {
        (iterations.outer >= self.settings.max_iterations)
            .then(|| counted(iterations.outer, "iteration"))
    }

    fn advance(&mut self, run: &mut Run) -> Result<(), Stop> {
        let k = self.kkt.clone().unwrap_or_default();
        // A bound whose pull is a large part of what stationarity still
        // lacks is released (`bound_in_gram`).
        let release = run
            .tolerances
            .stationarity
            .max(RELEASE_SHARE * k.stationarity_unscaled);
        self.model_hessian(k.primal_infeasibility, release)?;
        let qp_tolerance = self.qp_tolerance(&k);
        let (cur, js) = (&self.cur, &self.js);
        let lin = linearization(
            &self.model.b,
            cur,
            js,
            self.lo,
            self.hi,
            &cur.eval.c,
            &cur.eval.g,
        );
        let step = timed_qp(
            &mut self.qps,
            &lin,
            self.settings,
            qp_tolerance,
            &mut self.qp_time,
            &mut run.iterations,
        );
        let Some(mut step) = step else {
            return Err(if self.qps.out_of_time {
                Stop::judged(Status::MaxTime, "the wall-time limit was reached in a QP")
            } else {
                Stop::judged(
                    Status::NumericalError,
                    "the QP and its elastic relaxation both failed",
                )
            });
        };
        if step.elastic {
            self.last_note = Some(format!("elastic QP (Clarabel: {:?})", step.status));
        } else {
            // The QP's duals with B's `ρAᵀA` are off by ρ times the rows' values.
            step.remove_augmentation(&lin, self.model.gram_weight, &self.model.in_gram);
        }
        let Some(alpha) = self.line_search(&step, qp_tolerance, &mut run.iterations) else {
            return Err(if self.qps.out_of_time || run.deadline.passed() {
                Stop::judged(
                    Status::MaxTime,
                    "the wall-time limit was reached in the line search",
                )
            } else {
                Stop::judged(Status::InsufficientProgress, "the merit line search failed")
            });
        };
        self.take_step(&step, alpha)?;
        self.model.stepped = true;
        run.iterations.outer += 1;
        Ok(())
    }

    fn finish(&mut self) -> Final {
        Final {
            w: self.cur.w.clone(),
            multipliers: self.m.clone(),
            residuals: self.kkt.as_ref().map(residuals).unwrap_or_default(),
            note: String::new(),
        }
    }

    fn timings(&self, timings: &mut PhaseTimings) {
        timings.add(Phase::QpSolve, self.qp_time);
    }
}

#[cfg(test)]
mod tests {
    use super::bound_in_gram;

    /// A bound counts as active by its multiplier, or, after a QP step, by
    /// the variable on it; a variable off its bounds with a negligible
    /// multiplier does not, nor one on its bound at the start.
    #[test]
    fn a_variable_a_step_placed_on_its_bound_is_in_the_gram_matrix_whatever_its_multiplier() {
        let (active, none) = (1e-6, (0.0, 0.0));
        let placed = (true, 0.0, 1e-6);
        assert!(bound_in_gram(0.0, (0.0, 1.0), none, placed, active));
        assert!(bound_in_gram(1.0, (0.0, 1.0), none, placed, active));
        assert!(!bound_in_gram(
            0.0,
            (0.0, 1.0),
            none,
            (false, 0.0, 1e-6),
            active
        ));
        assert!(bound_in_gram(
            0.5,
            (0.0, 1.0),
            (1e-3, 0.0),
            (false, 0.0, 1e-6),
            active
        ));
        assert!(!bound_in_gram(0.5, (0.0, 1.0), (1e-9, 0.0), placed, active));
        assert!(!bound_in_gram(1e-9, (0.0, 1.0), none, placed, active));
        // Placed, but the gradient pulls it off by more than the release.
        assert!(!bound_in_gram(
            1.0,
            (0.0, 1.0),
            none,
            (true, 3.5e-6, 1e-6),
            active
        ));
        assert!(!bound_in_gram(
            0.0,
            (0.0, 1.0),
            none,
            (true, -3.5e-6, 1e-6),
            active
        ));
        assert!(bound_in_gram(
            1.0,
            (0.0, 1.0),
            none,
            (true, 5e-7, 1e-6),
            active
        ));
        assert!(bound_in_gram(
            1.0,
            (0.0, 1.0),
            none,
            (true, -1.0, 1e-6),
            active
        ));
        let free = (f64::NEG_INFINITY, f64::INFINITY);
        assert!(!bound_in_gram(0.5, free, none, placed, active));
    }
}
