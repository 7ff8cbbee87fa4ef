//! The single-shooting transcription (docs/formulation.md §2.1): the decision
//! variables are the controls `(v_k, h_k)`; the states come from the exact
//! rollout of the double integrator from the fixed start.
//!
//! Derivatives are exact. Each step's local outputs are differentiated with
//! respect to `z_k = (q_k, q̇_k, v_k, h_k)` by forward-mode dual numbers, 8
//! directions at a time. Then
//!
//! * gradients (`∇f`, and `σ∇f + J_cᵀλ + J_gᵀμ`) by the adjoint recursion
//!   `a_k = ω_kᵀ ∂y_k/∂x_k + a_{k+1}ᵀ ∂x_{k+1}/∂x_k`, O(N) per evaluation;
//! * Jacobians by the forward sensitivities `S_{k+1} = ∂x_{k+1}/∂z_k [S_k; E_k]`
//!   (dense lower block-triangular: a row of step k depends on steps 0..k).

use std::cell::{RefCell, RefMut};

use trajbench_solvers::error::{check_finite, check_len};
use trajbench_solvers::{EvalError, JacobianStructure, Nlp, NlpDims, Quantity, SparsityPattern};

mod hessian;

use super::layout::Layout;
use super::rows::{self, Rows, Source};
use super::step::{self, JacobianScratch, Outputs, StepModel};
use super::step_adjoint::AdjointScratch;
use super::{
    control_bounds, control_columns, shared, BoundRole, SharedMultipliers, Transcription,
    TranscriptionError,
};
use crate::ocp::guess::initial_controls;
use crate::ocp::guess::Controls;
use crate::ocp::{Problem, TranscriptionKind};
use trajbench_solvers::Multipliers;

/// The largest Jacobian (structural nonzeros) a transcription may declare:
/// its pattern and values take 24 bytes an entry, and single shooting's
/// dense Hessian and factors come on top (pkm-line-uniform at N = 2700,
/// 130 million entries, peaked at 8.6 GB). 50 million (1.2 GB) leaves
/// single shooting every N of the scaling study (18 million at N = 1000)
/// and refuses, up front, what a 24 GiB machine cannot hold; multiple
/// shooting, O(N) entries, goes far beyond.
pub const MAX_JACOBIAN_NNZ: usize = 50_000_000;

/// Preallocated buffers of the evaluations (reused at every call).
pub(super) struct Workspace {
    /// The point the cached values belong to.
    pub(super) point: Vec<f64>,
    pub(super) have_values: bool,
    pub(super) have_derivatives: bool,
    /// States `x_k = (q_k, q̇_k)`, `(N+1) × 2n`.
    pub(super) x: Vec<f64>,
    /// Local outputs `y_k`, `N × m`.
    pub(super) y: Vec<f64>,
    /// Local derivatives `∂y_k/∂z_k`, `N × m × (3n+1)`, row-major per step.
    pub(super) dy: Vec<f64>,
    pub(super) z: Vec<f64>,
    pub(super) jd: JacobianScratch,
    /// The step adjoint's buffers.
    pub(super) adjoint: AdjointScratch,
    /// Sensitivities `S_k = ∂x_k/∂w`, `2n × n_vars`.
    pub(super) s: Vec<f64>,
    pub(super) s_next: Vec<f64>,
    pub(super) adj: Vec<f64>,
    pub(super) omega: Vec<f64>,
    pub(super) gz: Vec<f64>,
    /// The states of [`Nlp::equality_constraints`]'s own rollout (which
    /// leaves the cache above as it is).
    pub(super) x_eq: Vec<f64>,
}

/// A problem transcribed by single shooting.
pub struct SingleShooting {
    problem: Problem,
    layout: Layout,
    outputs: Outputs,
    rows: Rows,
    lo: Vec<f64>,
    hi: Vec<f64>,
    bound_roles: Vec<BoundRole>,
    /// The control columns in the shared order ([`control_columns`]).
    control_cols: Vec<usize>,
    structure: JacobianStructure,
    /// Start of each row's entries in the Jacobian values.
    eq_offsets: Vec<usize>,
    ineq_offsets: Vec<usize>,
    /// For each step, the rows fed by its outputs: `(output, is_eq, row)`.
    step_rows: Vec<Vec<(usize, bool, usize)>>,
    zeros_eq: Vec<f64>,
    zeros_ineq: Vec<f64>,
    ws: RefCell<Workspace>,
    /// Buffers of the Hessian, allocated on first use.
    hws: RefCell<Option<hessian::HessianWorkspace>>,
}

impl SingleShooting {
    pub fn new(problem: &Problem) -> Result<Self, TranscriptionError> {
        let layout = Layout::of(problem);
        let (n, steps) = (layout.n, layout.steps);
        let outputs = Outputs { n };
        let rows = rows::build(problem);
        let nv = layout.n_vars();

        // Sparsity: a row of step k depends on the columns of steps 0..=k.
        let row_len = |src: &Source| match src {
            Source::Local { step, .. } => {
                layout.prefix_end(step + 1) + usize::from(layout.shared_h().is_some())
            }
            Source::TotalTime => {
                if layout.shared_h().is_some() {
                    1
                } else {
                    steps
                }
            }
        };
        let nnz: usize = rows
            .eq
            .iter()
            .chain(&rows.ineq)
            .map(|r| row_len(&r.source))
            .sum();
        if nnz > MAX_JACOBIAN_NNZ {
            return Err(TranscriptionError::TooLarge {
                nnz,
                limit: MAX_JACOBIAN_NNZ,
            });
        }
        let pattern = |list: &[rows::Row], offsets: &mut Vec<usize>| {
            let mut p = SparsityPattern::new(list.len(), nv);
            for (r, row) in list.iter().enumerate() {
                offsets.push(p.nnz());
                match row.source {
                    Source::Local { step, .. } => {
                        for c in 0..layout.prefix_end(step + 1) {
                            p.push(r, c);
                        }
                        if let Some(h) = layout.shared_h() {
                            p.push(r, h);
                        }
                    }
                    Source::TotalTime => match layout.shared_h() {
                        Some(h) => p.push(r, h),
                        None => (0..steps).for_each(|k| p.push(r, layout.h_col(k))),
                    },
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

        let (m, ni) = (outputs.len(), outputs.n_inputs());
        let ws = Workspace {
            point: vec![f64::NAN; nv],
            have_values: false,
            have_derivatives: false,
            x: vec![0.0; (steps + 1) * 2 * n],
            x_eq: vec![0.0; (steps + 1) * 2 * n],
            y: vec![0.0; steps * m],
            dy: vec![0.0; steps * m * ni],
            z: vec![0.0; ni],
            jd: JacobianScratch::new(ni, m),
            adjoint: AdjointScratch::new(n),
            s: vec![0.0; 2 * n * nv],
            s_next: vec![0.0; 2 * n * nv],
            adj: vec![0.0; 2 * n],
            omega: vec![0.0; m],
            gz: vec![0.0; ni],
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
            step_rows,
            ws: RefCell::new(ws),
            hws: RefCell::new(None),
        })
    }

    pub fn layout(&self) -> Layout {
        self.layout
    }
    pub(super) fn model(&self) -> StepModel<'_> {
        StepModel {
            robot: &self.problem.robot,
            cost: &self.problem.cost,
            quadrature: self.problem.grid.quadrature,
        }
    }

    /// The states `x_0..x_N` (row-major, `2n` each) and local outputs of the
    /// rollout at `w`.
    pub fn rollout(&self, w: &[f64]) -> Result<(Vec<f64>, Vec<f64>), EvalError> {
        let ws = self.values(w)?;
        Ok((ws.x.clone(), ws.y.clone()))
    }

    pub(super) fn fill_z(&self, z: &mut [f64], x: &[f64], w: &[f64], k: usize) {
        let n = self.layout.n;
        z[..2 * n].copy_from_slice(&x[k * 2 * n..(k + 1) * 2 * n]);
        for j in 0..n {
            z[2 * n + j] = w[self.layout.v_col(k, j)];
        }
        z[3 * n] = w[self.layout.h_col(k)];
    }

    /// Rolls out at `w` unless the cache holds it.
    pub(super) fn values(&self, w: &[f64]) -> Result<RefMut<'_, Workspace>, EvalError> {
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
        ws.x[..n].copy_from_slice(&self.problem.task.start);
        ws.x[n..2 * n].fill(0.0);
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, &ws.x, w, k);
            let yk = &mut ws.y[k * m..(k + 1) * m];
            model.eval(&ws.z, yk);
            if let Some(o) = yk.iter().position(|v| !v.is_finite()) {
                return Err(EvalError::Model(format!(
                    "the {} of step {k} is not finite: the rollout left the model's domain (q_{k} = {:?})",
                    self.outputs.name(o),
                    &ws.x[k * 2 * n..k * 2 * n + n]
                )));
            }
            for i in 0..2 * n {
                ws.x[(k + 1) * 2 * n + i] = yk[1 + 2 * n + i];
            }
        }
        ws.have_values = true;
        Ok(guard)
    }

    /// Values and local derivatives at `w`.
    pub(super) fn derivatives(&self, w: &[f64]) -> Result<RefMut<'_, Workspace>, EvalError> {
        let mut guard = self.values(w)?;
        if guard.have_derivatives {
            return Ok(guard);
        }
        let ws = &mut *guard;
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let model = self.model();
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, &ws.x, w, k);
            let dyk = &mut ws.dy[k * m * ni..(k + 1) * m * ni];
            model.jacobian(&ws.z, &mut ws.jd, dyk);
        }
        check_finite(Quantity::Jacobian, &ws.dy)?;
        ws.have_derivatives = true;
        Ok(guard)
    }

    /// The weights `ω_k` of step k's local outputs in `σ f + λᵀc + μᵀg`,
    /// plus the adjoint `a_{k+1}` on its outputs `x_{k+1}`.
    pub(super) fn step_weights(
        &self,
        k: usize,
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        adj: &[f64],
        omega: &mut [f64],
    ) {
        shared::row_weights(&self.rows, &self.step_rows[k], sigma, lambda, mu, omega);
        let nx = 2 * self.layout.n;
        for i in 0..nx {
            omega[1 + nx + i] += adj[i];
        }
    }

    /// `S_{k+1} = ∂x_{k+1}/∂z_k [S_k; E_k]` from the local derivatives `dyk`
    /// of step k (only the columns of steps `0..=k` are written).
    pub(super) fn advance_sensitivity(&self, k: usize, dyk: &[f64], s: &[f64], next: &mut [f64]) {
        let l = self.layout;
        let (n, nx, nv) = (l.n, 2 * l.n, l.n_vars());
        let ni = self.outputs.n_inputs();
        let pe = l.prefix_end(k);
        let chain = |d: &[f64], c: usize| -> f64 { (0..nx).map(|i| d[i] * s[i * nv + c]).sum() };
        for i in 0..nx {
            let d = &dyk[(1 + nx + i) * ni..(2 + nx + i) * ni];
            let row = &mut next[i * nv..(i + 1) * nv];
            state_chain(&d[..nx], s, nv, &mut row[..pe]);
            for j in 0..n {
                row[l.v_col(k, j)] = d[nx + j];
            }
            row[l.h_col(k)] = match l.shared_h() {
                Some(h) => d[3 * n] + chain(d, h),
                None => d[3 * n],
            };
        }
    }

    /// The gradient `σ∇f + J_cᵀλ + J_gᵀμ` by the adjoint recursion, and,
    /// when asked, the adjoints `a_{k+1}` (into `adjoints[k]`, `2n` each).
    fn backward(
        &self,
        w: &[f64],
        sigma: f64,
        lambda: &[f64],
        mu: &[f64],
        out: &mut [f64],
        mut adjoints: Option<&mut [f64]>,
    ) -> Result<(), EvalError> {
        check_len(Quantity::Multipliers, self.rows.eq.len(), lambda.len())?;
        check_len(Quantity::Multipliers, self.rows.ineq.len(), mu.len())?;
        check_len(Quantity::Gradient, self.layout.n_vars(), out.len())?;
        // Each step's gradient `J_kᵀ ω_k` by the step's adjoint code (a few
        // evaluations of the step; the Jacobians are not needed).
        let model = self.model();
        let mut guard = self.values(w)?;
        let ws = &mut *guard;
        let l = self.layout;
        let (n, nx) = (l.n, 2 * l.n);
        out.fill(0.0);
        ws.adj.fill(0.0);
        for k in (0..l.steps).rev() {
            if let Some(a) = adjoints.as_deref_mut() {
                a[k * nx..(k + 1) * nx].copy_from_slice(&ws.adj);
            }
            self.step_weights(k, sigma, lambda, mu, &ws.adj, &mut ws.omega);
            self.fill_z(&mut ws.z, &ws.x, w, k);
            model.weighted_gradient(&ws.z, &ws.omega, &mut ws.adjoint, &mut ws.gz);
            for j in 0..n {
                out[l.v_col(k, j)] += ws.gz[nx + j];
            }
            out[l.h_col(k)] += ws.gz[3 * n];
            ws.adj.copy_from_slice(&ws.gz[..nx]);
        }
        for (r, row) in self.rows.ineq.iter().enumerate() {
            if row.source == Source::TotalTime {
                for k in 0..l.steps {
                    out[l.h_col(k)] += mu[r] * row.slope();
                }
            }
        }
        check_finite(Quantity::Gradient, out)
    }

    fn total_time(&self, w: &[f64]) -> f64 {
        (0..self.layout.steps)
            .map(|k| w[self.layout.h_col(k)])
            .sum()
    }
}

/// `out_c = Σ_i d_i S_ic` for the columns `c < out.len()`: one output's
/// derivative with respect to the earlier controls through the state, `d`
/// its derivative with respect to the state and `S` the state's
/// sensitivity (row-major, `nv` columns). The sum runs over `i` in order, as
/// `Σ` of an iterator would (the same bits), but a row of `S` at a time:
/// summed a column at a time, with strided reads, the constraint Jacobian
/// took 111 M of the ALD's 821 M instructions on pkm-line (callgrind), and
/// 49 M so.
fn state_chain(d: &[f64], s: &[f64], nv: usize, out: &mut [f64]) {
    let cols = out.len();
    out.iter_mut()
        .zip(&s[..cols])
        .for_each(|(o, &x)| *o = d[0] * x);
    for (i, &di) in d.iter().enumerate().skip(1) {
        out.iter_mut()
            .zip(&s[i * nv..i * nv + cols])
            .for_each(|(o, &x)| *o += di * x);
    }
}

impl Nlp for SingleShooting {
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

    fn initial_point(&self) -> Vec<f64> {
        self.layout.to_w(&initial_controls(&self.problem))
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
            Source::Local { step, output } => row.value(ws.y[step * m + output]),
            Source::TotalTime => row.value(total),
        })
    }

    /// From the rollout alone where every equality reads an end state's
    /// `q`, `q̇` or tip position (the bundled problems' all do), with the
    /// step function's own arithmetic, so the values are those of
    /// [`Nlp::constraints`] bit for bit; the efforts' inverse dynamics,
    /// most of an evaluation, are skipped. Otherwise, or where the cache
    /// holds `w`, as [`Nlp::constraints`].
    fn equality_constraints(
        &self,
        w: &[f64],
        c: &mut [f64],
        g: &mut [f64],
    ) -> Result<(), EvalError> {
        let o = self.outputs;
        let n = self.layout.n;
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
        let nx = 2 * n;
        ws.x_eq[..n].copy_from_slice(&self.problem.task.start);
        ws.x_eq[n..nx].fill(0.0);
        for k in 0..self.layout.steps {
            self.fill_z(&mut ws.z, &ws.x_eq, w, k);
            let next = &mut ws.x_eq[(k + 1) * nx..(k + 2) * nx];
            step::double_integrator(&ws.z, next);
        }
        let x = &ws.x_eq;
        shared::equalities_at_end_states(
            &self.rows,
            o,
            &self.problem.robot,
            c,
            |step| &x[(step + 1) * nx..(step + 2) * nx],
            |row, y| row.value(y),
        )
    }

    fn jacobian_structure(&self) -> JacobianStructure {
        self.structure.clone()
    }

    fn jacobian_values(&self, w: &[f64], jc: &mut [f64], jg: &mut [f64]) -> Result<(), EvalError> {
        check_len(Quantity::Jacobian, self.structure.eq.nnz(), jc.len())?;
        check_len(Quantity::Jacobian, self.structure.ineq.nnz(), jg.len())?;
        let mut guard = self.derivatives(w)?;
        let ws = &mut *guard;
        let l = self.layout;
        let (n, nx, nv) = (l.n, 2 * l.n, l.n_vars());
        let (m, ni) = (self.outputs.len(), self.outputs.n_inputs());
        let shared_h = l.shared_h();
        ws.s.fill(0.0);
        for k in 0..l.steps {
            let pe = l.prefix_end(k);
            let dyk = &ws.dy[k * m * ni..(k + 1) * m * ni];
            let s = &ws.s;
            // ∂y/∂w = ∂y/∂x_k S_k + ∂y/∂(v_k, h_k) E_k, for one local output.
            let chain =
                |d: &[f64], c: usize| -> f64 { (0..nx).map(|i| d[i] * s[i * nv + c]).sum() };
            for &(o, is_eq, r) in &self.step_rows[k] {
                let (row, vals) = if is_eq {
                    (&self.rows.eq[r], &mut jc[self.eq_offsets[r]..])
                } else {
                    (&self.rows.ineq[r], &mut jg[self.ineq_offsets[r]..])
                };
                let slope = row.slope();
                let d = &dyk[o * ni..(o + 1) * ni];
                state_chain(&d[..nx], s, nv, &mut vals[..pe]);
                vals[..pe].iter_mut().for_each(|v| *v *= slope);
                for j in 0..n {
                    vals[pe + j] = slope * d[nx + j];
                }
                vals[pe + n] = slope
                    * match shared_h {
                        Some(h) => d[3 * n] + chain(d, h),
                        None => d[3 * n],
                    };
            }
            self.advance_sensitivity(k, dyk, &ws.s, &mut ws.s_next);
            std::mem::swap(&mut ws.s, &mut ws.s_next);
        }
        for (list, offsets, vals) in [
            (&self.rows.eq, &self.eq_offsets, &mut *jc),
            (&self.rows.ineq, &self.ineq_offsets, &mut *jg),
        ] {
            for (row, &off) in list.iter().zip(offsets.iter()) {
                if row.source == Source::TotalTime {
                    match shared_h {
                        Some(_) => vals[off] = row.slope() * l.steps as f64,
                        None => vals[off..off + l.steps].fill(row.slope()),
                    }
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
        self.backward(w, sigma, lambda, mu, out, None)
    }

    fn hessian(&self) -> Option<&dyn trajbench_solvers::LagrangianHessian> {
        Some(self)
    }
}

impl Transcription for SingleShooting {
    fn kind(&self) -> TranscriptionKind {
        TranscriptionKind::SingleShooting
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
    fn samples(&self, w: &[f64]) -> Result<(Vec<f64>, Vec<f64>), EvalError> {
        self.rollout(w)
    }
    fn point(&self, controls: &Controls, _states: &[f64]) -> Vec<f64> {
        self.layout.to_w(controls)
    }
    fn bound_roles(&self) -> Vec<BoundRole> {
        self.bound_roles.clone()
    }
    fn shared_multipliers(
        &self,
        w: &[f64],
        m: &Multipliers,
    ) -> Result<SharedMultipliers, EvalError> {
        let nx = 2 * self.layout.n;
        let mut adjoints = vec![0.0; self.layout.steps * nx];
        let mut grad = vec![0.0; self.layout.n_vars()];
        self.backward(w, 1.0, &m.lambda, &m.mu, &mut grad, Some(&mut adjoints))?;
        let (z_lo, z_hi) = SharedMultipliers::gather(&self.control_cols, m);
        Ok(SharedMultipliers {
            lambda: m.lambda.clone(),
            mu: m.mu.clone(),
            z_lo,
            z_hi,
            adjoints,
        })
    }
    fn multipliers_from(&self, shared: &SharedMultipliers) -> Multipliers {
        shared.scatter(&self.control_cols, self.layout.n_vars(), Vec::new())
    }
}

#[cfg(test)]
mod tests {
    use super::state_chain;

    /// A row of `S` at a time gives the bits of the column-by-column sum
    /// over the state (here 6 rows, 10 columns, the first 7 asked for).
    #[test]
    fn the_state_chain_is_the_columnwise_sum_bit_for_bit() {
        let (nx, nv, cols) = (6, 10, 7);
        let d: Vec<f64> = (0..nx).map(|i| (0.37 * i as f64 + 0.1).sin()).collect();
        let s: Vec<f64> = (0..nx * nv)
            .map(|k| (1.3 * k as f64).cos() / (1.0 + k as f64))
            .collect();
        let mut out = vec![f64::NAN; cols];
        state_chain(&d, &s, nv, &mut out);
        for (c, &o) in out.iter().enumerate() {
            let naive: f64 = (0..nx).map(|i| d[i] * s[i * nv + c]).sum();
            assert_eq!(o.to_bits(), naive.to_bits(), "column {c}");
        }
    }
}
