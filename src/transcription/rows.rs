//! The constraint rows of docs/formulation.md §2.3 and their scales (§2.4). Each
//! row is affine in one local output of one step,
//! `row = sign · (y_k[output] − offset) / scale`, or is the total-time row
//! `(Σ h − T_max)/T_max`. Rows are ordered family by family, and within a
//! family by sample.

use serde::{Deserialize, Serialize};

use super::step::Outputs;
use crate::ocp::{Problem, Quadrature, Target};
use crate::robot::Robot;

/// The constraint families of docs/formulation.md §2.3.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// `q_N = q_T` or `p(q_N) = p_T` (T5.6).
    TerminalPosition,
    /// `q̇_N = 0`.
    TerminalVelocity,
    /// `p(q_{k_l}) = p_l` (T3.8, T4.43).
    ViaPoint,
    /// `τ_min ≤ τ_k^± ≤ τ_max` (T4.41).
    Effort,
    /// `q_min ≤ q_k ≤ q_max` (T4.38).
    Coordinate,
    /// `|J_a(q_k) q̇_k| ≤ l̇_max`.
    Rate,
    /// `p_min ≤ p(q_k) ≤ p_max` (T4.72).
    Workspace,
    /// `Σ h_k ≤ T_max`.
    TotalTime,
    /// `(y − y_1)(y − y_2) ≥ ε_1` (T4.73).
    LegMargin,
    /// `det(J)² ≥ ε_2` (T4.74).
    JacobianMargin,
    /// Multiple shooting: `x_{k+1} − F(x_k, v_k, h_k) = 0` (docs/formulation.md §2.1).
    Defect,
    /// `|v_k| ≤ a_max`: simple bounds, not rows (reported in summaries).
    AccelerationBound,
    /// `h_min ≤ h_k ≤ h_max`: simple bounds, not rows (reported in summaries).
    StepBound,
}

impl Family {
    /// A human name for messages and reports.
    pub fn label(self) -> &'static str {
        match self {
            Family::TerminalPosition => "terminal position",
            Family::TerminalVelocity => "terminal velocity",
            Family::ViaPoint => "via points",
            Family::Effort => "effort limits",
            Family::Coordinate => "coordinate limits",
            Family::Rate => "actuator rate limits",
            Family::Workspace => "workspace box",
            Family::TotalTime => "total time limit",
            Family::LegMargin => "leg singularity margin",
            Family::JacobianMargin => "Jacobian singularity margin",
            Family::Defect => "shooting defects",
            Family::AccelerationBound => "acceleration bounds",
            Family::StepBound => "step-length bounds",
        }
    }

    /// The physical unit of an unscaled violation of this family in
    /// `problem`: a terminal position is in m for an end-effector target,
    /// in the coordinates' unit for a joint target.
    pub fn unit_in(self, problem: &crate::ocp::Problem) -> &'static str {
        match (self, &problem.task.target, &problem.robot) {
            (Family::TerminalPosition, crate::ocp::Target::Position(_), _) => "m",
            (Family::TerminalPosition, _, Robot::Serial(_)) => "rad",
            _ => self.unit(&problem.robot),
        }
    }

    /// The physical unit of an unscaled violation of this family on
    /// `robot` ([`Family::unit_in`] tells a terminal position's apart).
    pub fn unit(self, robot: &Robot) -> &'static str {
        let serial = matches!(robot, Robot::Serial(_));
        match self {
            Family::TerminalPosition => {
                if serial {
                    "rad or m"
                } else {
                    "m"
                }
            }
            Family::Coordinate => {
                if serial {
                    "rad"
                } else {
                    "m"
                }
            }
            Family::ViaPoint | Family::Workspace => "m",
            Family::Defect => {
                if serial {
                    "rad or rad/s"
                } else {
                    "m or m/s"
                }
            }
            Family::TerminalVelocity | Family::Rate => {
                if serial {
                    "rad/s"
                } else {
                    "m/s"
                }
            }
            Family::Effort => {
                if serial {
                    "N m"
                } else {
                    "N"
                }
            }
            Family::TotalTime => "s",
            Family::LegMargin => "m²",
            Family::JacobianMargin => "1",
            Family::AccelerationBound => {
                if serial {
                    "rad/s²"
                } else {
                    "m/s²"
                }
            }
            Family::StepBound => "s",
        }
    }
}

/// Where a row's value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Source {
    /// Local output `output` of step `step`.
    Local { step: usize, output: usize },
    /// `Σ_k h_k`.
    TotalTime,
}

/// One scaled constraint row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    pub family: Family,
    pub source: Source,
    pub sign: f64,
    pub offset: f64,
    /// The positive scale that makes the row dimensionless (§2.4).
    pub scale: f64,
    /// The sample `k` the row constrains.
    pub sample: usize,
    /// The coordinate, actuator or axis.
    pub component: usize,
}

impl Row {
    /// The scaled row value from the physical quantity `y`.
    #[inline]
    pub fn value(&self, y: f64) -> f64 {
        self.sign * (y - self.offset) / self.scale
    }

    /// `∂row/∂y`.
    #[inline]
    pub fn slope(&self) -> f64 {
        self.sign / self.scale
    }
}

/// All rows of a problem: equalities `c = 0`, inequalities `g ≤ 0`.
#[derive(Debug, Clone, Default)]
pub struct Rows {
    pub eq: Vec<Row>,
    pub ineq: Vec<Row>,
}

struct Builder {
    rows: Vec<Row>,
}

impl Builder {
    fn push(
        &mut self,
        family: Family,
        step: usize,
        output: usize,
        sign: f64,
        offset: f64,
        scale: f64,
        component: usize,
    ) {
        self.rows.push(Row {
            family,
            source: Source::Local { step, output },
            sign,
            offset,
            scale,
            sample: step + 1,
            component,
        });
    }

    /// `lo ≤ y ≤ hi` as the two rows `(y − hi)/s ≤ 0`, `(lo − y)/s ≤ 0`.
    fn interval(
        &mut self,
        family: Family,
        step: usize,
        output: usize,
        lo: f64,
        hi: f64,
        scale: f64,
        component: usize,
    ) {
        self.push(family, step, output, 1.0, hi, scale, component);
        self.push(family, step, output, -1.0, lo, scale, component);
    }
}

/// The scale of a Cartesian position row on `axis`: the box size, or
/// without a box the robot's reach.
pub fn position_scale(problem: &Problem, axis: usize) -> f64 {
    match &problem.limits.workspace {
        Some(b) => b.max[axis] - b.min[axis],
        None => problem.robot.reach(),
    }
}

/// The scale of a generalized-velocity row: the coordinate's rate limit
/// for the arm, the smallest slider-rate limit for the manipulator, else 1.
pub fn velocity_scale(problem: &Problem, j: usize) -> f64 {
    match (&problem.limits.rate_max, &problem.robot) {
        (Some(r), Robot::Serial(_)) => r[j],
        (Some(r), Robot::Parallel(_)) => r.iter().cloned().fold(f64::INFINITY, f64::min),
        (None, _) => 1.0,
    }
}

/// Builds the rows of `problem`.
pub fn build(problem: &Problem) -> Rows {
    Rows {
        eq: equalities(problem),
        ineq: inequalities(problem),
    }
}

/// The equality rows: the terminal position and velocity, the via points.
fn equalities(problem: &Problem) -> Vec<Row> {
    let n = problem.robot.dof();
    let o = Outputs { n };
    let last = problem.grid.steps - 1;
    let mut eq = Builder { rows: Vec::new() };
    match &problem.task.target {
        Target::Joints(q) => {
            for j in 0..n {
                eq.push(
                    Family::TerminalPosition,
                    last,
                    o.q_next(j),
                    1.0,
                    q[j],
                    1.0,
                    j,
                );
            }
        }
        Target::Position(p) => {
            for a in 0..2 {
                eq.push(
                    Family::TerminalPosition,
                    last,
                    o.ee_next(a),
                    1.0,
                    p[a],
                    position_scale(problem, a),
                    a,
                );
            }
        }
    }
    for j in 0..n {
        eq.push(
            Family::TerminalVelocity,
            last,
            o.qd_next(j),
            1.0,
            0.0,
            velocity_scale(problem, j),
            j,
        );
    }
    for via in &problem.task.via {
        for a in 0..2 {
            eq.push(
                Family::ViaPoint,
                via.index - 1,
                o.ee_next(a),
                1.0,
                via.position[a],
                position_scale(problem, a),
                a,
            );
        }
    }
    eq.rows
}

/// The inequality rows: the limits of docs/formulation.md §2.3 at every
/// sample, the total time, the manipulator's singularity margins.
fn inequalities(problem: &Problem) -> Vec<Row> {
    let n = problem.robot.dof();
    let o = Outputs { n };
    let steps = problem.grid.steps;
    let lim = &problem.limits;
    let mut ineq = Builder { rows: Vec::new() };
    if let Some(e) = &lim.effort {
        for k in 0..steps {
            let ends: &[fn(&Outputs, usize) -> usize] = match problem.grid.quadrature {
                Quadrature::Trapezoid => &[Outputs::tau_minus, Outputs::tau_plus],
                Quadrature::Left => &[Outputs::tau_minus],
            };
            for end in ends {
                for j in 0..n {
                    let s = e.min[j].abs().max(e.max[j].abs());
                    ineq.interval(Family::Effort, k, end(&o, j), e.min[j], e.max[j], s, j);
                    // Effort rows belong to step k (sample k for τ_k⁻).
                    let len = ineq.rows.len();
                    for r in &mut ineq.rows[len - 2..] {
                        r.sample = k;
                    }
                }
            }
        }
    }
    if let Some(c) = &lim.coordinates {
        for k in 0..steps {
            for j in 0..n {
                ineq.interval(
                    Family::Coordinate,
                    k,
                    o.q_next(j),
                    c.min[j],
                    c.max[j],
                    c.max[j] - c.min[j],
                    j,
                );
            }
        }
    }
    if let Some(r) = &lim.rate_max {
        for k in 0..steps {
            for j in 0..n {
                ineq.interval(Family::Rate, k, o.rate_next(j), -r[j], r[j], r[j], j);
            }
        }
    }
    if let Some(b) = &lim.workspace {
        for k in 0..steps {
            for a in 0..2 {
                ineq.interval(
                    Family::Workspace,
                    k,
                    o.ee_next(a),
                    b.min[a],
                    b.max[a],
                    b.max[a] - b.min[a],
                    a,
                );
            }
        }
    }
    if let Some(t_max) = lim.total_time_max {
        ineq.rows.push(Row {
            family: Family::TotalTime,
            source: Source::TotalTime,
            sign: 1.0,
            offset: t_max,
            scale: t_max,
            sample: steps,
            component: 0,
        });
    }
    if let (Some([e1, e2]), Robot::Parallel(_)) = (lim.singularity_margins, &problem.robot) {
        for k in 0..steps {
            ineq.push(Family::LegMargin, k, o.margin_next(0), -1.0, e1, e1, 0);
            ineq.push(Family::JacobianMargin, k, o.margin_next(1), -1.0, e2, e2, 0);
        }
    }
    ineq.rows
}
