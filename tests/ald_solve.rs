//! The ALD end to end through `trajbench solve --json --out`: every saved
//! solution is re-evaluated independently of the transcription — the
//! efforts recomputed from `q, q̇, v` with the robot model, every limit,
//! the terminal state and the via points checked — and the infeasible
//! problem ends with an honest status.

mod common;

use std::path::Path;
use std::process::Command;

use serde_json::Value;
use trajbench::ocp::{Problem, Target};
use trajbench::robot::Robot;
use trajbench::suite::SolverName;
use trajbench_solvers::Status;

/// Solves `problem` with the SQP into its own temporary file.
fn sqp_to_file(problem: &Path) -> Value {
    let stem = problem.file_stem().unwrap().to_str().unwrap();
    let out =
        std::env::temp_dir().join(format!("trajbench-sqp-{stem}-{}.json", std::process::id()));
    let run = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .arg("solve")
        .arg(problem)
        .args(["--solver", "sqp", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

/// Solves `problem` with the ALD (and the `extra` arguments) into a file
/// of its own: its name holds the arguments, since the tests run in
/// parallel and solve the same problems.
fn solve_to_file(problem: &Path, extra: &[&str]) -> Value {
    let dir = std::env::temp_dir().join(format!("trajbench-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!(
        "{}{}.json",
        problem.file_stem().unwrap().to_str().unwrap(),
        extra.concat()
    ));
    let status = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .arg("solve")
        .arg(problem)
        .args(["--solver", "ald", "--out"])
        .arg(&out)
        .args(extra)
        .output()
        .unwrap();
    assert!(
        status.status.success(),
        "{}: {}",
        problem.display(),
        String::from_utf8_lossy(&status.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

fn rows(v: &Value) -> Vec<Vec<f64>> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|r| {
            r.as_array()
                .unwrap()
                .iter()
                .map(|x| x.as_f64().unwrap())
                .collect()
        })
        .collect()
}

fn vals(v: &Value) -> Vec<f64> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

/// The worst scaled violation of the saved trajectory, computed from the
/// problem and the robot model alone (docs/formulation.md §2.3–§2.4 scales).
fn independent_violation(p: &Problem, traj: &Value) -> (f64, String) {
    let (q, qd, v, tau, tau_end, h) = (
        rows(&traj["q"]),
        rows(&traj["qd"]),
        rows(&traj["v"]),
        rows(&traj["tau"]),
        rows(&traj["tau_end"]),
        vals(&traj["h"]),
    );
    let n = p.robot.dof();
    let steps = p.grid.steps;
    assert_eq!((q.len(), v.len(), h.len()), (steps + 1, steps, steps));
    let mut worst = (0.0f64, String::new());
    let mut note = |what: String, x: f64| {
        if x > worst.0 {
            worst = (x, what);
        }
    };
    // The start, and the rollout (T4.54).
    for j in 0..n {
        assert!((q[0][j] - p.task.start[j]).abs() < 1e-12 && qd[0][j] == 0.0);
    }
    for k in 0..steps {
        for j in 0..n {
            let qn = q[k][j] + h[k] * qd[k][j] + 0.5 * h[k] * h[k] * v[k][j];
            let vn = qd[k][j] + h[k] * v[k][j];
            assert!(
                (qn - q[k + 1][j]).abs() < 1e-9 && (vn - qd[k + 1][j]).abs() < 1e-9,
                "rollout at step {k}"
            );
        }
    }
    // Efforts from the robot model, at both ends of each step.
    let mut t = vec![0.0; n];
    for k in 0..steps {
        p.robot.inverse_dynamics(&q[k], &qd[k], &v[k], &mut t);
        for j in 0..n {
            assert!(
                (t[j] - tau[k][j]).abs() <= 1e-8 * t[j].abs().max(1.0),
                "tau[{k}][{j}]"
            );
        }
        p.robot
            .inverse_dynamics(&q[k + 1], &qd[k + 1], &v[k], &mut t);
        for j in 0..n {
            assert!(
                (t[j] - tau_end[k][j]).abs() <= 1e-8 * t[j].abs().max(1.0),
                "tau_end[{k}][{j}]"
            );
        }
    }
    let lim = &p.limits;
    if let Some(e) = &lim.effort {
        for k in 0..steps {
            for j in 0..n {
                let s = e.min[j].abs().max(e.max[j].abs());
                for x in [tau[k][j], tau_end[k][j]] {
                    note(
                        format!("effort {k} {j}"),
                        ((x - e.max[j]).max(e.min[j] - x)) / s,
                    );
                }
            }
        }
    }
    let mut rate = vec![0.0; n];
    for k in 1..=steps {
        if let Some(r) = &lim.rate_max {
            p.robot.actuator_rates(&q[k], &qd[k], &mut rate);
            for j in 0..n {
                note(format!("rate {k} {j}"), (rate[j].abs() - r[j]) / r[j]);
            }
        }
        let ee = p.robot.end_effector(&q[k]);
        if let Some(b) = &lim.workspace {
            for a in 0..2 {
                note(
                    format!("box {k} {a}"),
                    (ee[a] - b.max[a]).max(b.min[a] - ee[a]) / (b.max[a] - b.min[a]),
                );
            }
        }
        if let Some(c) = &lim.coordinates {
            for j in 0..n {
                note(
                    format!("coordinate {k} {j}"),
                    (q[k][j] - c.max[j]).max(c.min[j] - q[k][j]) / (c.max[j] - c.min[j]),
                );
            }
        }
        if let (Some([e1, e2]), Robot::Parallel(pkm)) = (lim.singularity_margins, &p.robot) {
            note(format!("leg margin {k}"), (e1 - pkm.leg_margin(&q[k])) / e1);
            note(
                format!("jacobian margin {k}"),
                (e2 - pkm.jacobian_determinant(&q[k]).powi(2)) / e2,
            );
        }
    }
    for k in 0..steps {
        if let Some(a) = &lim.acceleration_max {
            for j in 0..n {
                note(format!("acceleration {k} {j}"), v[k][j].abs() - a[j]);
            }
        }
        note(
            format!("step {k}"),
            (lim.step.min - h[k]).max(h[k] - lim.step.max),
        );
    }
    let total: f64 = h.iter().sum();
    if let Some(t_max) = lim.total_time_max {
        note("total time".into(), (total - t_max) / t_max);
    }
    // End at rest on the target; via points.
    let pos_scale = |a: usize| {
        lim.workspace
            .as_ref()
            .map_or(p.robot.reach(), |b| b.max[a] - b.min[a])
    };
    let vel_scale = |j: usize| match (&lim.rate_max, &p.robot) {
        (Some(r), Robot::Serial(_)) => r[j],
        (Some(r), Robot::Parallel(_)) => r.iter().cloned().fold(f64::INFINITY, f64::min),
        (None, _) => 1.0,
    };
    for j in 0..n {
        note(
            format!("terminal velocity {j}"),
            qd[steps][j].abs() / vel_scale(j),
        );
    }
    match &p.task.target {
        Target::Position(pt) => {
            let ee = p.robot.end_effector(&q[steps]);
            for a in 0..2 {
                note(
                    format!("terminal position {a}"),
                    (ee[a] - pt[a]).abs() / pos_scale(a),
                );
            }
        }
        Target::Joints(qt) => {
            for j in 0..n {
                note(format!("terminal joint {j}"), (q[steps][j] - qt[j]).abs());
            }
        }
    }
    for (l, via) in p.task.via.iter().enumerate() {
        let ee = p.robot.end_effector(&q[via.index]);
        for a in 0..2 {
            note(
                format!("via {l} {a}"),
                (ee[a] - via.position[a]).abs() / pos_scale(a),
            );
        }
    }
    worst
}

const REQUIRED: [&str; 17] = [
    "problem",
    "solver",
    "status",
    "objective",
    "total_time",
    "energy",
    "max_eq_violation",
    "max_ineq_violation",
    "max_bound_violation",
    "kkt_stationarity",
    "kkt_complementarity",
    "iterations_outer",
    "iterations_inner",
    "function_evaluations",
    "gradient_evaluations",
    "wall_time_s",
    "trajectory",
];

#[test]
fn every_saved_solution_reevaluates_independently() {
    let mut summary = Vec::new();
    for path in common::bundled() {
        let p = common::load(&path);
        let r = solve_to_file(&path, &[]);
        for key in REQUIRED {
            assert!(!r[key].is_null(), "{}: missing {key}", p.name);
        }
        for key in ["t", "q", "qd", "v", "tau", "tau_end", "h", "ee"] {
            assert!(
                r["trajectory"][key].is_array(),
                "{}: trajectory.{key}",
                p.name
            );
        }
        let (worst, at) = independent_violation(&p, &r["trajectory"]);
        let reported = r["kkt"]["primal_infeasibility"].as_f64().unwrap();
        // The independent check agrees with what the solve reported ...
        assert!(
            worst <= reported * (1.0 + 1e-6) + 1e-9,
            "{}: independent violation {worst:.3e} ({at}) above the reported {reported:.3e}",
            p.name
        );
        // ... every bundled problem converges, and its saved trajectory is
        // feasible to the tolerance by the independent check.
        let status = r["status"].as_str().unwrap();
        assert_eq!(status, "converged", "{}: {}", p.name, r["message"]);
        assert!(
            worst <= p.tolerances.primal,
            "{}: {worst:.3e} at {at}",
            p.name
        );
        summary.push(format!("{}: {status}, worst {worst:.2e}", p.name));
    }
    eprintln!("{}", summary.join("\n"));
}

#[test]
fn an_infeasible_problem_ends_non_converged_naming_the_violated_family() {
    let path =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/infeasible/pkm-tmax-too-short.toml");
    let r = solve_to_file(&path, &[]);
    let status = r["status"].as_str().unwrap();
    assert_ne!(status, "converged");
    let msg = r["message"].as_str().unwrap();
    let families = [
        "terminal position",
        "effort limits",
        "total time limit",
        "acceleration bounds",
        "terminal velocity",
    ];
    assert!(families.iter().any(|f| msg.contains(f)), "{msg}");
    assert!(r["kkt"]["primal_infeasibility"].as_f64().unwrap() > 1e-2);
}

#[test]
fn the_projected_variant_and_the_thesis_preset_run_end_to_end() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/pkm-line-uniform.toml");
    for extra in [
        ["--variant", "projected"],
        ["--preset", "thesis"],
        ["--inner", "newton"],
        ["--inner", "lbfgs"],
        ["--inner", "preconditioned"],
    ] {
        let r = solve_to_file(&path, &extra);
        let p = common::load(&path);
        let (worst, _) = independent_violation(&p, &r["trajectory"]);
        let reported = r["kkt"]["primal_infeasibility"].as_f64().unwrap();
        assert!(worst <= reported * (1.0 + 1e-6) + 1e-9);
        // Each converges, and its trajectory is feasible by the independent
        // check.
        assert_eq!(r["status"], "converged", "{extra:?}: {}", r["message"]);
        assert!(worst <= p.tolerances.primal, "{extra:?}: {worst:.2e}");
    }
}

/// The projected variant (ALDP) converges on every bundled problem too,
/// and its saved solutions re-evaluate independently within the
/// tolerance. It starts by restoring the guess onto the equalities
/// (serial3r-via's is 0.14 off its via points).
#[test]
fn the_projected_variant_converges_on_every_bundled_problem() {
    for path in common::bundled() {
        let p = common::load(&path);
        let r = solve_to_file(&path, &["--variant", "projected"]);
        assert_eq!(r["status"], "converged", "{}: {}", p.name, r["message"]);
        let (worst, at) = independent_violation(&p, &r["trajectory"]);
        assert!(
            worst <= p.tolerances.primal,
            "{}: {worst:.3e} at {at}",
            p.name
        );
    }
}

/// On the uniform-grid manipulator problem (a unique optimum, docs/formulation.md
/// §2.2) the SQP and the ALD, started from the same guess, agree.
#[test]
fn sqp_and_ald_agree_on_the_uniform_grid_manipulator() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/pkm-line-uniform.toml");
    let ald = solve_to_file(&path, &[]);
    let sqp = sqp_to_file(&path);
    assert_eq!(ald["status"], "converged");
    assert_eq!(sqp["status"], "converged", "{}", sqp["message"]);
    let (fa, fs) = (
        ald["objective"].as_f64().unwrap(),
        sqp["objective"].as_f64().unwrap(),
    );
    assert!((fa - fs).abs() <= 1e-6 * fa.abs(), "ALD {fa} vs SQP {fs}");
    let p = common::load(&path);
    let (worst, at) = independent_violation(&p, &sqp["trajectory"]);
    assert!(worst <= p.tolerances.primal, "{worst:.2e} at {at}");

    // Fast local convergence: from stationarity 1e-3 to 1e-8 in a few
    // iterations (exact Hessian, unmodified near the solution).
    let stationarity = common::history(&sqp, "stationarity");
    let from = stationarity.iter().position(|&s| s <= 1e-3).unwrap();
    let to = stationarity.iter().position(|&s| s <= 1e-8).unwrap();
    assert!(to - from <= 3, "{stationarity:?}");
}

/// On a variable-grid problem too (docs/formulation.md §2.2: several local optima)
/// the SQP reaches a KKT point: pkm-line-n10, where it ends at the ALD's.
#[test]
fn sqp_reaches_a_kkt_point_of_the_variable_grid_manipulator_n10() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/pkm-line-n10.toml");
    let ald = solve_to_file(&path, &[]);
    let sqp = sqp_to_file(&path);
    assert_eq!(sqp["status"], "converged", "{}", sqp["message"]);
    let (fa, fs) = (
        ald["objective"].as_f64().unwrap(),
        sqp["objective"].as_f64().unwrap(),
    );
    assert!((fa - fs).abs() <= 1e-6 * fa.abs(), "ALD {fa} vs SQP {fs}");
}

/// HS116 (the classic set) solved by the ALD with `settings`: the result
/// and its history.
fn hs116_ald(
    settings: trajbench_solvers::ald::AldSettings,
) -> (
    trajbench_solvers::SolveResult,
    Vec<trajbench_solvers::IterationRecord>,
) {
    let p = trajbench_solvers::testproblems::classic::named("hs116").unwrap();
    let nlp = p.nlp.as_ref();
    let mut history = trajbench_solvers::observer::History::default();
    let r = trajbench_solvers::Backend::Ald(settings)
        .solve(nlp, &nlp.initial_point(), &Default::default(), &mut history)
        .unwrap();
    (r, history.records)
}

/// The outer iteration after which a failed polish restarted the loop
/// from its point (its record's note says so), if any.
fn restart_outer_iteration(history: &[trajbench_solvers::IterationRecord]) -> Option<usize> {
    history.iter().position(|h| {
        h.note
            .as_deref()
            .is_some_and(|n| n.contains("starts from its point"))
    })
}

/// On HS116 a polish fails but ends far closer to a KKT point than the
/// outer iterate (KKT error 1.0e-2 against 60): the next subproblem starts
/// from the polished point (`polish_restart`, the default), and the solve
/// converges; without the restart it runs to its 50 000 inner iterations.
/// Which problem's path meets such a polish depends on rounding:
/// serial3r-energy-only's did until the polish judged its steps by
/// multipliers with their signs imposed, serial3r-line-uniform's until its
/// friction's `tanh` was computed differently.
#[test]
fn a_failed_polish_far_closer_to_a_kkt_point_restarts_the_outer_loop() {
    use trajbench_solvers::ald::AldSettings;

    let run = |polish_restart: bool| {
        hs116_ald(AldSettings {
            polish_restart,
            ..Default::default()
        })
    };
    let ((with, with_h), (without, without_h)) = (run(true), run(false));
    assert_eq!(with.status, Status::Converged, "{}", with.message);
    assert!(restart_outer_iteration(&with_h).is_some());
    assert!(restart_outer_iteration(&without_h).is_none());
    assert!(
        without.status != Status::Converged || with.iterations.inner < without.iterations.inner,
        "{} against {}",
        with.iterations.inner,
        without.iterations.inner
    );
}

/// A limit reached just after a polish that failed but ended far nearer a
/// KKT point than the outer iterate returns the polished point, not the
/// iterate: HS116's solve, limited to end at the outer iteration where its
/// polish restarts the loop (the test above).
#[test]
fn a_limit_reached_after_a_better_polish_returns_the_polished_point() {
    use trajbench_solvers::ald::AldSettings;

    let run = |max_outer_iterations: usize| {
        hs116_ald(AldSettings {
            max_outer_iterations,
            ..Default::default()
        })
    };
    let (_, full) = run(AldSettings::default().max_outer_iterations);
    let k = restart_outer_iteration(&full).expect("the full solve restarts from a polished point");
    let (limited, history) = run(k + 1);
    assert_eq!(limited.status, Status::MaxIterations, "{}", limited.message);
    assert!(
        limited.message.contains("last polish's point"),
        "{}",
        limited.message
    );
    let iterate = &history[k];
    let iterate_error = iterate.primal_infeasibility.max(iterate.stationarity);
    let p = trajbench_solvers::testproblems::classic::named("hs116").unwrap();
    let kkt =
        trajbench_solvers::kkt::evaluate(p.nlp.as_ref(), &limited.w, &limited.multipliers).unwrap();
    assert!(
        kkt.overall_error() < 0.1 * iterate_error,
        "KKT error {:.3e} at the returned point, {iterate_error:.3e} at the outer iterate",
        kkt.overall_error()
    );
}

/// The multiple-shooting ALD on the bundled problem `name` with its
/// default settings and with `change` applied to them: both converged (a
/// KKT point by the common evaluator) at the same optimum, to 1e-7.
fn default_and_changed_multiple_shooting(
    name: &str,
    change: impl FnOnce(&mut trajbench_solvers::ald::AldSettings),
) -> (trajbench::solve::SolveReport, trajbench::solve::SolveReport) {
    use trajbench::ocp::TranscriptionKind;
    let mut p = common::bundled_problem(name);
    p.grid.transcription = TranscriptionKind::MultipleShooting;
    let default = common::solve_with(&p, SolverName::Ald);
    change(&mut p.solver.ald);
    let changed = common::solve_with(&p, SolverName::Ald);
    for r in [&default, &changed] {
        assert_eq!(r.status, Status::Converged, "{}", r.message);
    }
    assert!(
        common::rel(default.objective, changed.objective) <= 1e-7,
        "{} against {}",
        default.objective,
        changed.objective
    );
    (default, changed)
}

/// [`default_and_changed_multiple_shooting`], and the change took fewer
/// inner iterations.
fn changed_takes_fewer_inner_iterations(
    name: &str,
    change: impl FnOnce(&mut trajbench_solvers::ald::AldSettings),
) {
    let (default, changed) = default_and_changed_multiple_shooting(name, change);
    assert!(
        changed.iterations_inner < default.iterations_inner,
        "{name}: {} against {}",
        changed.iterations_inner,
        default.iterations_inner
    );
}

/// With the inequalities predicted from the step
/// (`newton_inequalities = "predicted"`), the multiple-shooting ALD on
/// pkm-line-uniform reaches the same optimum as with the point's active
/// set, a KKT point by the common evaluator, in fewer inner iterations
/// (the rows the step activates are in its model).
#[test]
fn predicted_inequalities_reach_the_same_optimum_in_fewer_iterations() {
    use trajbench_solvers::ald::NewtonInequalities;
    changed_takes_fewer_inner_iterations("pkm-line-uniform", |s| {
        s.newton_inequalities = NewtonInequalities::Predicted;
    });
}

/// With the Lagrangian's curvature reused after cut Newton steps
/// (`newton_curvature_reuse = 3`), the multiple-shooting ALD on
/// pkm-line-uniform reaches the same optimum, a KKT point by the common
/// evaluator, with fewer Hessian evaluations (75 against 126 when
/// written).
#[test]
fn reused_curvature_reaches_the_same_optimum_with_fewer_hessians() {
    let (fresh, reused) =
        default_and_changed_multiple_shooting("pkm-line-uniform", |s| s.newton_curvature_reuse = 3);
    assert!(
        reused.evaluations.hessian < fresh.evaluations.hessian,
        "{} against {}",
        reused.evaluations.hessian,
        fresh.evaluations.hessian
    );
}

/// With cut full Newton steps tried once more with their second-order
/// correction (`newton_second_order_correction = true`), the
/// multiple-shooting ALD on pkm-via reaches the same optimum, a KKT point by
/// the common evaluator, in fewer inner iterations (1 222 against 1 598
/// when written: the via rows' curvature no longer cuts those steps).
#[test]
fn corrected_newton_steps_reach_the_same_optimum_in_fewer_iterations() {
    changed_takes_fewer_inner_iterations("pkm-via", |s| {
        s.newton_second_order_correction = true;
    });
}

/// With the satisfied inequalities keeping their own penalty at a raise
/// (`penalty_rows = "violated"`), the multiple-shooting ALD on
/// pkm-line-uniform reaches the same optimum, a KKT point by the common
/// evaluator, in fewer inner iterations (75 against 119 when written: the
/// effort limits keep a small penalty while the defects' grows).
#[test]
fn raising_the_violated_rows_only_reaches_the_same_optimum_in_fewer_iterations() {
    use trajbench_solvers::ald::PenaltyRows;
    changed_takes_fewer_inner_iterations("pkm-line-uniform", |s| {
        s.penalty_rows = PenaltyRows::Violated;
    });
}
