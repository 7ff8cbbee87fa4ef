//! `--set KEY=VALUE` on `check`, `solve` and `bench`: the field reaches
//! the solve, a mistake in it names the `--set`, a mistake elsewhere keeps
//! its line in the file, and a bench folder keeps the problem as solved.

mod common;

use common::{bundled_path, trajbench, trajbench_ok};
use serde_json::Value;

fn path(name: &str) -> String {
    bundled_path(name).display().to_string()
}

fn stderr(out: &std::process::Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn a_set_field_reaches_check_and_solve() {
    let p = path("pkm-line-uniform");
    let check: Value = serde_json::from_slice(
        &trajbench_ok(&["check", &p, "--json", "--set", "grid.steps=40"]).stdout,
    )
    .unwrap();
    // Two accelerations per step; a uniform grid has one step length.
    assert_eq!(check["steps"], 40);
    assert_eq!(check["overrides"], serde_json::json!(["grid.steps=40"]));
    assert_eq!(check["n_variables"], 81);

    let solve = |extra: &[&str]| -> Value {
        let mut args = vec!["solve", &p, "--json"];
        args.extend_from_slice(extra);
        serde_json::from_slice(&trajbench_ok(&args).stdout).unwrap()
    };
    let default = solve(&[]);
    let set = solve(&["--set", "solver.ald.schedule.initial_penalty=300"]);
    let schedule = &set["settings"]["ald"]["schedule"];
    assert_eq!(schedule["initial_penalty"], 300.0, "{}", set["settings"]);
    assert_eq!(set["history"][0]["penalty"], 300.0);
    assert_eq!(default["history"][0]["penalty"], 30.0);
    assert_eq!(set["status"], "converged");
    assert_eq!(
        set["overrides"],
        serde_json::json!(["solver.ald.schedule.initial_penalty=300"])
    );
    assert!(default.get("overrides").is_none());
    // A schedule field replaces the preset's, the others stay the preset's:
    // the thesis's penalty factor of 100 from a penalty of 3.
    let thesis = solve(&[
        "--preset",
        "thesis",
        "--set",
        "solver.ald.schedule.initial_penalty=3",
    ]);
    let penalties = common::history(&thesis, "penalty");
    assert_eq!(penalties[0], 3.0);
    assert_eq!(penalties[1], 300.0, "{penalties:?}");
    // The summary says which schedule ran.
    let summary = trajbench_ok(&[
        "solve",
        &p,
        "--preset",
        "thesis",
        "--set",
        "solver.ald.schedule.initial_penalty=3",
    ]);
    let first = String::from_utf8_lossy(&summary.stdout);
    assert!(
        first.contains("(plain, thesis schedule with initial_penalty = 3, "),
        "{first}"
    );
    assert!(first.contains("\nset          solver.ald.schedule.initial_penalty=3\n"));
    // A later `--set` of the same field wins.
    let twice = solve(&[
        "--set",
        "solver.ald.lbfgs_memory=3",
        "--set",
        "solver.ald.lbfgs_memory=7",
    ]);
    assert_eq!(twice["settings"]["ald"]["lbfgs_memory"], 7);
}

#[test]
fn a_mistake_in_a_set_field_names_the_set_and_exits_3() {
    let p = path("pkm-line");
    for (set, field, reason) in [
        (
            "solver.ald.schedule.initial_penalty=-1",
            "solver.ald.schedule.initial_penalty",
            "must be finite and > 0",
        ),
        ("grid.steps=many", "grid.steps", "expected usize"),
        (
            "solver.ald.initial_penalty=300",
            "solver.ald.initial_penalty",
            "unknown field",
        ),
        (
            "grid.steps.max=3",
            "grid.steps.max",
            "`grid.steps` is a value in the file, not a table",
        ),
        // A misspelt table, which the `--set` made.
        (
            "solver.aldd.polish=false",
            "solver.aldd",
            "unknown field `aldd`",
        ),
        (
            "solvers.ald.polish=false",
            "solvers.ald",
            "unknown field `solvers`",
        ),
    ] {
        let out = trajbench(&["check", &p, "--set", set]);
        assert_eq!(out.status.code(), Some(3), "{set}");
        let e = stderr(&out);
        let line = e.lines().next().unwrap_or_default();
        assert!(
            line.starts_with(&format!("{p}: {field}: ")),
            "{set}: no line number expected, the field first: {e}"
        );
        assert!(line.contains(reason), "{set}: {e}");
        assert!(line.ends_with(&format!("(given by --set {set})")), "{e}");
    }
}

#[test]
fn malformed_set_arguments_are_usage_errors() {
    let p = path("pkm-line");
    for (set, reason) in [
        ("grid.steps", "has no `=`"),
        ("limits.effort_max[1]=3", "set whole"),
        ("grid..steps=3", "is not a key"),
        ("grid.steps=", "gives no value"),
    ] {
        let out = trajbench(&["check", &p, "--set", set]);
        assert_eq!(out.status.code(), Some(2), "{set}");
        assert!(stderr(&out).contains(reason), "{set}: {}", stderr(&out));
    }
}

#[test]
fn a_mistake_elsewhere_keeps_its_line_in_the_file() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/bad_inputs");
    // `[grid]` comes before the mistakes' tables, and the new key goes in
    // it: the text read has them a line lower than the file.
    for (file, place) in [
        (
            "negative-accel-limit.toml",
            ":34:26: limits.acceleration_max[1]: must be > 0",
        ),
        (
            "unknown-convexification.toml",
            ":54:19: solver.sqp.convexification: unknown variant `mirror`",
        ),
    ] {
        let f = dir.join(file).display().to_string();
        let plain = stderr(&trajbench(&["check", &f]));
        let out = trajbench(&["check", &f, "--set", "grid.time_grid=uniform"]);
        assert_eq!(out.status.code(), Some(3));
        let set = stderr(&out);
        assert!(plain.starts_with(&format!("{f}{place}")), "{plain}");
        assert!(set.starts_with(&format!("{f}{place}")), "{set}");
    }
    // A `--set` can also mend a file.
    let f = dir.join("unknown-transcription.toml").display().to_string();
    assert_eq!(trajbench(&["check", &f]).status.code(), Some(3));
    trajbench_ok(&["check", &f, "--set", "grid.transcription=multiple-shooting"]);
}

#[test]
fn a_bench_folder_keeps_the_problem_with_its_set_fields() {
    let out = std::env::temp_dir().join(format!("trajbench-set-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&out);
    let dir = out.display().to_string();
    let p = path("pkm-line-uniform");
    trajbench_ok(&[
        "bench",
        &p,
        "--solvers",
        "ald",
        "--repeat",
        "1",
        "--out",
        &dir,
        "--set",
        "solver.ald.polish=false",
        "--set",
        "tolerances.primal=1e-5",
    ]);
    let copy = trajbench::problem::load(&out.join("problems/pkm-line-uniform.toml")).unwrap();
    assert!(!copy.solver.ald.polish);
    assert_eq!(copy.tolerances.primal, 1e-5);
    let run: Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("runs/pkm-line-uniform/ald-1.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(run["settings"]["ald"]["polish"], false, "{run}");
    // The report rebuilds from the folder alone.
    trajbench_ok(&["report", &dir]);
    std::fs::remove_dir_all(&out).unwrap();
}
