//! `trajbench report` re-checks every saved run before it prints it: an
//! edited record, a record filed under another problem or backend, a
//! record of another robot, or a manifest key that leads out of the folder
//! is refused with an error that names the file, and nothing panics.

mod common;

use std::path::Path;

use common::{bench_args, bundled_path, trajbench, trajbench_ok};
use serde_json::Value;

/// A one-run bench of pkm-line-n10 and serial3r-line-uniform by the ALD
/// and the SQP, in `dir/bench`.
fn bench(dir: &Path) -> std::path::PathBuf {
    let out = dir.join("bench");
    let (a, b) = (
        bundled_path("pkm-line-n10"),
        bundled_path("serial3r-line-uniform"),
    );
    trajbench_ok(&bench_args(&[&a, &b], "ald,sqp", &out));
    out
}

fn read(path: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn write(path: &Path, v: &Value) {
    std::fs::write(path, serde_json::to_string_pretty(v).unwrap()).unwrap();
}

/// `report` on `out` fails (exit 1, no panic) with an error that contains
/// `what`.
fn refused(out: &Path, what: &str) {
    let o = trajbench(&["report", out.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains(what), "expected {what:?} in: {err}");
}

#[test]
fn edited_or_misfiled_records_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = bench(dir.path());
    let run = out.join("runs/pkm-line-n10/ald-1.json");
    let original = read(&run);
    let sqp = read(&out.join("runs/pkm-line-n10/sqp-1.json"));
    let other_robot = read(&out.join("runs/serial3r-line-uniform/ald-1.json"));
    trajbench_ok(&["report", out.to_str().unwrap()]);

    // An edited objective.
    let mut v = original.clone();
    v["kkt"]["objective"] = Value::from(v["kkt"]["objective"].as_f64().unwrap() * 0.9);
    write(&run, &v);
    refused(&out, "objective is stored as");
    // An edited status.
    let mut v = original.clone();
    v["status"] = Value::from("max_time");
    write(&run, &v);
    refused(&out, "the common evaluator finds it converged");
    // A moved point.
    let mut v = original.clone();
    v["w"][0] = Value::from(v["w"][0].as_f64().unwrap() + 0.1);
    write(&run, &v);
    refused(&out, "ald-1.json");
    // The SQP's record filed as the ALD's.
    write(&run, &sqp);
    refused(&out, "a record of backend \"sqp\"");
    // A record of the other robot: refused by its sizes, not a panic.
    write(&run, &other_robot);
    refused(&out, "entries, the problem copy's NLP");
    // A record that names another problem.
    let mut v = original.clone();
    v["problem"] = Value::from("pkm-line");
    write(&run, &v);
    refused(&out, "a record of problem \"pkm-line\"");

    write(&run, &original);
    trajbench_ok(&["report", out.to_str().unwrap()]);
}

#[test]
fn an_edited_problem_copy_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = bench(dir.path());
    let copy = out.join("problems/pkm-line-n10.toml");
    let text = std::fs::read_to_string(&copy).unwrap();
    assert!(text.contains("steps = 10"), "{text}");
    std::fs::write(&copy, text.replace("steps = 10", "steps = 12")).unwrap();
    refused(&out, "entries, the problem copy's NLP");
}

#[test]
fn a_manifest_key_that_leaves_the_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let out = bench(dir.path());
    let manifest = out.join("manifest.json");
    let mut m = read(&manifest);
    m["problems"][0]["key"] = Value::from("../../ESC");
    write(&manifest, &m);
    refused(&out, "is not a file stem");
    assert!(!dir.path().join("ESC").exists());
}
