//! `trajbench check` on the bundled problems: the figures docs/formulation.md §6
//! predicts for the initial guesses.

mod common;

use std::process::Command;

use serde_json::Value;

fn check_json(name: &str) -> Value {
    let path = format!("{}/problems/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args(["check", "--json", &path])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn serial_line_guess_is_the_thesis_cycloid_just_below_the_joint_1_limit() {
    let r = check_json("serial3r-line");
    let g = &r["initial_guess"];
    assert!(
        (f(&g["total_time"]) - 1.945).abs() < 2e-3,
        "{}",
        g["total_time"]
    );
    let peak = &g["peak_effort_ratio"];
    assert!((f(&peak[0]) - 0.976).abs() < 3e-3, "{peak}");
    assert!(f(&peak[0]) < 1.0);
    // 10.0 and 1.0 N m of 25 and 20.
    assert!(
        (f(&peak[1]) * 25.0 - 10.0).abs() < 0.2 && (f(&peak[2]) * 20.0 - 1.0).abs() < 0.2,
        "{peak}"
    );
    assert_eq!(r["n_variables"], 120);
    for key in ["problem", "n_equalities", "n_inequalities"] {
        assert!(!r[key].is_null(), "{key}");
    }
    for key in ["objective", "energy", "max_violation"] {
        assert!(g[key].as_f64().is_some(), "{key}");
    }
}

#[test]
fn heavy_arm_guess_breaks_the_joint_1_limit() {
    let g = &check_json("serial3r-heavy")["initial_guess"];
    let p0 = f(&g["peak_effort_ratio"][0]);
    assert!((p0 - 1.10).abs() < 0.01, "{p0}");
}

#[test]
fn parallel_line_guess_is_the_thesis_trapezoid() {
    let g = &check_json("pkm-line")["initial_guess"];
    assert!(
        (f(&g["total_time"]) - 7.716).abs() < 1e-3,
        "{}",
        g["total_time"]
    );
    for j in 0..2 {
        let p = f(&g["peak_effort_ratio"][j]);
        assert!((p - 0.59).abs() < 0.01, "slider {j}: {p}");
    }
}

#[test]
fn n10_guess_is_clipped_to_h_max_and_stops_short() {
    let g = &check_json("pkm-line-n10")["initial_guess"];
    assert!((f(&g["total_time"]) - 7.0).abs() < 1e-12);
    assert!(f(&g["max_violation"]) > 1e-2);
}

#[test]
fn every_bundled_problem_passes_check() {
    for path in common::bundled() {
        let name = path.file_stem().unwrap().to_str().unwrap().to_string();
        let r = check_json(&name);
        assert_eq!(r["problem"], name.as_str());
        // The objective it prints is the NLP's at the initial guess.
        let p = common::load(&path);
        let nlp = trajbench::transcription::transcribe(&p).unwrap();
        let f0 = nlp.objective(&nlp.initial_point()).unwrap();
        assert_eq!(f(&r["initial_guess"]["objective"]), f0, "{name}");
    }
}

#[test]
fn a_missing_file_is_reported_not_a_panic() {
    let out = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args(["check", "/nonexistent/problem.toml"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(3));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("/nonexistent/problem.toml") && err.contains("cannot read"),
        "{err}"
    );
}
