//! Settings of the ALD backend (`[solver.ald]` in a problem file).

use serde::{Deserialize, Serialize};

/// Which ALD variant runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Variant {
    /// Powell–Hestenes–Rockafellar augmented Lagrangian over `c` and `g`.
    #[default]
    Plain,
    /// The thesis's ALDP (annex A): the end and via conditions
    /// ([`Nlp::projected_equalities`](crate::nlp::Nlp::projected_equalities))
    /// are kept satisfied at every iterate by projecting the search
    /// direction onto their tangent space, `P = I − Qᵀ(QQᵀ)⁻¹Q`, and
    /// restoring feasibility by Gauss–Newton steps; the inequalities (and
    /// in multiple shooting the defects) enter the augmented Lagrangian.
    /// The start is first restored onto the projected equalities (the
    /// solve stops with `insufficient_progress` if it cannot be), and
    /// their least-squares multipliers are tracked at every inner
    /// iteration (`tangent.rs`). It has no Newton directions
    /// ([`AldSettings::inner_direction`]).
    Projected,
}

/// The inner solver's direction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum InnerDirection {
    /// Newton when the problem provides a sparse Lagrangian Hessian (see
    /// [`hessian_is_sparse`]), preconditioned L-BFGS when it provides a
    /// dense one, plain L-BFGS when it provides none. The default. With a
    /// dense Hessian (single shooting, whose rollout couples every pair of
    /// variables) a Newton iteration costs second-order sensitivities
    /// through the rollout and an O(n³) factorization at every step, while
    /// the preconditioner pays them once per
    /// [`AldSettings::preconditioner_refresh`] steps and takes 6.8–24 times
    /// fewer iterations than Jacobi-scaled L-BFGS on the bundled problems
    /// (single runs from their own starts at 45744b8: serial3r-via 3 713
    /// against 25 149, serial3r-line-uniform 191 against 4 606);
    /// with a sparse one (multiple shooting, whose augmented Lagrangian
    /// couples the states through the defects and is badly conditioned for
    /// L-BFGS) Newton converges where L-BFGS stalls.
    #[default]
    Auto,
    /// L-BFGS with a diagonal initial matrix (Jacobi scales from the
    /// Hessian's diagonal when there is one): the thesis's method.
    Lbfgs,
    /// L-BFGS whose initial matrix is the factored generalized Hessian of
    /// the augmented Lagrangian on the free variables, refreshed every
    /// [`AldSettings::preconditioner_refresh`] iterations (when the problem
    /// provides a Hessian; in the projected variant restricted to the
    /// equalities' tangent space), the Jacobi one otherwise.
    Preconditioned,
    /// Newton on the free variables with the generalized Hessian of the
    /// augmented Lagrangian (when the problem provides a Hessian; plain
    /// variant only), L-BFGS where it fails.
    Newton,
}

/// Which inequalities a Newton direction's model of the augmented
/// Lagrangian holds active.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum NewtonInequalities {
    /// Those active at the point, `μ + ρg > 0`: the generalized Hessian.
    /// The default.
    #[default]
    AtPoint,
    /// Also those the step makes active, `μ + ρ(g + J_g d) > 0`: they join
    /// the model and the step is solved again until none joins (at most 8
    /// solves; the penalty's other branch, as a semismooth Newton step
    /// takes it). Where the line search cuts that step, the point's model
    /// gives the step instead. Not the default: over the twelve bundled
    /// problems in multiple shooting it takes 11 158 inner iterations
    /// against 13 212 and 15.4 s against 21.4 s, but more on three of them
    /// and 1.5 times the time on serial3r-line-uniform at N = 300
    /// (docs/speed-history.md).
    Predicted,
}

/// Which rows a raise of the penalty raises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PenaltyRows {
    /// Every row: one penalty `ρ` (the thesis's). The default.
    #[default]
    All,
    /// The equalities and the violated inequalities: an inequality whose
    /// own violation `|max(g_i, −μ_i/ρ_i)|` is within the outer loop's
    /// tolerance `η` keeps its penalty `ρ_i`, and a violated one takes the
    /// raised `ρ` (Powell's individual penalties, for the inequalities).
    /// Where the defects need a large penalty and the effort limits do
    /// not, the limits' terms keep the curvature `ρ_i ∇g∇gᵀ` of a small
    /// one. Not the default: over the twelve bundled problems in multiple
    /// shooting it took 13 832 inner iterations against 13 212 (fewer on
    /// five). On the scaling study's uniform grids it takes far fewer
    /// (serial3r-line-uniform at N = 100: 216 against 880, at N = 300: 386
    /// against 1 472; pkm-line-uniform at N = 1000: 105 against 501).
    /// Keeping the equalities' own penalties too, or keeping a violated
    /// row's, left pkm-line-uniform at N = 1000 at a 60 s limit. In single
    /// shooting the twelve took 14 911 against 15 031 (fewer on two, more
    /// on three; docs/speed-history.md).
    Violated,
}

impl InnerDirection {
    /// The direction `Auto` stands for on `nlp` (the others stand for
    /// themselves).
    pub fn resolve(self, nlp: &dyn crate::nlp::Nlp) -> InnerDirection {
        match self {
            InnerDirection::Auto => {
                let n = nlp.dims().n_vars;
                match nlp.hessian() {
                    Some(h) if hessian_is_sparse(n, h.hessian_structure().nnz()) => {
                        InnerDirection::Newton
                    }
                    Some(_) => InnerDirection::Preconditioned,
                    None => InnerDirection::Lbfgs,
                }
            }
            other => other,
        }
    }
}

/// Whether a Lagrangian Hessian of `n` variables with `nnz` structural
/// nonzeros in its lower triangle counts as sparse for
/// [`InnerDirection::Auto`]: at most [`SPARSE_ROW_NONZEROS`] per variable
/// on average, or sparse enough for the sparse storage
/// ([`crate::symmetric::is_sparse`]: at most a tenth of the lower
/// triangle). The first test is the structure's, whatever `n`: multiple
/// shooting has 4–12 nonzeros per variable at every N, single shooting
/// `(n + 1)/2` (so single shooting passes it only below 32 variables, where
/// a dense factorization costs next to nothing). The storage's test alone
/// (the rule before) sent multiple shooting at N = 10 to L-BFGS, where it
/// needs 60–170 times more inner iterations than Newton; there the Newton
/// matrix is still stored dense, as that test decides.
pub fn hessian_is_sparse(n: usize, nnz: usize) -> bool {
    nnz <= SPARSE_ROW_NONZEROS * n || crate::symmetric::is_sparse(nnz, n)
}

/// See [`hessian_is_sparse`].
pub const SPARSE_ROW_NONZEROS: usize = 16;

/// The preset an outer-loop [`Schedule`] starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// The default: see [`Schedule::robust`].
    #[default]
    Robust,
    /// The thesis's values: see [`Schedule::thesis`].
    Thesis,
}

/// The outer loop's schedule (Conn, Gould & Toint's, which the thesis's
/// Fig. 3.4 follows). With the penalty `ρ` and tolerances `ω` (inner
/// optimality) and `η` (feasibility): after an inner solve to `ω`,
///
/// * if the violation is within `η`, the multipliers are updated,
///   `ω ← ω ρ^(−β_ω)`, `η ← η ρ^(−β_η)`;
/// * otherwise `ρ ← penalty_factor · ρ`, `ω ← ω_s ρ^(−α_ω)`, `η ← η_s ρ^(−α_η)`;
///
/// never below the final tolerances.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Schedule {
    /// Initial penalty `ρ_0`.
    pub initial_penalty: f64,
    /// Factor by which `ρ` grows when the violation is not within `η`.
    pub penalty_factor: f64,
    pub omega_s: f64,
    pub eta_s: f64,
    pub alpha_omega: f64,
    pub alpha_eta: f64,
    pub beta_omega: f64,
    pub beta_eta: f64,
    /// Initial `ω_0`; default `ω_s ρ_0^(−α_ω)`.
    pub initial_omega: Option<f64>,
    /// Initial `η_0`; default `η_s ρ_0^(−α_η)`.
    pub initial_eta: Option<f64>,
    /// Final `ω*`; default: the stationarity tolerance of the solve.
    pub final_omega: Option<f64>,
    /// Final `η*`; default: the primal tolerance of the solve.
    pub final_eta: Option<f64>,
}

impl Default for Schedule {
    fn default() -> Self {
        Self::robust()
    }
}

impl Schedule {
    /// The default schedule. It differs from the thesis's in three ways, for
    /// the reasons given:
    ///
    /// * the penalty grows by 10, not 100, per failed feasibility test: the
    ///   thesis's factor makes the inner problems ill-conditioned after two
    ///   failures, and L-BFGS then stalls short of 1e-6 stationarity;
    /// * the tolerances follow LANCELOT's exponents (α_ω = β_ω = 1,
    ///   α_η = 0.1, β_η = 0.9): the feasibility tolerance starts loose and
    ///   tightens fast once multipliers are accurate;
    /// * the final tolerances are the solve's own (1e-6 by default), not
    ///   the thesis's 1e-5;
    /// * the initial penalty is 30: with rows scaled to be dimensionless,
    ///   10 lets the first subproblem trade the task away (a terminal
    ///   violation of 0.25 on serial3r-line) and 100 or more conditions the
    ///   subproblems badly from the start. 30 was chosen by a sweep over
    ///   10, 30, 100, 300 on the bundled problems (with the Jacobi-scaled
    ///   L-BFGS inner solve, the default then), the only value of the four
    ///   with which all of them converge. Swept again with the Hessian
    ///   preconditioner (2026-12-24, `bench problems/ --instances 3
    ///   --set solver.ald.schedule.initial_penalty=…`, one run of each of
    ///   the 36 starts): all converge at 10, 30, 100, 300 and 1000, in
    ///   19 041, 15 247, 15 579, 23 442 and 32 867 inner iterations (the
    ///   twelve problems' medians summed); 30 stays. The penalty factor
    ///   gave 15 173, 15 247 and 15 783 at 5, 10 and 20 (fewer on some
    ///   problems, more on others: serial3r-via 3 362, 3 713, 4 172,
    ///   serial3r-heavy 3 966, 3 171, 2 996); 10 stays.
    pub fn robust() -> Self {
        Self {
            initial_penalty: 30.0,
            penalty_factor: 10.0,
            omega_s: 1.0,
            eta_s: 1.0,
            alpha_omega: 1.0,
            alpha_eta: 0.1,
            beta_omega: 1.0,
            beta_eta: 0.9,
            initial_omega: None,
            initial_eta: None,
            final_omega: None,
            final_eta: None,
        }
    }

    /// The thesis's values (thesis section 4.7.3): `ω_s = η_s = 0.5`, all four exponents
    /// 0.4, `ω_0 = η_0 = 1e-2`, `ω* = η* = 1e-5` and the penalty factor
    /// 0.01 (in the thesis's parametrization by `1/ρ`: `ρ` grows by 100).
    /// The thesis does not give `ρ_0`; 10 is used.
    pub fn thesis() -> Self {
        Self {
            initial_penalty: 10.0,
            penalty_factor: 100.0,
            omega_s: 0.5,
            eta_s: 0.5,
            alpha_omega: 0.4,
            alpha_eta: 0.4,
            beta_omega: 0.4,
            beta_eta: 0.4,
            initial_omega: Some(1e-2),
            initial_eta: Some(1e-2),
            final_omega: Some(1e-5),
            final_eta: Some(1e-5),
        }
    }

    pub fn of(preset: Preset) -> Self {
        match preset {
            Preset::Robust => Self::robust(),
            Preset::Thesis => Self::thesis(),
        }
    }
}

/// `[solver.ald.schedule]`: values of [`Schedule`]'s fields that replace
/// the preset's, one by one; a field left out keeps the preset's value
/// (so `preset = "thesis"` with `initial_penalty = 300` is the thesis's
/// schedule from a penalty of 300). A record writes a field left out as
/// `null`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ScheduleChanges {
    pub initial_penalty: Option<f64>,
    pub penalty_factor: Option<f64>,
    pub omega_s: Option<f64>,
    pub eta_s: Option<f64>,
    pub alpha_omega: Option<f64>,
    pub alpha_eta: Option<f64>,
    pub beta_omega: Option<f64>,
    pub beta_eta: Option<f64>,
    pub initial_omega: Option<f64>,
    pub initial_eta: Option<f64>,
    pub final_omega: Option<f64>,
    pub final_eta: Option<f64>,
}

impl ScheduleChanges {
    /// The fields given, by name, in the table's order.
    pub fn given(&self) -> Vec<(&'static str, f64)> {
        [
            ("initial_penalty", self.initial_penalty),
            ("penalty_factor", self.penalty_factor),
            ("omega_s", self.omega_s),
            ("eta_s", self.eta_s),
            ("alpha_omega", self.alpha_omega),
            ("alpha_eta", self.alpha_eta),
            ("beta_omega", self.beta_omega),
            ("beta_eta", self.beta_eta),
            ("initial_omega", self.initial_omega),
            ("initial_eta", self.initial_eta),
            ("final_omega", self.final_omega),
            ("final_eta", self.final_eta),
        ]
        .into_iter()
        .filter_map(|(name, v)| v.map(|v| (name, v)))
        .collect()
    }

    /// `base` with these values in place of its own.
    pub fn applied_to(&self, base: Schedule) -> Schedule {
        let or = |v: Option<f64>, b: f64| v.unwrap_or(b);
        Schedule {
            initial_penalty: or(self.initial_penalty, base.initial_penalty),
            penalty_factor: or(self.penalty_factor, base.penalty_factor),
            omega_s: or(self.omega_s, base.omega_s),
            eta_s: or(self.eta_s, base.eta_s),
            alpha_omega: or(self.alpha_omega, base.alpha_omega),
            alpha_eta: or(self.alpha_eta, base.alpha_eta),
            beta_omega: or(self.beta_omega, base.beta_omega),
            beta_eta: or(self.beta_eta, base.beta_eta),
            initial_omega: self.initial_omega.or(base.initial_omega),
            initial_eta: self.initial_eta.or(base.initial_eta),
            final_omega: self.final_omega.or(base.final_omega),
            final_eta: self.final_eta.or(base.final_eta),
        }
    }
}

/// Settings of the ALD backend.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AldSettings {
    pub variant: Variant,
    /// The schedule preset.
    pub preset: Preset,
    /// Values that replace the preset's schedule field by field (a field
    /// it omits keeps the preset's value). Boxed: twelve optional values
    /// that are seldom given.
    pub schedule: Option<Box<ScheduleChanges>>,
    /// The inner solver's direction.
    pub inner: InnerDirection,
    /// The inequalities a Newton direction's model holds active.
    pub newton_inequalities: NewtonInequalities,
    /// The most Newton steps in a row that reuse the Lagrangian's
    /// curvature `∇²L` of an earlier step (0: none, the default). A step
    /// reuses it only where the step before was a Newton step the line
    /// search cut below a quarter of the direction (the point moved
    /// little; `newton::CURVATURE_REUSE_STEP`), within one
    /// subproblem at one penalty; the penalty's terms `ρJᵀJ`, the active
    /// set and the gradient are always the point's. Not the default: over
    /// the twelve bundled problems in multiple shooting, 3 evaluated 9 821
    /// Hessians against 13 375, but took 13 635 inner iterations against
    /// 13 212 (serial3r-energy-only 2 210 against 1 558, at the same
    /// number of Hessians), two optima moved (serial3r-line 1.320973
    /// against 1.320813), and the wall time was 11.5 s against 15.5 s in
    /// one pair of runs and 16.3 s against 16.4 s in another. On the
    /// scaling study's uniform grids it gains most (one run each:
    /// serial3r-line-uniform N = 300 18.4 s against 24–30 s,
    /// pkm-line-uniform N = 1000 4.5 s against 7.8 s); without the limit of
    /// three in a row, the latter took 44 s (docs/speed-history.md).
    pub newton_curvature_reuse: usize,
    /// Whether a full Newton step that fails Armijo's test is tried once
    /// more with its second-order correction before the search cuts it:
    /// the step `x ≈ −J⁺r` that takes the constraints' curvature `r` along
    /// the step into account, solved with the step's own factorization
    /// (`Newton::second_order_correction`), the corrected point held to
    /// the full step's first-order decrease. Not the default: over the
    /// twelve bundled problems in multiple shooting it took 10 797 inner
    /// iterations against 13 212, but more on serial3r-energy-only (1 970
    /// against 1 558) and serial3r-line-uniform (186 against 174). With
    /// `newton_inequalities = "predicted"` the twelve took 9 453 (more on
    /// pkm-line-n20: 758 against 674), and pkm-line-uniform at N = 1000
    /// 136 against 501 (docs/speed-history.md).
    pub newton_second_order_correction: bool,
    /// Which rows a raise of the penalty raises ([`PenaltyRows`]).
    pub penalty_rows: PenaltyRows,
    /// L-BFGS memory `m`.
    pub lbfgs_memory: usize,
    /// Iterations between two assemblies of the preconditioner
    /// ([`InnerDirection::Preconditioned`]). 30: over nine nearby starts of
    /// each bundled problem (`bench --instances 9`, at 45744b8), 15 took
    /// fewer inner iterations (the twelve means sum to 12 835 against
    /// 15 346) but longer, each refresh costing a Hessian and a
    /// factorization, and 60 took more iterations (18 796). In two rounds
    /// of the three run back to back in opposite orders, 30 was the fastest
    /// in both, narrowly in the first: the twelve median wall times sum to
    /// 2.29 and 2.94 s, against 2.31 and 3.29 s (15) and 2.69 and 2.99 s
    /// (60).
    pub preconditioner_refresh: usize,
    /// Outer iterations (multiplier or penalty updates) at most.
    pub max_outer_iterations: usize,
    /// Inner (L-BFGS) iterations per outer iteration at most.
    pub max_inner_iterations: usize,
    /// Inner iterations in all at most.
    pub max_total_inner_iterations: usize,
    /// Sufficient-decrease constant of the Armijo line search.
    pub armijo: f64,
    /// Backtracking steps of one line search at most (each to 0.1–0.5 of
    /// the last step by quadratic interpolation along an L-BFGS direction,
    /// to half of it along a Newton direction).
    pub max_backtracks: usize,
    /// The penalty at which an infeasible solve gives up.
    pub max_penalty: f64,
    /// Gauss–Newton restoration steps per trial point (projected variant).
    pub max_restoration_steps: usize,
    /// Polish with Newton steps on the active set's KKT system (when the
    /// problem provides a Hessian) once the primal infeasibility is below
    /// `polish_threshold`. A polish that fails but ends nearer a KKT point
    /// than the outer iterate (a lower overall KKT error) gives the point
    /// that a stop at the next limit check returns (wall time, outer or
    /// total inner iterations, or a stalled penalty).
    pub polish: bool,
    pub polish_threshold: f64,
    /// Newton steps per polish attempt at most.
    pub polish_steps: usize,
    /// After a polish that fails but ends with a KKT error below
    /// [`RESTART_GAIN`](super::RESTART_GAIN) times the outer iterate's, the
    /// next subproblem starts from the polished point and its multipliers
    /// (plain variant). On serial3r-line-uniform's nine instances: 242
    /// inner iterations on average instead of 400.
    pub polish_restart: bool,
}

impl Default for AldSettings {
    fn default() -> Self {
        Self {
            variant: Variant::Plain,
            preset: Preset::Robust,
            schedule: None,
            inner: InnerDirection::Auto,
            newton_inequalities: NewtonInequalities::AtPoint,
            newton_curvature_reuse: 0,
            newton_second_order_correction: false,
            penalty_rows: PenaltyRows::All,
            lbfgs_memory: 10,
            preconditioner_refresh: 30,
            max_outer_iterations: 60,
            max_inner_iterations: 5_000,
            max_total_inner_iterations: 50_000,
            armijo: 1e-4,
            max_backtracks: 40,
            max_penalty: 1e12,
            max_restoration_steps: 8,
            polish: true,
            polish_threshold: 1e-2,
            polish_steps: 10,
            polish_restart: true,
        }
    }
}

impl AldSettings {
    /// The inner direction that runs on `nlp`: `auto` resolved
    /// ([`InnerDirection::resolve`]), except that the projected variant has
    /// no Newton directions (they would need the KKT system of the tangent
    /// space): where Newton's would be taken (asked for, or `auto` on a
    /// sparse Hessian: multiple shooting) it takes the Hessian
    /// preconditioner.
    pub fn inner_direction(&self, nlp: &dyn crate::nlp::Nlp) -> InnerDirection {
        let direction = self.inner.resolve(nlp);
        let projected =
            self.variant == Variant::Projected && nlp.projected_equalities().iter().any(|&p| p);
        if projected && direction == InnerDirection::Newton {
            InnerDirection::Preconditioned
        } else {
            direction
        }
    }

    /// The schedule in force: the preset's, with the `schedule` table's
    /// values in place of its own.
    pub fn schedule(&self) -> Schedule {
        let preset = Schedule::of(self.preset);
        self.schedule
            .as_deref()
            .map_or(preset, |c| c.applied_to(preset))
    }

    /// Checks every setting; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let s = self.schedule();
        let positive = [
            ("schedule.initial_penalty", s.initial_penalty),
            ("schedule.omega_s", s.omega_s),
            ("schedule.eta_s", s.eta_s),
            ("armijo", self.armijo),
            ("max_penalty", self.max_penalty),
            ("polish_threshold", self.polish_threshold),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if !(s.penalty_factor.is_finite() && s.penalty_factor > 1.0) {
            return Err(format!(
                "schedule.penalty_factor must be > 1, got {}",
                s.penalty_factor
            ));
        }
        for (name, v) in [
            ("schedule.alpha_omega", s.alpha_omega),
            ("schedule.alpha_eta", s.alpha_eta),
            ("schedule.beta_omega", s.beta_omega),
            ("schedule.beta_eta", s.beta_eta),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} must be finite and ≥ 0, got {v}"));
            }
        }
        for (name, v) in [
            ("schedule.initial_omega", s.initial_omega),
            ("schedule.initial_eta", s.initial_eta),
            ("schedule.final_omega", s.final_omega),
            ("schedule.final_eta", s.final_eta),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} must be finite and > 0, got {v}"));
                }
            }
        }
        if !(self.armijo < 0.5) {
            return Err(format!("armijo must be below 0.5, got {}", self.armijo));
        }
        for (name, v) in [
            ("lbfgs_memory", self.lbfgs_memory),
            ("preconditioner_refresh", self.preconditioner_refresh),
            ("max_outer_iterations", self.max_outer_iterations),
            ("max_inner_iterations", self.max_inner_iterations),
            (
                "max_total_inner_iterations",
                self.max_total_inner_iterations,
            ),
            ("max_backtracks", self.max_backtracks),
        ] {
            if v == 0 {
                return Err(format!("{name} must be at least 1"));
            }
        }
        // Sizes that allocate: a memory of m pairs holds 2m vectors of the
        // problem's size; a restoration step is a Gauss–Newton solve.
        for (name, v, most) in [
            ("lbfgs_memory", self.lbfgs_memory, MAX_LBFGS_MEMORY),
            ("max_backtracks", self.max_backtracks, 1000),
            ("max_restoration_steps", self.max_restoration_steps, 1000),
        ] {
            if v > most {
                return Err(format!("{name} must be at most {most}, got {v}"));
            }
        }
        Ok(())
    }
}

/// The largest L-BFGS memory a setting may ask for (pairs): well past any
/// that helps (the thesis's 5–20), and small enough that its vectors fit.
pub const MAX_LBFGS_MEMORY: usize = 1000;

#[cfg(test)]
mod tests {
    use super::*;

    /// The bundled and scaling problems' Hessian structures (variables,
    /// lower-triangle nonzeros): every multiple-shooting one is sparse,
    /// N = 10 included; single shooting is dense from 32 variables on.
    #[test]
    fn multiple_shooting_hessians_are_sparse_at_every_size_and_single_shooting_ones_are_not() {
        // Multiple shooting: pkm-line-n10, serial3r-line-uniform at N = 10,
        // the 7R arm at N = 30, pkm-line-uniform at N = 1000.
        for (n, nnz) in [(68, 258), (88, 496), (617, 7344), (5999, 26979)] {
            assert!(hessian_is_sparse(n, nnz), "n = {n}, nnz = {nnz}");
        }
        // Single shooting: pkm-line, serial3r-line, pkm-line-uniform at
        // N = 1000 (a full lower triangle each).
        for n in [90, 120, 2001] {
            assert!(!hessian_is_sparse(n, n * (n + 1) / 2), "n = {n}");
        }
        assert!(hessian_is_sparse(31, 31 * 32 / 2));
        assert!(!hessian_is_sparse(32, 32 * 33 / 2));
    }

    #[test]
    fn a_schedule_table_changes_the_preset_field_by_field() {
        let with = |preset, changes: Option<ScheduleChanges>| AldSettings {
            preset,
            schedule: changes.map(Box::new),
            ..AldSettings::default()
        };
        let thesis = Schedule::thesis();
        assert_eq!(with(Preset::Thesis, None).schedule(), thesis);
        let changes = ScheduleChanges {
            initial_penalty: Some(300.0),
            final_eta: Some(1e-7),
            ..ScheduleChanges::default()
        };
        let s = with(Preset::Thesis, Some(changes)).schedule();
        assert_eq!((s.initial_penalty, s.final_eta), (300.0, Some(1e-7)));
        assert_eq!(
            changes.given(),
            [("initial_penalty", 300.0), ("final_eta", 1e-7)]
        );
        // Every other field is the thesis's, not the robust default's.
        let rest = Schedule {
            initial_penalty: thesis.initial_penalty,
            final_eta: thesis.final_eta,
            ..s
        };
        assert_eq!(rest, thesis);
        // With the robust preset the base is the robust schedule.
        let r = with(Preset::Robust, Some(changes)).schedule();
        let rest = Schedule {
            initial_penalty: 30.0,
            final_eta: None,
            ..r
        };
        assert_eq!(rest, Schedule::robust());
    }
}
