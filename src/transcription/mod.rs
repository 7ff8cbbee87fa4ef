//! Transcriptions of the optimal-control problem to the NLP interface of
//! `trajbench-solvers` (docs/formulation.md §2.1, §2.4): single shooting (the
//! controls are the variables) and multiple shooting (the states too).
//! Both describe the same problem with the same rows; [`Transcription`] is
//! what the rest of the crate asks of either.

pub mod layout;
mod multiple_shooting;
pub mod refine;
pub mod rows;
mod shared;
mod single_shooting;
pub mod step;
mod step_adjoint;

pub use layout::Layout;
pub use multiple_shooting::{MsLayout, MultipleShooting};
pub use rows::{Family, Row, Rows, Source};
pub use single_shooting::{SingleShooting, MAX_JACOBIAN_NNZ};
pub use step::{Outputs, StepModel};

use trajbench_solvers::{EvalError, Multipliers, Nlp};

use crate::ocp::guess::Controls;
use crate::ocp::{Problem, TranscriptionKind};

/// A problem that cannot be transcribed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TranscriptionError {
    #[error("the transcription would need a Jacobian of {nnz} nonzeros, above the limit of {limit}: use fewer steps, or multiple shooting (--transcription multiple-shooting), whose Jacobian grows as N, not N²")]
    TooLarge { nnz: usize, limit: usize },
}

/// What a bounded variable is, for the per-family violations of reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BoundRole {
    pub col: usize,
    pub family: Family,
    /// The step the variable belongs to.
    pub sample: usize,
    /// The scale of a violation (the bound's magnitude).
    pub scale: f64,
}

/// An NLP transcribed from a [`Problem`], with what reports and the
/// trajectory need to read its points.
pub trait Transcription: Nlp {
    fn kind(&self) -> TranscriptionKind;
    fn problem(&self) -> &Problem;
    /// The scaled rows, in the order of `c` and `g`.
    fn rows(&self) -> &Rows;
    /// The controls of `w`.
    fn controls(&self, w: &[f64]) -> Controls;
    /// The states `x_0..x_N` (row-major, `2n` each) at `w` and the local
    /// outputs of every step (row-major, [`Outputs::len`] each).
    fn samples(&self, w: &[f64]) -> Result<(Vec<f64>, Vec<f64>), EvalError>;
    /// The point of this transcription with these controls, flying through
    /// the states `x_0..x_N` (single shooting ignores the states).
    fn point(&self, controls: &Controls, states: &[f64]) -> Vec<f64>;
    /// Every bounded variable and what it is.
    fn bound_roles(&self) -> Vec<BoundRole>;
    /// The multipliers `m` at `w` in the terms both transcriptions share.
    fn shared_multipliers(
        &self,
        w: &[f64],
        m: &Multipliers,
    ) -> Result<SharedMultipliers, EvalError>;
    /// This transcription's multipliers from shared ones.
    fn multipliers_from(&self, shared: &SharedMultipliers) -> Multipliers;
}

/// Multipliers in the terms of both transcriptions: those of the rows they
/// share (every row but the defects), of the control bounds, and the
/// state adjoints `a_k = ∂/∂x_k` of the Lagrangian's terms from step k on,
/// k = 1..N — which single shooting computes by its backward recursion and
/// which multiple shooting carries as its defect multipliers,
/// `λ_{defect (k, i)} = −s_i a_{k+1, i}`.
#[derive(Debug, Clone, PartialEq)]
pub struct SharedMultipliers {
    pub lambda: Vec<f64>,
    pub mu: Vec<f64>,
    /// On the controls, in the order of `control_columns`.
    pub z_lo: Vec<f64>,
    pub z_hi: Vec<f64>,
    /// `a_1..a_N`, `2n` each.
    pub adjoints: Vec<f64>,
}

/// The control columns in one order for both transcriptions:
/// `v_{k,j}` by step then coordinate, then `h_k` by step (one on a uniform
/// grid).
pub(crate) fn control_columns(
    problem: &Problem,
    v_col: impl Fn(usize, usize) -> usize,
    h_col: impl Fn(usize) -> usize,
) -> Vec<usize> {
    let (n, steps) = (problem.robot.dof(), problem.grid.steps);
    let mut cols: Vec<usize> = (0..steps)
        .flat_map(|k| (0..n).map(move |j| (k, j)))
        .map(|(k, j)| v_col(k, j))
        .collect();
    let hs = match problem.grid.time_grid {
        crate::ocp::TimeGrid::Variable => steps,
        crate::ocp::TimeGrid::Uniform => 1,
    };
    cols.extend((0..hs).map(h_col));
    cols
}

/// The multipliers of `to` that match the multipliers `m` of `from` at `w`
/// (at a KKT point of one, a KKT point of the other). Both must transcribe
/// the same problem (they may differ in the transcription only); otherwise
/// an error says how they differ.
pub fn convert_multipliers(
    from: &dyn Transcription,
    w: &[f64],
    m: &Multipliers,
    to: &dyn Transcription,
) -> Result<Multipliers, EvalError> {
    let (a, b) = (from.problem(), to.problem());
    if !same_but(a, b, |p| p.grid.transcription = b.grid.transcription) {
        return Err(mismatch(
            "the multipliers of",
            a,
            "cannot be converted to",
            b,
            "they are not the same problem",
        ));
    }
    Ok(to.multipliers_from(&from.shared_multipliers(w, m)?))
}

/// Whether `a`, changed by `adjust`, is `b`.
fn same_but(a: &Problem, b: &Problem, adjust: impl FnOnce(&mut Problem)) -> bool {
    let mut same = a.clone();
    adjust(&mut same);
    same == *b
}

/// "`before` A (grid) `between` B (grid): `why`", for conversion errors.
fn mismatch(before: &str, a: &Problem, between: &str, b: &Problem, why: &str) -> EvalError {
    EvalError::Model(format!(
        "{before} {} ({}) {between} {} ({}): {why}",
        a.name,
        describe_grid(a),
        b.name,
        describe_grid(b)
    ))
}

/// The multipliers of `to`, a variable-grid problem, from those of `from`,
/// the same problem on a uniform grid, at `w` (a warm start, not a KKT
/// point: the uniform grid's optimum is not the variable grid's). The rows
/// and the state adjoints are the same; the one step length's bound
/// multiplier, the sum of what each step's would be, is shared evenly
/// among the `N` steps. Grid continuation starts the variable grid from
/// the uniform grid's solution with these.
pub fn uniform_to_variable_multipliers(
    from: &dyn Transcription,
    w: &[f64],
    m: &Multipliers,
    to: &dyn Transcription,
) -> Result<Multipliers, EvalError> {
    use crate::ocp::TimeGrid;
    let (a, b) = (from.problem(), to.problem());
    let same = same_but(a, b, |p| {
        p.grid.transcription = b.grid.transcription;
        p.grid.time_grid = b.grid.time_grid;
    });
    if !same || a.grid.time_grid != TimeGrid::Uniform || b.grid.time_grid != TimeGrid::Variable {
        return Err(mismatch(
            "grid continuation goes from a uniform grid to the same problem's variable grid, not from",
            a,
            "to",
            b,
            "another problem or grid",
        ));
    }
    let mut shared = from.shared_multipliers(w, m)?;
    let steps = b.grid.steps as f64;
    for z in [&mut shared.z_lo, &mut shared.z_hi] {
        let h = z.pop().unwrap_or(0.0) / steps;
        z.extend(std::iter::repeat_n(h, b.grid.steps));
    }
    Ok(to.multipliers_from(&shared))
}

/// `"variable grid, 30 steps, 3 joints"`, for messages.
fn describe_grid(p: &Problem) -> String {
    let grid = match p.grid.time_grid {
        crate::ocp::TimeGrid::Variable => "variable",
        crate::ocp::TimeGrid::Uniform => "uniform",
    };
    format!(
        "{grid} grid, {} steps, {} joints",
        p.grid.steps,
        p.robot.dof()
    )
}

/// Transcribes `problem` as its grid asks (`grid.transcription`).
pub fn transcribe(problem: &Problem) -> Result<Box<dyn Transcription>, TranscriptionError> {
    Ok(match problem.grid.transcription {
        TranscriptionKind::SingleShooting => Box::new(SingleShooting::new(problem)?),
        TranscriptionKind::MultipleShooting => Box::new(MultipleShooting::new(problem)?),
    })
}

/// The number of decision variables `transcribe(problem)` would have,
/// from the layouts alone (nothing is built).
pub fn variable_count(problem: &Problem) -> usize {
    match problem.grid.transcription {
        TranscriptionKind::SingleShooting => layout::Layout::of(problem).n_vars(),
        TranscriptionKind::MultipleShooting => multiple_shooting::MsLayout::of(problem).n_vars(),
    }
}

/// The point of `to` that flies the same trajectory as `w` of `from` (a
/// warm start across transcriptions). Both must have as many joints and
/// steps, and a uniform grid takes points of a uniform grid only (a
/// variable grid's step lengths have no uniform equivalent); otherwise an
/// error says how they differ.
pub fn convert(
    from: &dyn Transcription,
    w: &[f64],
    to: &dyn Transcription,
) -> Result<Vec<f64>, EvalError> {
    let (a, b) = (from.problem(), to.problem());
    let fits = a.robot.dof() == b.robot.dof()
        && a.grid.steps == b.grid.steps
        && (b.grid.time_grid == crate::ocp::TimeGrid::Variable
            || a.grid.time_grid == crate::ocp::TimeGrid::Uniform);
    if !fits {
        return Err(EvalError::Model(format!(
            "a point of {} ({}) cannot be converted to {} ({})",
            a.name,
            describe_grid(a),
            b.name,
            describe_grid(b)
        )));
    }
    let (states, _) = from.samples(w)?;
    Ok(to.point(&from.controls(w), &states))
}

/// The simple bounds on the controls (docs/formulation.md §2.3: `|v_k| ≤ a_max`,
/// `h_min ≤ h_k ≤ h_max`), into `lo` and `hi` at the columns that `v_col`
/// and `h_col` give, and their roles.
pub(crate) fn control_bounds(
    problem: &Problem,
    v_col: impl Fn(usize, usize) -> usize,
    h_col: impl Fn(usize) -> usize,
    lo: &mut [f64],
    hi: &mut [f64],
) -> Vec<BoundRole> {
    let n = problem.robot.dof();
    let mut roles = Vec::new();
    for k in 0..problem.grid.steps {
        if let Some(a) = &problem.limits.acceleration_max {
            for j in 0..n {
                let col = v_col(k, j);
                lo[col] = -a[j];
                hi[col] = a[j];
                roles.push(BoundRole {
                    col,
                    family: Family::AccelerationBound,
                    sample: k,
                    scale: a[j],
                });
            }
        }
        let col = h_col(k);
        lo[col] = problem.limits.step.min;
        hi[col] = problem.limits.step.max;
        // A uniform grid's one shared `h` is one bound.
        if k == 0 || col != h_col(0) {
            roles.push(BoundRole {
                col,
                family: Family::StepBound,
                sample: k,
                scale: problem.limits.step.min,
            });
        }
    }
    roles
}

impl SharedMultipliers {
    /// The control-bound multipliers of `m`, in the shared order.
    fn gather(cols: &[usize], m: &Multipliers) -> (Vec<f64>, Vec<f64>) {
        (
            cols.iter().map(|&c| m.z_lo[c]).collect(),
            cols.iter().map(|&c| m.z_hi[c]).collect(),
        )
    }

    /// Multipliers of a transcription with `n_vars` variables whose
    /// control columns are `cols`: the shared rows' `λ` followed by
    /// `extra_lambda`, zero bound multipliers on the other columns.
    fn scatter(&self, cols: &[usize], n_vars: usize, extra_lambda: Vec<f64>) -> Multipliers {
        let mut m = Multipliers {
            lambda: self.lambda.iter().copied().chain(extra_lambda).collect(),
            mu: self.mu.clone(),
            z_lo: vec![0.0; n_vars],
            z_hi: vec![0.0; n_vars],
        };
        for (i, &c) in cols.iter().enumerate() {
            m.z_lo[c] = self.z_lo[i];
            m.z_hi[c] = self.z_hi[i];
        }
        m
    }
}
