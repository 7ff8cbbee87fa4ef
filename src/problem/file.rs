//! The TOML problem file as it is written (`docs/problem-format.md` is the
//! reference page). These structs are read with serde, every table with
//! `deny_unknown_fields`; `problem::validate::validate` then turns them into a checked
//! [`crate::ocp::Problem`]. Units are SI; angles are in radians.
//!
//! Points and pairs are read as vectors, not `[f64; 2]`: the TOML
//! deserializer would silently drop a third entry; validation demands two.

use serde::Deserialize;

/// The whole file.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProblemFile {
    /// A short name (default: the file's stem).
    pub name: Option<String>,
    /// What the scenario is and where its numbers come from.
    #[serde(default)]
    pub description: String,
    pub robot: RobotFile,
    pub task: TaskFile,
    #[serde(default)]
    pub grid: GridFile,
    #[serde(default)]
    pub limits: LimitsFile,
    #[serde(default)]
    pub cost: CostFile,
    #[serde(default)]
    pub initial_guess: GuessFile,
    #[serde(default)]
    pub tolerances: trajbench_solvers::Tolerances,
    #[serde(default)]
    pub solver: SolverFile,
}

/// `[solver.*]`: settings of each backend (documented in the backend's
/// settings struct; every field optional).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverFile {
    #[serde(default)]
    pub ald: trajbench_solvers::ald::AldSettings,
    #[serde(default)]
    pub sqp: trajbench_solvers::sqp::SqpSettings,
    #[serde(default)]
    pub penalty: trajbench_solvers::penalty::PenaltySettings,
    #[serde(default)]
    pub ipopt: trajbench_solvers::ipopt::IpoptSettings,
}

/// Which robot a `[robot]` table describes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RobotKind {
    /// The planar serial nR arm (docs/formulation.md §1.1).
    Serial,
    /// The 2-DOF planar parallel manipulator (docs/formulation.md §1.2).
    Parallel,
}

/// `[robot]`. One flat table (rather than a tagged enum) so that serde's
/// errors keep the line and column of the offending field; validation
/// rejects the fields of the other `kind`.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotFile {
    pub kind: RobotKind,
    /// Gravity along −y (m/s²); default 9.81 (vertical plane).
    pub gravity: Option<f64>,

    // kind = "serial"; vectors have one entry per link or joint.
    /// Link lengths `L_i` (m).
    pub lengths: Option<Vec<f64>>,
    /// Link masses `m_i` (kg).
    pub masses: Option<Vec<f64>>,
    /// Link inertias `I_i` about the centre of mass (kg m²).
    pub inertias: Option<Vec<f64>>,
    /// Viscous friction `F_v` (N m s); default 0.
    pub viscous_friction: Option<Vec<f64>>,
    /// Coulomb friction `F_c` (N m); default 0.
    pub coulomb_friction: Option<Vec<f64>>,
    /// `ε_c` of `tanh(q̇/ε_c)` (rad/s); default 0.01.
    pub coulomb_smoothing: Option<f64>,
    /// Gear ratios `n_i`; default 1 (direct drive).
    pub gear_ratio: Option<Vec<f64>>,
    /// Rotor inertias `J_m` (kg m²); default 0.
    pub rotor_inertia: Option<Vec<f64>>,
    /// Rotor damping `b_m` (N m s); default 0.
    pub rotor_damping: Option<Vec<f64>>,

    // kind = "parallel".
    /// Platform half-width `r` (m).
    pub platform_radius: Option<f64>,
    /// Half the distance between the slider lines `R` (m).
    pub base_radius: Option<f64>,
    /// Leg length `L` (m).
    pub leg_length: Option<f64>,
    /// Platform mass `m_p` (kg).
    pub platform_mass: Option<f64>,
    /// Mass of one slider `m_s` (kg).
    pub slider_mass: Option<f64>,
    /// Mass of one leg `m_l` (kg): two slender rods of `m_l/2`.
    pub leg_mass: Option<f64>,
}

impl RobotFile {
    /// The fields that belong to a serial arm, with whether each is set.
    pub fn serial_fields(&self) -> [(&'static str, bool); 9] {
        [
            ("lengths", self.lengths.is_some()),
            ("masses", self.masses.is_some()),
            ("inertias", self.inertias.is_some()),
            ("viscous_friction", self.viscous_friction.is_some()),
            ("coulomb_friction", self.coulomb_friction.is_some()),
            ("coulomb_smoothing", self.coulomb_smoothing.is_some()),
            ("gear_ratio", self.gear_ratio.is_some()),
            ("rotor_inertia", self.rotor_inertia.is_some()),
            ("rotor_damping", self.rotor_damping.is_some()),
        ]
    }

    /// The fields that belong to the parallel manipulator.
    pub fn parallel_fields(&self) -> [(&'static str, bool); 6] {
        [
            ("platform_radius", self.platform_radius.is_some()),
            ("base_radius", self.base_radius.is_some()),
            ("leg_length", self.leg_length.is_some()),
            ("platform_mass", self.platform_mass.is_some()),
            ("slider_mass", self.slider_mass.is_some()),
            ("leg_mass", self.leg_mass.is_some()),
        ]
    }
}

/// `[task]`: where the motion starts and ends.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TaskFile {
    /// Start coordinates `q_S` (rad or m); the start is at rest.
    pub start: Vec<f64>,
    /// Cartesian target `p_T` (m). Give this or `target_joints`.
    pub target_position: Option<Vec<f64>>,
    /// Joint-space target `q_T`. Give this or `target_position`.
    pub target_joints: Option<Vec<f64>>,
    /// Via points `p_l` (m).
    #[serde(default)]
    pub via_points: Vec<Vec<f64>>,
    /// Sample indices `k_l` of the via points; default `round(l N/(L+1))`.
    pub via_indices: Option<Vec<usize>>,
}

/// `[grid]`: the time grid of docs/formulation.md §2.1.
#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GridFile {
    /// Number of steps `N`; default 30.
    pub steps: usize,
    /// `"variable"` (every `h_k` free, default) or `"uniform"`.
    pub time_grid: crate::ocp::TimeGrid,
    /// `"trapezoid"` (default) or `"left"`.
    pub quadrature: crate::ocp::Quadrature,
    /// `"single-shooting"` (default) or `"multiple-shooting"`.
    pub transcription: crate::ocp::TranscriptionKind,
}

impl Default for GridFile {
    fn default() -> Self {
        Self {
            steps: 30,
            time_grid: Default::default(),
            quadrature: Default::default(),
            transcription: Default::default(),
        }
    }
}

/// `[limits]`: every limit is optional (docs/formulation.md §2.3).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LimitsFile {
    /// Upper effort limits `τ_max` (motor N m, or slider N).
    pub effort_max: Option<Vec<f64>>,
    /// Lower effort limits `τ_min`; default `−effort_max`.
    pub effort_min: Option<Vec<f64>>,
    /// Actuator rate limits `l̇_max` (rad/s or m/s): `|J_a q̇| ≤ l̇_max`.
    pub rate_max: Option<Vec<f64>>,
    /// Acceleration limits `a_max`: `|v_k| ≤ a_max` (rad/s² or m/s²).
    pub acceleration_max: Option<Vec<f64>>,
    /// Shortest step `h_min` (s); default 0.001.
    pub step_min: Option<f64>,
    /// Longest step `h_max` (s); default unbounded.
    pub step_max: Option<f64>,
    /// Coordinate limits `q_min` (rad or m).
    pub coordinate_min: Option<Vec<f64>>,
    /// Coordinate limits `q_max` (rad or m).
    pub coordinate_max: Option<Vec<f64>>,
    /// Workspace box lower corner `p_min` (m).
    pub workspace_min: Option<Vec<f64>>,
    /// Workspace box upper corner `p_max` (m).
    pub workspace_max: Option<Vec<f64>>,
    /// Total time limit `T_max` (s).
    pub total_time_max: Option<f64>,
    /// Parallel manipulator only: singularity margins `[ε_1 (m²), ε_2]`.
    pub singularity_margins: Option<Vec<f64>>,
}

/// `[cost]`: the weights of the stage cost (docs/formulation.md §2.2).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostFile {
    /// Diagonal of `U` (effort); default `1/max(|τ_min|,|τ_max|)²` with
    /// effort limits, else 0.
    pub effort_weights: Option<Vec<f64>>,
    /// Diagonal of `Q` (rates); default 0.
    pub rate_weights: Option<Vec<f64>>,
    /// Time weight `ι`; default 1.
    pub time_weight: Option<f64>,
    /// Singularity weight `δ`; default 0.
    pub singularity_weight: Option<f64>,
    /// Diagonal of `W` (joint centring about the middle of the coordinate
    /// limits, which must then be given); default 0.
    pub centring_weights: Option<Vec<f64>>,
}

/// `[initial_guess]` (docs/formulation.md §3).
#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GuessFile {
    /// `"cycloidal"` (default for the serial arm) or `"trapezoidal"`
    /// (default for the parallel manipulator).
    pub profile: Option<crate::ocp::GuessProfile>,
    /// The posture the guess moves to (default: `target_joints`, or inverse
    /// kinematics of `target_position`; required for n > 3 with a Cartesian
    /// target).
    pub posture: Option<Vec<f64>>,
    /// EE orientation `φ = q_1 + … + q_n` for inverse kinematics (rad);
    /// default the start's.
    pub orientation: Option<f64>,
    /// `"positive"` or `"negative"`: the sign of `q_2` for inverse
    /// kinematics; default the start's.
    pub elbow: Option<crate::ocp::Elbow>,
    /// Duration `T` of the profile (s); default from the limits (§3).
    pub duration: Option<f64>,
    /// Jerk limits for the cycloidal duration (rad/s³); default none.
    pub jerk_max: Option<Vec<f64>>,
    /// Cruise speed of the trapezoidal profile (m/s).
    pub speed: Option<f64>,
    /// Acceleration of the trapezoidal profile (m/s²).
    pub acceleration: Option<f64>,
}
