//! The report's figures: per problem the convergence histories and the
//! trajectories, and the performance profile of the whole bench.

use crate::metrics::step_energies;
use crate::ocp::{Problem, Target};
use crate::robot::Robot;
use crate::solve::SolveReport;
use crate::suite::SolverName;
use crate::transcription::{Family, StepModel};

use super::plot::{render, Axis, Panel, Series, Style, COLORS};
use super::profile::Profile;

/// The color of a backend in every figure.
pub fn solver_color(s: SolverName) -> plotters::style::RGBColor {
    match s {
        SolverName::Ald => COLORS[0],
        SolverName::Sqp => COLORS[1],
        SolverName::Penalty => COLORS[2],
        SolverName::Aldp => COLORS[3],
        SolverName::Ipopt => COLORS[4],
        SolverName::IpoptMs => COLORS[5],
    }
}

const GREY: plotters::style::RGBColor = plotters::style::RGBColor(120, 120, 120);
const BLACK: plotters::style::RGBColor = plotters::style::RGBColor(0, 0, 0);

/// Violation and stationarity against the outer iteration, every backend
/// on one figure (first runs; each backend's own measure of stationarity).
pub fn convergence(runs: &[(SolverName, &SolveReport)]) -> Result<String, String> {
    let mut primal = Panel::new(
        "primal infeasibility (scaled)",
        "outer iteration",
        "max violation",
    )
    .log_y()
    .layered();
    let mut stationarity = Panel::new(
        "stationarity (each backend's measure)",
        "outer iteration",
        "‖∇L‖∞",
    )
    .log_y()
    .layered();
    for (s, r) in runs {
        let color = solver_color(*s);
        let pts = |f: fn(&trajbench_solvers::IterationRecord) -> f64| -> Vec<(f64, f64)> {
            r.history.iter().map(|h| (h.outer as f64, f(h))).collect()
        };
        primal.series.push(Series::new(
            s.as_str(),
            color,
            pts(|h| h.primal_infeasibility),
        ));
        stationarity
            .series
            .push(Series::new(s.as_str(), color, pts(|h| h.stationarity)));
    }
    render(&[primal, stationarity], (1, 2), (520, 360))
}

fn coordinate_unit(robot: &Robot) -> &'static str {
    match robot {
        Robot::Serial(_) => "rad",
        Robot::Parallel(_) => "m",
    }
}

/// The six trajectory panels of a problem: the end-effector path of every
/// backend with the via points and the workspace box; the best run's
/// coordinates, velocities and efforts (with their limits); every
/// backend's step lengths and cumulative energy.
pub fn trajectory(
    problem: &Problem,
    runs: &[(SolverName, &SolveReport)],
    best: (SolverName, &SolveReport),
) -> Result<String, String> {
    let robot = &problem.robot;
    let model = StepModel {
        robot,
        cost: &problem.cost,
        quadrature: problem.grid.quadrature,
    };
    let mut path = Panel::new("end-effector path", "x (m)", "y (m)").layered();
    if let Some(ws) = &problem.limits.workspace {
        let (a, b) = (ws.min, ws.max);
        path.series.push(
            Series::new(
                "workspace",
                GREY,
                vec![
                    (a[0], a[1]),
                    (b[0], a[1]),
                    (b[0], b[1]),
                    (a[0], b[1]),
                    (a[0], a[1]),
                ],
            )
            .styled(Style::Dashed),
        );
    }
    for (s, r) in runs {
        let pts = r.trajectory.ee.iter().map(|p| (p[0], p[1])).collect();
        path.series
            .push(Series::new(s.as_str(), solver_color(*s), pts));
    }
    let mut marks: Vec<(f64, f64)> = problem
        .task
        .via
        .iter()
        .map(|v| (v.position[0], v.position[1]))
        .collect();
    if let Target::Position(p) = problem.task.target {
        marks.push((p[0], p[1]));
    }
    if !marks.is_empty() {
        path.series
            .push(Series::new("via points, target", BLACK, marks).styled(Style::Points));
    }

    let (bs, br) = best;
    // Why this backend's run is the one drawn alone.
    let bs = if br.status == trajbench_solvers::Status::Converged {
        format!("{bs}, the lowest converged objective")
    } else {
        format!("{bs}, least violation: none converged")
    };
    let tr = &br.trajectory;
    let n = robot.dof();
    let unit = coordinate_unit(robot);
    let joint = |j: usize| COLORS[(j + 3) % COLORS.len()];
    let mut q = Panel::new(
        format!("coordinates ({bs})"),
        "t (s)",
        format!("q ({unit})"),
    );
    let mut qd = Panel::new(
        format!("velocities ({bs})"),
        "t (s)",
        format!("dq/dt ({unit}/s)"),
    );
    for j in 0..n {
        let at = |x: &Vec<Vec<f64>>| tr.t.iter().zip(x).map(|(t, v)| (*t, v[j])).collect();
        q.series
            .push(Series::new(format!("q{}", j + 1), joint(j), at(&tr.q)));
        qd.series
            .push(Series::new(format!("dq{}/dt", j + 1), joint(j), at(&tr.qd)));
    }
    let effort_unit = Family::Effort.unit(robot);
    let mut tau = Panel::new(
        format!("efforts ({bs}), limits dashed"),
        "t (s)",
        format!("τ ({effort_unit})"),
    );
    for j in 0..n {
        // τ_k⁻ at t_k and τ_k⁺ at t_{k+1}: the efforts jump at the samples.
        let pts = (0..tr.h.len())
            .flat_map(|k| [(tr.t[k], tr.tau[k][j]), (tr.t[k + 1], tr.tau_end[k][j])])
            .collect();
        tau.series
            .push(Series::new(format!("τ{}", j + 1), joint(j), pts));
        if let Some(lim) = &problem.limits.effort {
            let (t0, t1) = (0.0, tr.total_time());
            for bound in [lim.min[j], lim.max[j]] {
                tau.series.push(
                    Series::new("", joint(j), vec![(t0, bound), (t1, bound)]).styled(Style::Dashed),
                );
            }
        }
    }
    let mut h = Panel::new("step lengths, bounds dashed", "step k", "h_k (s)").layered();
    let steps = problem.grid.steps as f64;
    for bound in [problem.limits.step.min, problem.limits.step.max] {
        h.series.push(
            Series::new("", GREY, vec![(0.0, bound), (steps - 1.0, bound)]).styled(Style::Dashed),
        );
    }
    let mut energy =
        Panel::new("cumulative energy", "t (s)", "E (as weighted in the cost)").layered();
    for (s, r) in runs {
        let t = &r.trajectory;
        h.series.push(Series::new(
            s.as_str(),
            solver_color(*s),
            t.h.iter()
                .enumerate()
                .map(|(k, h)| (k as f64, *h))
                .collect(),
        ));
        let mut acc = 0.0;
        let mut pts = vec![(0.0, 0.0)];
        for (k, e) in step_energies(&model, t).iter().enumerate() {
            acc += e;
            pts.push((t.t[k + 1], acc));
        }
        energy
            .series
            .push(Series::new(s.as_str(), solver_color(*s), pts));
    }
    render(&[path, q, tau, h, energy, qd], (2, 3), (480, 340))
}

/// The performance profile `ρ_s(τ)` over `τ ∈ [1, τ_max]` on a log₂ axis.
pub fn profile(profile: &Profile, solvers: &[SolverName]) -> Result<String, String> {
    let tau_max = (2.0 * profile.max_finite_ratio()).max(2.0);
    let mut panel = Panel::new(
        "performance profile (median wall time)",
        "τ (within a factor τ of the fastest)",
        "fraction of problems solved",
    );
    panel.x_axis = Axis::Log2;
    panel.x_range = Some((1.0, tau_max));
    // Below 0 so that a backend that solves nothing shows above the axis.
    panel.y_range = Some((-0.04, 1.05));
    for (i, &s) in solvers.iter().enumerate() {
        let mut pts = vec![(1.0, profile.fraction(i, 1.0))];
        for r in profile.steps(i) {
            if r > 1.0 {
                let before = pts.last().map_or(0.0, |p| p.1);
                pts.push((r, before));
                pts.push((r, profile.fraction(i, r)));
            }
        }
        let last = pts.last().map_or(0.0, |p| p.1);
        pts.push((tau_max, last));
        let label = if last == 0.0 {
            format!("{s} (solves none)")
        } else {
            s.to_string()
        };
        panel.series.push(Series::new(label, solver_color(s), pts));
    }
    render(&[panel], (1, 1), (640, 400))
}
