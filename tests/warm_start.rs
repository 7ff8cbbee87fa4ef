//! `trajbench solve --warm-start`: a saved record starts a solve on its
//! trajectory, with its multipliers when it is of the same problem, and a
//! record that cannot start it is refused with a message that says why.

mod common;

use std::path::{Path, PathBuf};

use common::{solve_with, trajbench, trajbench_ok};
use trajbench::ocp::{Problem, TranscriptionKind};
use trajbench::solve::{solve_from, SolveReport};
use trajbench::suite::{RunOutcome, SolverName};
use trajbench::transcription::transcribe;
use trajbench::warm::{start_from, warm_start, WarmStart, WarmStartError};
use trajbench_solvers::observer::Silent;
use trajbench_solvers::Status;

fn cold(p: &Problem) -> SolveReport {
    solve_with(p, SolverName::Ald)
}

fn save(dir: &Path, name: &str, json: &str) -> PathBuf {
    let path = dir.join(name);
    std::fs::write(&path, json).unwrap();
    path
}

fn save_report(dir: &Path, r: &SolveReport) -> PathBuf {
    save(
        dir,
        &format!("{}.json", r.problem),
        &serde_json::to_string_pretty(r).unwrap(),
    )
}

fn start(path: &Path, p: &Problem) -> Result<WarmStart, WarmStartError> {
    warm_start(path, transcribe(p).unwrap().as_ref())
}

fn solve_warm(p: &Problem, start: &WarmStart) -> SolveReport {
    let nlp = transcribe(p).unwrap();
    let backend = SolverName::Ald.backend(p);
    let opts = common::options(p);
    solve_from(
        nlp.as_ref(),
        &start.w,
        start.multipliers.as_ref(),
        &backend,
        &opts,
        &mut Silent,
    )
    .unwrap()
}

#[test]
fn a_solve_started_from_its_own_record_converges_at_once_to_the_same_point() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["pkm-line-uniform", "pkm-line"] {
        let p = common::bundled_problem(name);
        let first = cold(&p);
        assert_eq!(first.status, Status::Converged, "{name}");
        let path = save_report(dir.path(), &first);
        let s = start(&path, &p).unwrap();
        assert_eq!(s.w, first.w, "{name}: the point is the record's own");
        assert!(s.multipliers.is_some(), "{name}: {:?}", s.notes);
        assert!(s.notes.is_empty(), "{name}: {:?}", s.notes);
        let again = solve_warm(&p, &s);
        assert_eq!(again.status, Status::Converged, "{name}: {}", again.message);
        // From cold, hundreds of inner iterations (pkm-line: 620).
        assert!(
            again.iterations_inner <= 5,
            "{name}: {} inner iterations from the solution (cold: {})",
            again.iterations_inner,
            first.iterations_inner
        );
        // The same local solution, each within the solve's tolerances (1e-6
        // scaled): pkm-line moves by about 1e-9 of its objective.
        assert!(
            (again.objective - first.objective).abs() <= 1e-7 * first.objective.abs(),
            "{name}: {} against {}",
            again.objective,
            first.objective
        );
    }
}

#[test]
fn a_single_shooting_record_starts_multiple_shooting_on_its_states_and_multipliers() {
    let dir = tempfile::tempdir().unwrap();
    let p = common::bundled_problem("pkm-line-uniform");
    let first = cold(&p);
    let path = save_report(dir.path(), &first);
    let mut ms = p.clone();
    ms.grid.transcription = TranscriptionKind::MultipleShooting;
    let s = start(&path, &ms).unwrap();
    let nlp = transcribe(&ms).unwrap();
    let (states, _) = nlp.samples(&s.w).unwrap();
    let n = p.robot.dof();
    for (k, (q, qd)) in first
        .trajectory
        .q
        .iter()
        .zip(&first.trajectory.qd)
        .enumerate()
    {
        let x = &states[k * 2 * n..(k + 1) * 2 * n];
        assert_eq!(&x[..n], &q[..], "q at sample {k}");
        assert_eq!(&x[n..], &qd[..], "q̇ at sample {k}");
    }
    assert!(s.multipliers.is_some(), "{:?}", s.notes);
    let again = solve_warm(&ms, &s);
    assert_eq!(again.status, Status::Converged, "{}", again.message);
    assert!(again.iterations_inner <= 5, "{}", again.iterations_inner);
}

#[test]
fn a_record_of_another_problem_gives_its_controls_but_not_its_multipliers() {
    let dir = tempfile::tempdir().unwrap();
    let uniform = cold(&common::bundled_problem("serial3r-line-uniform"));
    let path = save_report(dir.path(), &uniform);
    let p = common::bundled_problem("serial3r-line");
    let s = start(&path, &p).unwrap();
    assert!(s.multipliers.is_none());
    assert!(
        s.notes.iter().any(|n| n.contains("serial3r-line-uniform")),
        "{:?}",
        s.notes
    );
    let nlp = transcribe(&p).unwrap();
    let c = nlp.controls(&s.w);
    assert_eq!(c.v, uniform.trajectory.v.concat());
    assert_eq!(c.h, uniform.trajectory.h);
    let solved = solve_warm(&p, &s);
    assert_eq!(solved.status, Status::Converged, "{}", solved.message);
}

fn refusal(path: &Path, p: &Problem) -> String {
    match start(path, p) {
        Ok(_) => panic!("{} started {}", path.display(), p.name),
        Err(e) => e.to_string(),
    }
}

#[test]
fn a_record_that_cannot_start_the_problem_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let variable = cold(&common::bundled_problem("pkm-line"));
    let path = save_report(dir.path(), &variable);

    let uniform = common::bundled_problem("pkm-line-uniform");
    let e = refusal(&path, &uniform);
    assert!(
        e.contains("step lengths range") && e.contains("uniform"),
        "{e}"
    );

    let arm = common::bundled_problem("serial3r-line");
    let e = refusal(&path, &arm);
    assert!(e.contains("2 joints") && e.contains("3 joints"), "{e}");

    // JSON has no NaN (serde writes null, which a record refuses as
    // malformed), but a record built in code may hold one.
    let mut holed = variable.clone();
    holed.trajectory.h[3] = f64::NAN;
    let pkm = transcribe(&common::bundled_problem("pkm-line")).unwrap();
    let e = start_from(&holed, pkm.as_ref()).unwrap_err();
    assert!(e.contains("non-finite"), "{e}");

    let failed = RunOutcome::Failed {
        error: "the problem could not be transcribed".into(),
    };
    let failed = save(
        dir.path(),
        "failed.json",
        &serde_json::to_string(&failed).unwrap(),
    );
    let e = refusal(&failed, &uniform);
    assert!(
        e.contains("failed") && e.contains("could not be transcribed"),
        "{e}"
    );

    let broken = save(dir.path(), "broken.json", "{\n  \"problem\": 1\n");
    let e = refusal(&broken, &uniform);
    assert!(e.contains("broken.json:2:"), "{e}");

    // A record without its trajectory: the error names the missing field.
    let mut record: serde_json::Value = serde_json::to_value(&variable).unwrap();
    record.as_object_mut().unwrap().remove("trajectory");
    let cut = save(dir.path(), "cut.json", &record.to_string());
    let e = refusal(&cut, &uniform);
    assert!(
        e.contains("cut.json:1:") && e.contains("`trajectory`"),
        "{e}"
    );

    let e = refusal(&dir.path().join("absent.json"), &uniform);
    assert!(e.contains("absent.json"), "{e}");
}

#[test]
fn the_cli_solves_from_a_record_and_fails_with_the_reason_on_a_bad_one() {
    let dir = tempfile::tempdir().unwrap();
    let problem = |name: &str| common::bundled_path(name).to_str().unwrap().to_string();
    let record = dir.path().join("record.json");
    trajbench_ok(&[
        "solve",
        &problem("pkm-line-uniform"),
        "--out",
        record.to_str().unwrap(),
    ]);
    let out = trajbench_ok(&[
        "solve",
        &problem("pkm-line-uniform"),
        "--warm-start",
        record.to_str().unwrap(),
        "--json",
    ]);
    let r: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(r["status"], "converged");
    assert!(
        r["iterations_inner"].as_u64().unwrap() <= 5,
        "{}",
        r["iterations_inner"]
    );

    let out = trajbench(&[
        "solve",
        &problem("serial3r-line"),
        "--warm-start",
        record.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("record.json") && err.contains("joints"),
        "{err}"
    );
}

/// Grid continuation: a variable grid started from the same problem's
/// uniform-grid solution and multipliers converges, and its record says
/// what the first solve took; the conversion refuses other problems.
#[test]
fn grid_continuation_starts_the_variable_grid_from_the_uniform_one() {
    let p = common::bundled_problem("pkm-line-n10");
    let backend = trajbench::suite::SolverName::Ald.backend(&p);
    let r = trajbench::solve::solve_by_grid_continuation(
        &p,
        &backend,
        &common::options(&p),
        &mut trajbench_solvers::observer::Silent,
    )
    .unwrap();
    assert_eq!(
        r.status,
        trajbench_solvers::Status::Converged,
        "{}",
        r.message
    );
    assert!(
        r.message
            .contains("grid continuation: the uniform grid first (converged"),
        "{}",
        r.message
    );
    // The second solve continues at the penalty the first ended with.
    let mut uniform = p.clone();
    uniform.grid.time_grid = trajbench::ocp::TimeGrid::Uniform;
    let first = common::solve_with(&uniform, trajbench::suite::SolverName::Ald);
    let trajbench_solvers::Backend::Ald(ran) = &r.settings else {
        panic!("{:?}", r.settings)
    };
    let ended = first.history.last().and_then(|h| h.penalty);
    assert!(ended.is_some());
    assert_eq!(ran.schedule.as_ref().and_then(|s| s.initial_penalty), ended);
    let cold = common::solve_with(&p, trajbench::suite::SolverName::Ald);
    assert!(
        common::rel(r.objective, cold.objective) < 1e-4,
        "{} against {}",
        r.objective,
        cold.objective
    );

    let (u, v) = (
        trajbench::transcription::transcribe(&uniform).unwrap(),
        trajbench::transcription::transcribe(&common::bundled_problem("pkm-line")).unwrap(),
    );
    let w = u.initial_point();
    let d = u.dims();
    let m = trajbench_solvers::Multipliers::zeros(d.n_vars, d.n_eq, d.n_ineq);
    let e =
        trajbench::transcription::uniform_to_variable_multipliers(u.as_ref(), &w, &m, v.as_ref())
            .unwrap_err();
    assert!(e.to_string().contains("grid continuation"), "{e}");
}
