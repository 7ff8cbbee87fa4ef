//! Multiple shooting describes the same problem as single shooting
//! (docs/formulation.md §2.1): at a rollout both take the same values; warm-started
//! at a solution of one, the other stays there; on the uniform grids both,
//! solved cold, reach the same optimum.

mod common;

use common::{bundled, bundled_problem, load, options, rel, solve_with};
use trajbench::ocp::{Problem, TranscriptionKind};
use trajbench::solve::{solve, solve_from, SolveReport};
use trajbench::suite::SolverName;
use trajbench::trajectory::Trajectory;
use trajbench::transcription::{
    convert, convert_multipliers, transcribe, Family, MultipleShooting, SingleShooting,
    Transcription,
};
use trajbench_solvers::ald::InnerDirection;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{Backend, Nlp, SolveOptions, Status, Tolerances};

fn with(problem: &Problem, kind: TranscriptionKind) -> Problem {
    let mut p = problem.clone();
    p.grid.transcription = kind;
    p
}

/// At the rollout of any controls the defects vanish and every other row,
/// the objective and the trajectory are those of single shooting.
#[test]
fn at_a_rollout_both_transcriptions_take_the_same_values() {
    for path in bundled() {
        let problem = load(&path);
        let ss = SingleShooting::new(&problem).unwrap();
        let ms = MultipleShooting::new(&problem).unwrap();
        let w = ss.initial_point();
        let wm = convert(&ss, &w, &ms).unwrap();
        assert_eq!(wm, ms.initial_point(), "{}", problem.name);
        assert_eq!(convert(&ms, &wm, &ss).unwrap(), w);
        assert!(rel(ss.objective(&w).unwrap(), ms.objective(&wm).unwrap()) <= 1e-14);

        let (ds, dm) = (ss.dims(), ms.dims());
        assert_eq!(ds.n_ineq, dm.n_ineq);
        assert!(dm.n_vars > ds.n_vars && dm.n_eq > ds.n_eq);
        let (mut cs, mut gs) = (vec![0.0; ds.n_eq], vec![0.0; ds.n_ineq]);
        let (mut cm, mut gm) = (vec![0.0; dm.n_eq], vec![0.0; dm.n_ineq]);
        ss.constraints(&w, &mut cs, &mut gs).unwrap();
        ms.constraints(&wm, &mut cm, &mut gm).unwrap();
        for (a, b) in gs.iter().zip(&gm) {
            assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{}", problem.name);
        }
        // The rows of single shooting come first, then the defects.
        let rows = Transcription::rows(&ms);
        for (r, (row, v)) in rows.eq.iter().zip(&cm).enumerate() {
            if row.family == Family::Defect {
                assert!(v.abs() <= 1e-12, "{}: defect row {r} = {v}", problem.name);
            } else {
                assert!((v - cs[r]).abs() <= 1e-12 * (1.0 + cs[r].abs()));
            }
        }
        let (ts, tm) = (
            Trajectory::of(&ss, &w).unwrap(),
            Trajectory::of(&ms, &wm).unwrap(),
        );
        assert_eq!(ts.t, tm.t);
        for (a, b) in ts.q.iter().flatten().zip(tm.q.iter().flatten()) {
            assert!((a - b).abs() <= 1e-12);
        }
    }
}

/// A state moved off the rollout shows as a defect at that sample and
/// nowhere else.
#[test]
fn a_state_off_the_rollout_is_a_defect_at_its_sample() {
    let problem = bundled_problem("serial3r-line");
    let ms = MultipleShooting::new(&problem).unwrap();
    let mut w = ms.initial_point();
    let col = ms.layout().x_col(7, 4).unwrap();
    w[col] += 0.25;
    let d = ms.dims();
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    ms.constraints(&w, &mut c, &mut g).unwrap();
    let rows = Transcription::rows(&ms);
    let off: Vec<_> = rows
        .eq
        .iter()
        .zip(&c)
        .filter(|(row, v)| row.family == Family::Defect && v.abs() > 1e-12)
        .map(|(row, v)| (row.sample, row.component, *v))
        .collect();
    // x_7 is the input of step 7: its defect and step 7's propagated state move.
    assert!(off.iter().any(|&(k, i, _)| (k, i) == (7, 4)), "{off:?}");
    assert!(off.iter().all(|&(k, _, _)| k == 7 || k == 8), "{off:?}");
}

/// Warm-started at a solution of one transcription — its point and its
/// multipliers, converted — the other stays there (objective within 1e-8
/// relative), both ways, on every bundled problem, with the ALD and the
/// SQP. The solution: the ALD's in single shooting with Newton inner
/// steps (L-BFGS does not reach these tolerances on every problem), to the
/// tolerances 1e-10 (primal) and 1e-8 (stationarity), so that the
/// comparison is not blurred by the first solve's own infeasibility (at
/// 1e-7 it moves the objective by 1e-7 relative on pkm-energy-only).
#[test]
fn warm_started_at_a_solution_the_other_transcription_stays_there() {
    let mut failures = Vec::new();
    for path in bundled() {
        let problem = load(&path);
        let opts = options(&problem);
        let tight = SolveOptions {
            tolerances: trajbench_solvers::Tolerances {
                primal: 1e-10,
                stationarity: 1e-8,
                complementarity: 1e-08,
                ..Default::default()
            },
            max_time: None,
        };
        let mut newton = problem.solver.ald.clone();
        newton.inner = InnerDirection::Newton;
        let cold = solve(&problem, &Backend::Ald(newton), &tight, &mut Silent).unwrap();
        assert_eq!(
            cold.status,
            Status::Converged,
            "{}: {}",
            problem.name,
            cold.message
        );
        let ss = transcribe(&with(&problem, TranscriptionKind::SingleShooting)).unwrap();
        let ms = transcribe(&with(&problem, TranscriptionKind::MultipleShooting)).unwrap();
        for solver in [SolverName::Ald, SolverName::Sqp] {
            let backend = solver.backend(&problem);
            let to_ms = convert(ss.as_ref(), &cold.w, ms.as_ref()).unwrap();
            let m_ms =
                convert_multipliers(ss.as_ref(), &cold.w, &cold.multipliers, ms.as_ref()).unwrap();
            let warm_ms = solve_from(
                ms.as_ref(),
                &to_ms,
                Some(&m_ms),
                &backend,
                &opts,
                &mut Silent,
            )
            .unwrap();
            let back = convert(ms.as_ref(), &warm_ms.w, ss.as_ref()).unwrap();
            let m_back =
                convert_multipliers(ms.as_ref(), &warm_ms.w, &warm_ms.multipliers, ss.as_ref())
                    .unwrap();
            let warm_ss = solve_from(
                ss.as_ref(),
                &back,
                Some(&m_back),
                &backend,
                &opts,
                &mut Silent,
            )
            .unwrap();
            for (what, r) in [("multiple", &warm_ms), ("back to single", &warm_ss)] {
                let e = rel(r.objective, cold.objective);
                if r.status != Status::Converged || e > 1e-8 {
                    failures.push(format!(
                        "{} → {what} ({solver}): {} after {} iterations, objective {:.12e} against {:.12e} (rel {e:.1e}): {}",
                        problem.name, r.status, r.iterations_outer, r.objective, cold.objective, r.message
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// The multipliers of a single-shooting KKT point, converted, make a KKT
/// point of multiple shooting: the defect multipliers are the adjoints.
#[test]
fn converted_multipliers_keep_a_kkt_point() {
    let problem = bundled_problem("serial3r-via");
    let opts = options(&problem);
    let cold = solve(
        &problem,
        &SolverName::Ald.backend(&problem),
        &opts,
        &mut Silent,
    )
    .unwrap();
    let ss = SingleShooting::new(&problem).unwrap();
    let ms = MultipleShooting::new(&problem).unwrap();
    let w = convert(&ss, &cold.w, &ms).unwrap();
    let m = convert_multipliers(&ss, &cold.w, &cold.multipliers, &ms).unwrap();
    let k_ss = trajbench_solvers::kkt::evaluate(&ss, &cold.w, &cold.multipliers).unwrap();
    let k_ms = trajbench_solvers::kkt::evaluate(&ms, &w, &m).unwrap();
    assert!(k_ss.stationarity <= 1e-6);
    assert!(
        k_ms.stationarity <= 1e-6 && k_ms.primal_infeasibility <= 1e-6,
        "{k_ms:?}"
    );
    // Without the defect multipliers it is no KKT point.
    let mut zero = m.clone();
    let rows = Transcription::rows(&ms);
    for (l, row) in zero.lambda.iter_mut().zip(&rows.eq) {
        if row.family == Family::Defect {
            *l = 0.0;
        }
    }
    let k_zero = trajbench_solvers::kkt::evaluate(&ms, &w, &zero).unwrap();
    assert!(k_zero.stationarity > 1e-3, "{k_zero:?}");
}

/// On the uniform grids, solved cold from the initial guess, both
/// transcriptions reach the same optimum with every backend that converges
/// on both — at least the ALD and the SQP on both problems. Each solve is
/// to 1e-9 and they must agree to 1e-8 (relative): within the default
/// tolerances (1e-6) a converged point may lie further from the optimum in
/// objective than 1e-6 (at 7bf1ac2 the ALD ended serial3r-line-uniform at
/// 1.3209951 with stationarity 2.7e-7 in single shooting, the optimum
/// being 1.3209915), so agreement at those tolerances says little.
#[test]
fn cold_solves_of_both_transcriptions_agree_on_the_uniform_grids() {
    for name in ["pkm-line-uniform", "serial3r-line-uniform"] {
        let problem = bundled_problem(name);
        let mut agreeing = Vec::new();
        for solver in [SolverName::Ald, SolverName::Sqp, SolverName::Penalty] {
            let run = |kind| -> SolveReport {
                let mut p = with(&problem, kind);
                p.tolerances = Tolerances {
                    primal: 1e-9,
                    stationarity: 1e-9,
                    complementarity: 1e-09,
                    ..Default::default()
                };
                solve_with(&p, solver)
            };
            let (s, m) = (
                run(TranscriptionKind::SingleShooting),
                run(TranscriptionKind::MultipleShooting),
            );
            assert_eq!(m.transcription, TranscriptionKind::MultipleShooting);
            if s.status == Status::Converged && m.status == Status::Converged {
                let e = rel(s.objective, m.objective);
                assert!(
                    e <= 1e-8,
                    "{name}, {solver}: {:.12e} (single) against {:.12e} (multiple)",
                    s.objective,
                    m.objective
                );
                agreeing.push(solver);
            }
        }
        let expected = [SolverName::Ald, SolverName::Sqp];
        assert!(
            expected.iter().all(|s| agreeing.contains(s)),
            "{name}: only {agreeing:?} converged on both transcriptions"
        );
    }
}

#[test]
fn the_variable_count_from_the_layouts_is_the_transcriptions_own() {
    for path in bundled() {
        for kind in [
            TranscriptionKind::SingleShooting,
            TranscriptionKind::MultipleShooting,
        ] {
            let mut p = load(&path);
            p.grid.transcription = kind;
            let built = transcribe(&p).unwrap().dims().n_vars;
            assert_eq!(
                trajbench::transcription::variable_count(&p),
                built,
                "{} {kind:?}",
                path.display()
            );
        }
    }
}

/// A point of a uniform grid converts to the variable grid of the same
/// problem and flies the same trajectory; a variable grid's point does not
/// convert to a uniform grid, and multipliers convert only between
/// transcriptions of one problem: those are errors that name both grids,
/// not a panic or a silently wrong point.
#[test]
fn conversions_across_time_grids_are_checked() {
    use trajbench::ocp::TimeGrid;
    let variable = bundled_problem("pkm-line");
    assert_eq!(variable.grid.time_grid, TimeGrid::Variable);
    let mut uniform = variable.clone();
    uniform.grid.time_grid = TimeGrid::Uniform;
    let (sv, su) = (
        SingleShooting::new(&variable).unwrap(),
        SingleShooting::new(&uniform).unwrap(),
    );
    let mu = MultipleShooting::new(&uniform).unwrap();

    let wu = su.initial_point();
    let wv = convert(&su, &wu, &sv).unwrap();
    assert_eq!(wv.len(), sv.dims().n_vars);
    let (xu, _) = su.samples(&wu).unwrap();
    let (xv, _) = sv.samples(&wv).unwrap();
    for (a, b) in xu.iter().zip(&xv) {
        assert!((a - b).abs() <= 1e-12 * (1.0 + a.abs()), "{a} vs {b}");
    }
    // Uniform to uniform across transcriptions still works.
    assert!(convert(&su, &wu, &mu).is_ok());

    let e = convert(&sv, &sv.initial_point(), &su)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("variable grid") && e.contains("uniform grid"),
        "{e}"
    );
    let m =
        trajbench_solvers::Multipliers::zeros(su.dims().n_vars, su.dims().n_eq, su.dims().n_ineq);
    let e = convert_multipliers(&su, &wu, &m, &sv)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("not the same problem") && e.contains("uniform grid, 30 steps"),
        "{e}"
    );
    assert!(convert_multipliers(&su, &wu, &m, &mu).is_ok());
}

/// The projected variant (ALDP) in multiple shooting projects the end and
/// via conditions only — the defects, the dynamics, stay in its augmented
/// Lagrangian, as single shooting's rollout satisfies them — and takes the
/// Hessian preconditioner where the plain variant would take Newton
/// directions. It converges on the via problems of both robots.
#[test]
fn the_projected_variant_projects_the_end_conditions_not_the_defects() {
    for name in ["pkm-via", "serial3r-via"] {
        let problem = with(&bundled_problem(name), TranscriptionKind::MultipleShooting);
        let ms = MultipleShooting::new(&problem).unwrap();
        let projected = ms.projected_equalities();
        for (row, &p) in ms.rows().eq.iter().zip(&projected) {
            assert_eq!(p, row.family != Family::Defect, "{name}: {:?}", row.family);
        }
        assert!(projected.iter().any(|&p| p) && !projected.iter().all(|&p| p));
        let ss = SingleShooting::new(&problem).unwrap();
        assert!(ss.projected_equalities().iter().all(|&p| p));

        let mut settings = problem.solver.ald.clone();
        settings.variant = trajbench_solvers::ald::Variant::Projected;
        assert_eq!(
            settings.inner_direction(&ms),
            InnerDirection::Preconditioned
        );
        let r = solve(
            &problem,
            &Backend::Ald(settings),
            &options(&problem),
            &mut Silent,
        )
        .unwrap();
        assert_eq!(r.status, Status::Converged, "{name}: {}", r.message);
        // What ran is the record's: the projected variant, preconditioned.
        let Backend::Ald(ran) = &r.settings else {
            panic!("{name}: not the ALD")
        };
        assert_eq!(ran.inner, InnerDirection::Preconditioned, "{name}");
    }
}
