//! The multiple-shooting transcription (docs/formulation.md §2.1): the states
//! `x_1..x_N` are variables beside the controls, and the exact
//! double-integrator step is imposed by the defect rows
//!
//! ```text
//!     (x_{k+1,i} − F_i(x_k, v_k, h_k)) / s_i = 0,   s_i = 1 (q), the rate scale (q̇)  (§2.4)
//! ```
//!
//! Every other row is the single-shooting row — a function of one step's
//! local input `z_k = (x_k, v_k, h_k)` — now evaluated on the state
//! variables; the terminal rows stay rows and play the defects' part for
//! the fixed components of `x_N` (see [`MsLayout`]). At a point where the
//! defects vanish both transcriptions take the same values.
//!
//! Every row depends on one step's `3n + 1` local inputs (a defect also on
//! one component of `x_{k+1}`), so the Jacobians have O(N) nonzeros, and
//! the Lagrangian Hessian is block diagonal: the sum over steps of the
//! local Hessians `∇²_z(ω_kᵀ y_k)` (`StepModel::weighted_hessian`), with O(N) nonzeros.

use std::cell::{RefCell, RefMut};

use trajbench_solvers::error::{check_finite, check_len};
use trajbench_solvers::{EvalError, JacobianStructure, Nlp, NlpDims, Quantity, SparsityPattern};

mod hessian;
mod layout;

pub use layout::MsLayout;

use super::rows::{self, Family, Row, Rows, Source};
use super::step::{self, JacobianScratch, Outputs, StepModel};
use super::{
    control_bounds, control_columns, shared, BoundRole, SharedMultipliers, Transcription,
    TranscriptionError, MAX_JACOBIAN_NNZ,
};
use crate::ocp::guess::{initial_controls, Controls};
use crate::ocp::{Problem, TranscriptionKind};
use trajbench_solvers::Multipliers;

/// Buffers of the evaluations (reused at every call).
struct Workspace {
    point: Vec<f64>,
    have_values: bool,
    have_derivatives: bool,
    /// Local outputs `y_k`, `N × m`.
    y: Vec<f64>,
    /// Local derivatives `∂y_k/∂z_k`, `N × m × (3n+1)`.
    dy: Vec<f64>,
    z: Vec<f64>,
    jd: JacobianScratch,
    omega: Vec<f64>,
    gz: Vec<f64>,
    /// The steps' end states of [`Nlp::equality_constraints`], `N × 2n`
    /// (the cache above stays as it is).
    x_eq: Vec<f64>,
}

/// A problem transcribed by multiple shooting.
pub struct MultipleShooting {
    problem: Problem,
    layout: MsLayout,
    outputs: Outputs,
    rows: Rows,
    lo: Vec<f64>,
    hi: Vec<f64>,
    bound_roles: Vec<BoundRole>,
    /// The control columns in the shared order ([`control_columns`]).
    control_cols: Vec<usize>,
    structure: JacobianStructure,
    eq_offsets: Vec<usize>,
    ineq_offsets: Vec<usize>,
    /// Per step, its variable local inputs: `(input i, column)`.
    z_cols: Vec<Vec<(usize, usize)>>,
    /// Per step, the rows fed by its outputs: `(output, is_eq, row)`.
    step_rows: Vec<Vec<(usize, bool, usize)>>,
    zeros_eq: Vec<f64>,
    zeros_ineq: Vec<f64>,
    ws: RefCell<Workspace>,
    hessian: hessian::HessianPlan,
    hws: RefCell<Option<hessian::HessianWorkspace>>,
}

/// The defect rows: one per variable component of each `x_{k+1}`.
fn defect_rows(problem: &Problem, layout: &MsLayout) -> Vec<Row> {
    let n = layout.n;
    let o = Outputs { n };
    let mut out = Vec::new();
    for k in 0..layout.steps {
        for i in 0..2 * n {
            if layout.x_col(k + 1, i).is_some() {
                let (output, scale) = if i < n {
                    (o.q_next(i), 1.0)
                } else {
                    (o.qd_next(i - n), rows::velocity_scale(problem, i - n))
                };
                // The row is (x − y)/s: on y its slope is −1/s (sign −1),
                // on x it is +1/s (see `MultipleShooting::defect_value`).
                out.push(Row {
                    family: Family::Defect,
                    source: Source::Local { step: k, output },
                    sign: -1.0,
                    offset: 0.0,
                    scale,
                    sample: k + 1,
                    component: i,
                });
            }
        }
    }
    out
}

impl MultipleShooting {
    pub fn new(problem: &Problem) -> Result<Self, TranscriptionError> {
        let layout = MsLayout::of(problem);
        let (n, steps) = (layout.n, layout.steps);
        let outputs = Outputs { n };
        let ni = outputs.n_inputs();
        let mut rows = rows::build(problem);
        rows.eq.extend(defect_rows(problem, &layout));
        let nv = layout.n_vars();

        let z_cols: Vec<Vec<(usize, usize)>> = (0..steps)
            .map(|k| {
                (0..ni)
                    .filter_map(|i| layout.z_col(k, i).map(|c| (i, c)))
                    .collect()
            })
            .collect();
        let total_time_cols = |p: &mut SparsityPattern, r: usize| match layout.grid {
            crate::ocp::TimeGrid::Uniform => p.push(r, layout.h_col(0)),
            crate::ocp::TimeGrid::Variable => (0..steps).for_each(|k| p.push(r, layout.h_col(k))),
        };
        let nnz: usize = rows
            .eq
            .iter()
            .chain(&rows.ineq)
            .map(|r| match r.source {
                Source::Local { step, .. } => z_cols[step].len() + 1,
                Source::TotalTime => steps,
            })
            .sum();
        if nnz > MAX_JACOBIAN_NNZ {
            return Err(TranscriptionError::TooLarge {
                nnz,
                limit: MAX_JACOBIAN_NNZ,
            });
        }
        let pattern = |list: &[Row], offsets: &mut Vec<usize>| {
            let mut p = SparsityPattern::new(list.len(), nv);
            for (r, row) in list.iter().enumerate() {
                offsets.push(p.nnz());
                match row.source {
                    Source::Local { step, .. } => {
                        for &(_, c) in &z_cols[step] {
                            p.push(r, c);
                        }
                        if row.family == Family::Defect {
                            p.push(r, Self::defect_col(&layout, row));
                        }
                    }
                    Source::TotalTime => total_time_cols(&mut p, r),
                }
            }
            p
        };
        let (mut eq_offsets, mut ineq_offsets) = (Vec::new(), Vec::new());
        let structure = JacobianStructure {
            eq: pattern(&rows.eq, &mut eq_offsets),
            ineq: pattern(&rows.ineq, &mut ineq_offsets),
        };
        let step_rows = shared::step_rows(&rows, steps);

        let mut lo = vec![f64::NEG_INFINITY; nv];
        let mut hi = vec![f64::INFINITY; nv];
        let bound_roles = control_bounds(
            problem,
            |k, j| layout.v_col(k, j),
            |k| layout.h_col(k),
            &mut lo,
            &mut hi,
        );
        let hessian = hessian::HessianPlan::new(nv, &z_cols);

        let m = outputs.len();
        let ws = Workspace {
            point: vec![f64::NAN; nv],
            have_values: false,
            have_derivatives: false,
            y: vec![0.0; steps * m],
            dy: vec![0.0; steps * m * ni],
            z: vec![0.0; ni],
            jd: JacobianScratch::new(ni, m),
            omega: vec![0.0; m],
            gz: vec![0.0; ni],
            x_eq: vec![0.0; steps * 2 * n],
        };
        Ok(Self {
            problem: problem.clone(),
            layout,
            outputs,
            zeros_eq: vec![0.0; rows.eq.len()],
            zeros_ineq: vec![0.0; rows.ineq.len()],
            rows,
            lo,
            hi,
            bound_roles,
            control_cols: control_columns(problem, |k, j| layout.v_col(k, j), |k| layout.h_col(k)),
            structure,
            eq_offsets,
            ineq_offsets,
            z_cols,
            step_rows,
            ws: RefCell::new(ws),
            hessian,
            hws: RefCell::new(None),
        })
    }

    pub fn layout(&self) -> MsLayout {
        self.layout
    }

    /// The column of the state component a defect row constrains.
    fn defect_col(layout: &MsLayout, row: &Row) -> usize {
        // Defect rows are only built for variable components.
        layout
            .x_col(row.sample, row.component)
            .unwrap_or(usize::MAX)
    }

    /// A defect row's value `(x − y)/s`.
    fn defect_value(&self, row: &Row, y: f64, w: &[f64]) -> f64 {
        row.value(y) - row.slope() * w[Self::defect_col(&self.layout, row)]
    }

    fn model(&self) -> StepModel<'_> {
        StepModel {
            robot: &self.problem.robot,
            cost: &self.problem.cost,
            quadrature: self.problem.grid.quadrature,
        }
    }

    /// The local input `z_k` at `w` (fixed state components from the task).
    fn fill_z(&self, z: &mut [f64], w: &[f64], k: usize) {
        let n = self.layout.n;
        for (i, zi) in z.iter_mut().enumerate() {
            *zi = match self.layout.z_col(k, i) {
                Some(c) => w[c],
                // Only x_0 is fixed among the inputs: (q_S, 0).
                None if i < n => self.problem.task.start[i],
                None => 0.0,
            };
        }
    }

    fn values(&self, w: &[f64]) -> Result<RefMut<'_, Workspace>, EvalError> {
        check_len(Quantity::Variables, self.layout.n_vars(), w.len())?;
        check_finite(Quantity::Variables, w)?;
        let mut guard = self.ws.borrow_mut();
        if guard.have_values && guard.point == w {
            return Ok(guard);
        }
        let ws = &mut *guard;
        ws.point.copy_from_slice(w);
        ws.have_values = false;
        ws.have_derivatives = false;
        let (n, m) = (self.layout.n, self.outputs.len());
        let model = self.model();
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, w, k);
            let yk = &mut ws.y[k * m..(k + 1) * m];
            model.eval(&ws.z, yk);
            if let Some(o) = yk.iter().position(|v| !v.is_finite()) {
                return Err(EvalError::Model(format!(
                    "the {} of step {k} is not finite: the state left the model's domain (q_{k} = {:?})",
                    self.outputs.name(o),
                    &ws.z[..n]
                )));
            }
        }
        ws.have_values = true;
        Ok(guard)
    }

    fn derivatives(&self, w: &[f64]) -> Result<RefMut<'_, Workspace>, EvalError> {
        let mut guard = self.values(w)?;
        if guard.have_derivatives {
            return Ok(guard);
        }
        let ws = &mut *guard;
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let model = self.model();
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, w, k);
            let dyk = &mut ws.dy[k * m * ni..(k + 1) * m * ni];
            model.jacobian(&ws.z, &mut ws.jd, dyk);
        }
        check_finite(Quantity::Jacobian, &ws.dy)?;
        ws.have_derivatives = true;
        Ok(guard)
    }

    /// The weights of step k's local outputs in `σf + λᵀc + μᵀg`.
    fn step_weights(&self, k: usize, sigma: f64, lambda: &[f64], mu: &[f64], omega: &mut [f64]) {
        shared::row_weights(&self.rows, &self.step_rows[k], sigma, lambda, mu, omega);
    }

    fn total_time(&self, w: &[f64]) -> f64 {
        (0..self.layout.steps)
            .map(|k| w[self.layout.h_col(k)])
            .sum()
    }

    /// The states `x_0..x_N` the rollout of `controls` flies.
    fn rollout(&self, controls: &Controls) -> Vec<f64> {
        let (n, m) = (self.layout.n, self.outputs.len());
        let model = self.model();
        let mut x = vec![0.0; (self.layout.steps + 1) * 2 * n];
        x[..n].copy_from_slice(&self.problem.task.start);
        let mut z = vec![0.0; self.outputs.n_inputs()];
        let mut y = vec![0.0; m];
        for k in 0..self.layout.steps {
            z[..2 * n].copy_from_slice(&x[k * 2 * n..(k + 1) * 2 * n]);
            z[2 * n..3 * n].copy_from_slice(&controls.v[k * n..(k + 1) * n]);
            z[3 * n] = controls.h[k];
            model.eval(&z, &mut y);
            x[(k + 1) * 2 * n..(k + 2) * 2 * n].copy_from_slice(&y[1 + 2 * n..1 + 4 * n]);
        }
        x
    }
}

impl Nlp for MultipleShooting {
    fn dims(&self) -> NlpDims {
        NlpDims {
            n_vars: self.layout.n_vars(),
            n_eq: self.rows.eq.len(),
            n_ineq: self.rows.ineq.len(),
        }
    }

    fn lower_bounds(&self) -> &[f64] {
        &self.lo
    }

    fn upper_bounds(&self) -> &[f64] {
        &self.hi
    }

    /// The end and via conditions; the defects (the dynamics) stay in the
    /// projected variant's augmented Lagrangian, as in single shooting,
    /// where the rollout satisfies them.
    fn projected_equalities(&self) -> Vec<bool> {
        self.rows
            .eq
            .iter()
            .map(|r| r.family != Family::Defect)
            .collect()
    }

    /// The initial guess's controls and the states of their rollout
    /// (docs/formulation.md §3).
    fn initial_point(&self) -> Vec<f64> {
        let controls = initial_controls(&self.problem);
        let states = self.rollout(&controls);
        self.layout.to_w(&controls, &states)
    }

    fn objective(&self, w: &[f64]) -> Result<f64, EvalError> {
        let ws = self.values(w)?;
        shared::objective(&ws.y, self.outputs.len(), self.layout.steps)
    }

    fn gradient(&self, w: &[f64], grad: &mut [f64]) -> Result<(), EvalError> {
        self.lagrangian_gradient(w, 1.0, &self.zeros_eq, &self.zeros_ineq, grad)
    }

    fn constraints(&self, w: &[f64], c: &mut [f64], g: &mut [f64]) -> Result<(), EvalError> {
        let ws = self.values(w)?;
        let m = self.outputs.len();
        let total = self.total_time(w);
        shared::constraints(&self.rows, c, g, |row| match row.source {
            Source::Local { step, output } => {
                let y = ws.y[step * m + output];
                if row.family == Family::Defect {
                    self.defect_value(row, y, w)
                } else {
                    row.value(y)
                }
            }
            Source::TotalTime => row.value(total),
        })
    }

    /// From the steps' double-integrator end states alone where every
    /// equality reads an end state's `q`, `q̇` or tip position (the defects,
    /// the end and via conditions of the bundled problems all do), with
    /// the step function's own arithmetic, so the values are those of
    /// [`Nlp::constraints`] bit for bit; otherwise, or where the cache holds
    /// `w`, as [`Nlp::constraints`].
    fn equality_constraints(
        &self,
        w: &[f64],
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError> {
        let o = self.outputs;
        let cached = {
            let ws = self.ws.borrow();
            ws.have_values && ws.point == w
        };
        if cached || !shared::equalities_from_end_states(&self.rows, o) {
            return self.constraints(w, c, g);
        }
        check_len(Quantity::Variables, self.layout.n_vars(), w.len())?;
        check_finite(Quantity::Variables, w)?;
        let mut guard = self.ws.borrow_mut();
        let ws = &mut *guard;
        let nx = 2 * self.layout.n;
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, w, k);
            step::double_integrator(&ws.z, &mut ws.x_eq[k * nx..(k + 1) * nx]);
        }
        let x = &ws.x_eq;
        shared::equalities_at_end_states(
            &self.rows,
            o,
            &self.problem.robot,
            c,
            |step| &x[step * nx..(step + 1) * nx],
            |row, y| {
                if row.family == Family::Defect {
                    self.defect_value(row, y, w)
                } else {
                    row.value(y)
                }
            },
        )
    }

    fn jacobian_structure(&self) -> JacobianStructure {
        self.structure.clone()
    }

    fn jacobian_values(&self, w: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        check_len(Quantity::Jacobian, self.structure.eq.nnz(), jc.len())?;
        check_len(Quantity::Jacobian, self.structure.ineq.nnz(), jg.len())?;
        let ws = self.derivatives(w)?;
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let steps = self.layout.steps;
        for (list, offsets, vals) in [
            (&self.rows.eq, &self.eq_offsets, &mut *jc),
            (&self.rows.ineq, &self.ineq_offsets, &mut *jg),
        ] {
            for (row, &off) in list.iter().zip(offsets.iter()) {
                let slope = row.slope();
                match row.source {
                    Source::Local { step, output } => {
                        let d = &ws.dy[(step * m + output) * ni..(step * m + output + 1) * ni];
                        let cols = &self.z_cols[step];
                        for (t, &(i, _)) in cols.iter().enumerate() {
                            vals[off + t] = slope * d[i];
                        }
                        if row.family == Family::Defect {
                            vals[off + cols.len()] = -slope;
                        }
                    }
                    Source::TotalTime => match self.layout.grid {
                        crate::ocp::TimeGrid::Uniform => vals[off] = slope * steps as f64,
                        crate::ocp::TimeGrid::Variable => vals[off..off + steps].fill(slope),
                    },
                }
            }
        }
        check_finite(Quantity::Jacobian, jc)?;
        check_finite(Quantity::Jacobian, jg)
    }

    fn lagrangian_gradient(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        out: &mut [f64],
    ) -> Result<(), EvalError> {
        check_len(Quantity::Multipliers, self.rows.eq.len(), lambda.len())?;
        check_len(Quantity::Multipliers, self.rows.ineq.len(), mu.len())?;
        check_len(Quantity::Gradient, self.layout.n_vars(), out.len())?;
        let mut guard = self.derivatives(w)?;
        let ws = &mut *guard;
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        out.fill(0.0);
        for k in 0..self.layout.steps {
            self.step_weights(k, sigma, lambda, mu, &mut ws.omega);
            let dyk = &ws.dy[k * m * ni..(k + 1) * m * ni];
            shared::local_gradient(&ws.omega, dyk, &mut ws.gz);
            for &(i, c) in &self.z_cols[k] {
                out[c] += ws.gz[i];
            }
        }
        for (row, &l) in self.rows.eq.iter().zip(lambda) {
            if row.family == Family::Defect {
                out[Self::defect_col(&self.layout, row)] -= l * row.slope();
            }
        }
        for (row, &u) in self.rows.ineq.iter().zip(mu) {
            if row.source == Source::TotalTime {
                for k in 0..self.layout.steps {
                    out[self.layout.h_col(k)] += u * row.slope();
                }
            }
        }
        check_finite(Quantity::Gradient, out)
    }

    fn hessian(&self) -> Option<&dyn trajbench_solvers::LagrangianHessian> {
        Some(self)
    }
}

impl Transcription for MultipleShooting {
    fn kind(&self) -> TranscriptionKind {
        TranscriptionKind::MultipleShooting
    }
    fn problem(&self) -> &Problem {
        &self.problem
    }
    fn rows(&self) -> &Rows {
        &self.rows
    }
    fn controls(&self, w: &[f64]) -> Controls {
        self.layout.controls(w)
    }
    /// The state variables; a fixed component of `x_N` is the value the
    /// last step reaches (so that a terminal violation shows), `x_0` the start.
    fn samples(&self, w: &[f64]) -> Result<(Vec<f64>, Vec<f64>), EvalError> {
        let ws = self.values(w)?;
        let (n, m, steps) = (self.layout.n, self.outputs.len(), self.layout.steps);
        let mut x = vec![0.0; (steps + 1) * 2 * n];
        x[..n].copy_from_slice(&self.problem.task.start);
        for k in 1..=steps {
            for i in 0..2 * n {
                x[k * 2 * n + i] = match self.layout.x_col(k, i) {
                    Some(c) => w[c],
                    None => ws.y[(k - 1) * m + 1 + 2 * n + i],
                };
            }
        }
        Ok((x, ws.y.clone()))
    }
    fn point(&self, controls: &Controls, states: &[f64]) -> Vec<f64> {
        self.layout.to_w(controls, states)
    }
    fn bound_roles(&self) -> Vec<BoundRole> {
        self.bound_roles.clone()
    }
    fn shared_multipliers(
        &self,
        _w: &[f64],
        m: &Multipliers,
    ) -> Result<SharedMultipliers, EvalError> {
        let nx = 2 * self.layout.n;
        let mut adjoints = vec![0.0; self.layout.steps * nx];
        let mut lambda = Vec::new();
        for (row, &l) in self.rows.eq.iter().zip(&m.lambda) {
            if row.family == Family::Defect {
                adjoints[(row.sample - 1) * nx + row.component] = -l / row.scale;
            } else {
                lambda.push(l);
            }
        }
        let (z_lo, z_hi) = SharedMultipliers::gather(&self.control_cols, m);
        Ok(SharedMultipliers {
            lambda,
            mu: m.mu.clone(),
            z_lo,
            z_hi,
            adjoints,
        })
    }
    fn multipliers_from(&self, shared: &SharedMultipliers) -> Multipliers {
        let nx = 2 * self.layout.n;
        let defects = self
            .rows
            .eq
            .iter()
            .filter(|r| r.family == Family::Defect)
            .map(|r| -r.scale * shared.adjoints[(r.sample - 1) * nx + r.component])
            .collect();
        shared.scatter(&self.control_cols, self.layout.n_vars(), defects)
    }
}
