//! The optimal-control problem of docs/formulation.md §2, validated: every vector
//! has the robot's dimension, every limit is ordered, the task is reachable.
//! Built by [`crate::problem::load`]; read by the transcriptions.

use serde::{Deserialize, Serialize};
use trajbench_solvers::Tolerances;

use crate::robot::Robot;

/// How the step lengths are parametrized (docs/formulation.md §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TimeGrid {
    /// Every `h_k` is a decision variable (the thesis's grid).
    #[default]
    Variable,
    /// One step length `h` for all steps (free final time).
    Uniform,
}

/// The quadrature of the stage cost over a step (docs/formulation.md §2.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Quadrature {
    /// `(h_k/2)[ℓ(x_k, τ_k⁻) + ℓ(x_{k+1}, τ_k⁺)]`, effort limits at both ends.
    #[default]
    Trapezoid,
    /// The thesis's `h_k ℓ(x_k, τ_k⁻)`, effort limits on `τ_k⁻` only.
    Left,
}

/// How the problem becomes an NLP (docs/formulation.md §2.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum TranscriptionKind {
    /// The controls are the variables; the states come from the rollout.
    #[default]
    SingleShooting,
    /// The states `x_1..x_N` are variables too, the rollout is a set of
    /// equality constraints (defects); the start state and the fixed part of the end state are constants.
    MultipleShooting,
}

impl TranscriptionKind {
    /// The name of the problem files and the CLI.
    pub fn label(self) -> &'static str {
        match self {
            TranscriptionKind::SingleShooting => "single-shooting",
            TranscriptionKind::MultipleShooting => "multiple-shooting",
        }
    }
}

/// The profile of the initial guess (docs/formulation.md §3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GuessProfile {
    /// `q(t) = q_S + Δq (s − sin(2πs)/(2π))`, `s = t/T` (T5.A1–A11).
    Cycloidal,
    /// A trapezoidal speed profile along the straight line (T4.63).
    Trapezoidal,
}

/// The elbow branch of the inverse kinematics: the sign of `q_2`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Elbow {
    Positive,
    Negative,
}

impl Elbow {
    pub fn sign(self) -> f64 {
        match self {
            Elbow::Positive => 1.0,
            Elbow::Negative => -1.0,
        }
    }
}

/// The end condition (T5.6); the final velocity is zero in both cases.
#[derive(Debug, Clone, PartialEq)]
pub enum Target {
    /// `q_N = q_T`.
    Joints(Vec<f64>),
    /// `p(q_N) = p_T` (leaves a redundant arm's final posture free).
    Position([f64; 2]),
}

/// A via point `p(q_k) = p_l` at sample `k` (T3.8, T4.43).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ViaPoint {
    pub position: [f64; 2],
    /// Sample index, `1 ≤ k < N`.
    pub index: usize,
}

/// Start, target and via points.
#[derive(Debug, Clone, PartialEq)]
pub struct Task {
    /// `q_S`; the start is at rest.
    pub start: Vec<f64>,
    pub target: Target,
    pub via: Vec<ViaPoint>,
}

/// The time grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    /// Number of steps `N ≥ 1`.
    pub steps: usize,
    pub time_grid: TimeGrid,
    pub quadrature: Quadrature,
    pub transcription: TranscriptionKind,
}

/// A closed interval `[min, max]` per component.
#[derive(Debug, Clone, PartialEq)]
pub struct Interval<T> {
    pub min: T,
    pub max: T,
}

/// The limits of docs/formulation.md §2.3; `None` means not imposed.
#[derive(Debug, Clone, PartialEq)]
pub struct Limits {
    /// `τ_min ≤ τ ≤ τ_max` per actuator.
    pub effort: Option<Interval<Vec<f64>>>,
    /// `|J_a q̇| ≤ l̇_max`.
    pub rate_max: Option<Vec<f64>>,
    /// `|v| ≤ a_max` (simple bounds).
    pub acceleration_max: Option<Vec<f64>>,
    /// `h_min ≤ h ≤ h_max` (simple bounds; `h_max` may be infinite).
    pub step: Interval<f64>,
    /// `q_min ≤ q ≤ q_max`.
    pub coordinates: Option<Interval<Vec<f64>>>,
    /// `p_min ≤ p(q) ≤ p_max`.
    pub workspace: Option<Interval<[f64; 2]>>,
    /// `Σ h ≤ T_max`.
    pub total_time_max: Option<f64>,
    /// Parallel manipulator: `s_1 s_2 ≥ ε_1`, `det J² ≥ ε_2`.
    pub singularity_margins: Option<[f64; 2]>,
}

/// The weights of `ℓ = ½τᵀUτ + ½q̇ᵀQq̇ + ι + δϖ(q) + ½(q − q̄)ᵀW(q − q̄)`.
#[derive(Debug, Clone, PartialEq)]
pub struct Cost {
    /// Diagonal of `U`.
    pub effort_weights: Vec<f64>,
    /// Diagonal of `Q`.
    pub rate_weights: Vec<f64>,
    /// `ι`.
    pub time_weight: f64,
    /// `δ`.
    pub singularity_weight: f64,
    /// Diagonal of `W` and the centre `q̄ = (q_min + q_max)/2`.
    pub centring: Option<(Vec<f64>, Vec<f64>)>,
}

/// The resolved initial guess: a profile from `q_S` to `goal` of length
/// `duration` (docs/formulation.md §3).
#[derive(Debug, Clone, PartialEq)]
pub struct GuessSpec {
    pub profile: GuessProfile,
    /// The posture the profile ends at.
    pub goal: Vec<f64>,
    /// Its duration `T` (s).
    pub duration: f64,
    /// Trapezoidal profile: cruise speed and acceleration.
    pub speed: f64,
    pub acceleration: f64,
}

/// The backends' settings from the problem file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SolverSettings {
    pub ald: trajbench_solvers::ald::AldSettings,
    pub sqp: trajbench_solvers::sqp::SqpSettings,
    pub penalty: trajbench_solvers::penalty::PenaltySettings,
    pub ipopt: trajbench_solvers::ipopt::IpoptSettings,
}

/// A validated problem.
#[derive(Debug, Clone, PartialEq)]
pub struct Problem {
    pub name: String,
    pub description: String,
    pub robot: Robot,
    pub task: Task,
    pub grid: Grid,
    pub limits: Limits,
    pub cost: Cost,
    pub guess: GuessSpec,
    pub tolerances: Tolerances,
    pub solver: SolverSettings,
}
