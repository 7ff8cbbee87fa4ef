//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use trajbench::ocp::Problem;
use trajbench::solve::{solve, SolveReport};
use trajbench::suite::SolverName;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::SolveOptions;

/// The bundled problem files, sorted.
pub fn bundled() -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.sort();
    files
}

pub fn load(path: &Path) -> Problem {
    trajbench::problem::load(path).unwrap_or_else(|e| panic!("{e}"))
}

/// The path of the bundled problem file `name`.
pub fn bundled_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("problems")
        .join(format!("{name}.toml"))
}

pub fn bundled_problem(name: &str) -> Problem {
    load(&bundled_path(name))
}

/// Runs the `trajbench` binary with `args`.
pub fn trajbench<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args(args)
        .output()
        .unwrap()
}

/// Runs `trajbench` with `args` and asserts that it succeeded (the
/// arguments and its stderr in the message otherwise).
pub fn trajbench_ok<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    let out = trajbench(args);
    let shown: Vec<_> = args.iter().map(|a| a.as_ref().to_string_lossy()).collect();
    assert!(
        out.status.success(),
        "{shown:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// `p` solved by `solver`'s backend (the problem file's settings) from
/// its initial guess, with [`options`].
pub fn solve_with(p: &Problem, solver: SolverName) -> SolveReport {
    solve(p, &solver.backend(p), &options(p), &mut Silent).unwrap()
}

/// The relative difference `|a − b| / max(|a|, |b|)`.
pub fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-300)
}

/// A reference file of `tests/data/reference/` (JSON).
pub fn reference(name: &str) -> serde_json::Value {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/reference")
        .join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// A JSON array of numbers.
pub fn floats(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .unwrap_or_else(|| panic!("not an array: {v}"))
        .iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

/// One figure of every outer iteration of a JSON solve record's history
/// (`"penalty"`, `"stationarity"`, …).
pub fn history(record: &serde_json::Value, key: &str) -> Vec<f64> {
    record["history"]
        .as_array()
        .unwrap_or_else(|| panic!("no history: {record}"))
        .iter()
        .map(|h| h[key].as_f64().unwrap_or_else(|| panic!("{key} of {h}")))
        .collect()
}

/// The solve options of `p`: its own tolerances, no wall-time limit.
pub fn options(p: &Problem) -> SolveOptions {
    SolveOptions {
        tolerances: p.tolerances,
        max_time: None,
    }
}

/// Whether IPOPT's library can be loaded here. Where it cannot, the IPOPT
/// tests pass with a note on stderr (the README's test command works on a
/// machine without it), unless `TRAJBENCH_REQUIRE_IPOPT` is set, as CI
/// sets it: then they fail.
pub fn have_ipopt() -> bool {
    match trajbench_solvers::ipopt::available() {
        Ok(()) => true,
        Err(e) if std::env::var_os("TRAJBENCH_REQUIRE_IPOPT").is_some() => panic!("{e}"),
        Err(e) => {
            eprintln!("IPOPT test skipped: {e}");
            false
        }
    }
}

/// The arguments of a one-run bench of `problems` by `solvers` into `out`.
pub fn bench_args(problems: &[&Path], solvers: &str, out: &Path) -> Vec<String> {
    let mut args = vec!["bench".to_string()];
    args.extend(problems.iter().map(|p| p.display().to_string()));
    for a in ["--solvers", solvers, "--repeat", "1", "--out"] {
        args.push(a.to_string());
    }
    args.push(out.display().to_string());
    args
}

/// `trajbench nefumop train DATA --out MODEL` with `extra` arguments.
pub fn train(data: &Path, model: &Path, extra: &[&str]) -> Output {
    let (data, model) = (data.display().to_string(), model.display().to_string());
    let mut args = vec!["nefumop", "train", data.as_str(), "--out", model.as_str()];
    args.extend_from_slice(extra);
    trajbench(&args)
}

/// Copies the folder `from` to `to`, recursively.
pub fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for e in std::fs::read_dir(from).unwrap() {
        let e = e.unwrap();
        let target = to.join(e.file_name());
        if e.file_type().unwrap().is_dir() {
            copy_dir(&e.path(), &target);
        } else {
            std::fs::copy(e.path(), &target).unwrap();
        }
    }
}
