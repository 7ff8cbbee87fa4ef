//! The IPOPT backend on the bundled problems, through the library and the
//! CLI. Each test but the missing-library one and the refusals of
//! `ipopt-ms` needs IPOPT's shared library (see `common::have_ipopt`).

mod common;

use common::{
    bench_args, bundled_path, bundled_problem, have_ipopt, rel, solve_with, trajbench, trajbench_ok,
};
use trajbench::ocp::TranscriptionKind;
use trajbench::solve::solve;
use trajbench::suite::SolverName;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{SolveOptions, Status, Tolerances};

/// On the uniform grids, whose optimum is unique, IPOPT reaches the
/// optimum that the ALD and the SQP reach, in both transcriptions, when
/// every backend is held to tight tolerances (at the bundled 1e-6 a
/// converged point may sit 1e-8 off the optimum, its rows violated by up
/// to 1e-6); IPOPT's stopping tests follow the problem's.
#[test]
fn on_the_uniform_grids_ipopt_reaches_the_other_backends_optimum() {
    if !have_ipopt() {
        return;
    }
    for name in ["pkm-line-uniform", "serial3r-line-uniform"] {
        for kind in [
            TranscriptionKind::SingleShooting,
            TranscriptionKind::MultipleShooting,
        ] {
            let mut p = bundled_problem(name);
            p.grid.transcription = kind;
            let default = solve_with(&p, SolverName::Ipopt);
            assert_eq!(
                default.status,
                Status::Converged,
                "{name} {kind:?}: {}",
                default.message
            );
            assert!(default
                .library
                .as_deref()
                .is_some_and(|l| l.starts_with("IPOPT 3")));
            p.tolerances = Tolerances {
                primal: 1e-10,
                stationarity: 1e-9,
                complementarity: 1e-09,
                ..Default::default()
            };
            let ipopt = solve_with(&p, SolverName::Ipopt);
            assert_eq!(
                ipopt.status,
                Status::Converged,
                "{name} {kind:?}: {}",
                ipopt.message
            );
            for other in [SolverName::Ald, SolverName::Sqp] {
                let r = solve_with(&p, other);
                assert_eq!(
                    r.status,
                    Status::Converged,
                    "{name} {kind:?} {other}: {}",
                    r.message
                );
                let d = rel(r.objective, ipopt.objective);
                assert!(
                    d <= 1e-8,
                    "{name} {kind:?}: {other} {} against IPOPT {} ({d:.1e})",
                    r.objective,
                    ipopt.objective
                );
            }
        }
    }
}

#[test]
fn a_time_limit_of_50_ms_on_pkm_line_ends_the_solve_within_200_ms() {
    if !have_ipopt() {
        return;
    }
    let p = bundled_problem("pkm-line");
    let options = SolveOptions {
        max_time: Some(std::time::Duration::from_millis(50)),
        ..common::options(&p)
    };
    let r = solve(&p, &SolverName::Ipopt.backend(&p), &options, &mut Silent).unwrap();
    assert_eq!(r.status, Status::MaxTime, "{}", r.message);
    // The solve's own time, from when it held the library: the other tests
    // of this file may hold IPOPT's lock when it starts.
    let own = r.timings.get(trajbench_solvers::Phase::Total);
    assert!(own < 0.2, "{own} s");
}

#[test]
fn a_missing_library_stops_the_command_with_the_install_message() {
    let problem = bundled_path("pkm-line-uniform");
    let dir = tempfile::tempdir().unwrap();
    let bench = dir.path().join("bench");
    for args in [
        vec!["solve", problem.to_str().unwrap(), "--solver", "ipopt"],
        vec![
            "bench",
            problem.to_str().unwrap(),
            "--solvers",
            "ald,ipopt",
            "--out",
            bench.to_str().unwrap(),
        ],
    ] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args(&args)
            .env("TRAJBENCH_IPOPT_LIBRARY", "/no/such/libipopt.so")
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("coinor-libipopt-dev"), "{err}");
        assert!(
            out.stdout.is_empty(),
            "nothing was solved: {:?}",
            out.stdout
        );
        assert!(!bench.exists());
    }
}

/// `dataset` solves in parallel; IPOPT's solves are serialized by its
/// lock, so two threads give the same data as one.
#[test]
fn dataset_with_ipopt_on_two_threads_equals_one_thread() {
    if !have_ipopt() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let problem = bundled_path("pkm-line-n10");
    let mut csv = Vec::new();
    for threads in ["1", "2"] {
        let out = dir.path().join(format!("data-{threads}.csv"));
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args([
                "dataset",
                problem.to_str().unwrap(),
                "--tasks",
                "6",
                "--seed",
                "5",
            ])
            .args(["--solver", "ipopt", "--out", out.to_str().unwrap()])
            .env("RAYON_NUM_THREADS", threads)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(&format!("on {threads} threads")), "{err}");
        assert!(err.contains("6 solved"), "{err}");
        csv.push(std::fs::read_to_string(&out).unwrap());
    }
    assert_eq!(csv[0], csv[1]);
    assert!(csv[0].lines().count() > 6);
}

/// `solve --solver ipopt` prints the summary and nothing of IPOPT's own,
/// and its JSON record names the library.
#[test]
fn the_cli_solves_with_ipopt_and_records_its_version() {
    if !have_ipopt() {
        return;
    }
    let problem = bundled_path("pkm-line-uniform");
    let out = trajbench_ok(&[
        "solve",
        problem.to_str().unwrap(),
        "--solver",
        "ipopt",
        "--json",
    ]);
    let record: serde_json::Value =
        serde_json::from_slice(&out.stdout).expect("only JSON on stdout");
    assert_eq!(record["status"], "converged");
    assert!(record["library"].as_str().unwrap().starts_with("IPOPT 3"));
    assert!(record["history"][1]["barrier"].as_f64().is_some());
    let bad = trajbench(&[
        "solve",
        problem.to_str().unwrap(),
        "--solver",
        "ipopt",
        "--set",
        "solver.ipopt.tol=-1",
    ]);
    assert_eq!(bad.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("solver.ipopt.tol"));
}

/// `bench --solvers ald,ipopt,ipopt-ms` runs IPOPT in the file's
/// transcription and in multiple shooting beside the ALD; the report reads
/// every ratio against the faster of the two, and a run filed under the
/// other IPOPT entry is refused when the report is rebuilt.
#[test]
fn a_bench_reads_its_ratios_against_ipopt_in_its_faster_transcription() {
    if !have_ipopt() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let problem = bundled_path("pkm-line-n10");
    trajbench_ok(&bench_args(&[&problem], "ald,ipopt,ipopt-ms", &out));
    let runs = out.join("runs").join("pkm-line-n10");
    let record = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(runs.join(name)).unwrap()).unwrap()
    };
    let (ss, ms) = (record("ipopt-1.json"), record("ipopt-ms-1.json"));
    assert_eq!(ss["transcription"], "single-shooting");
    assert_eq!(ms["transcription"], "multiple-shooting");
    assert_eq!(record("ald-1.json")["transcription"], "single-shooting");
    for r in [&ss, &ms] {
        assert_eq!(r["status"], "converged", "{}", r["message"]);
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains("the faster of `ipopt` and `ipopt-ms`"),
        "{report}"
    );
    assert!(
        report.contains("(ipopt-ms in multiple-shooting)"),
        "{report}"
    );
    // and beside it the ratios to IPOPT in the file's transcription
    let same = report
        .lines()
        .find(|l| l.starts_with("| pkm-line-n10 |"))
        .expect("the table against ipopt in the file's transcription");
    let ms_over_ss = same.split('|').map(str::trim).nth(3).unwrap();
    // The faster IPOPT entry's ratio is 1 and the other's at least 1.
    let (t_ss, t_ms) = (
        ss["wall_time_s"].as_f64().unwrap(),
        ms["wall_time_s"].as_f64().unwrap(),
    );
    let row = report
        .lines()
        .find(|l| l.starts_with("| [pkm-line-n10]"))
        .unwrap();
    let (faster, slower) = if t_ss <= t_ms {
        ("ipopt", "ipopt-ms")
    } else {
        ("ipopt-ms", "ipopt")
    };
    let cells: Vec<&str> = row.split('|').map(str::trim).collect();
    let col = |name: &str| {
        let head = report
            .lines()
            .find(|l| l.starts_with("| problem |"))
            .unwrap();
        let names: Vec<&str> = head.split('|').map(str::trim).collect();
        cells[names.iter().position(|n| *n == name).unwrap()]
    };
    assert!(col(faster).contains("(1.00× ipopt)"), "{row}");
    assert!(
        !col(slower).contains("(1.00× ipopt)") || t_ss == t_ms,
        "{row}"
    );
    if (0.1..10.0).contains(&(t_ms / t_ss)) {
        assert_eq!(ms_over_ss, format!("{:.2}×", t_ms / t_ss), "{same}");
    }
    trajbench_ok(&["report", out.to_str().unwrap()]);
    // IPOPT's single-shooting record filed as ipopt-ms's: refused.
    std::fs::copy(runs.join("ipopt-1.json"), runs.join("ipopt-ms-1.json")).unwrap();
    let bad = trajbench(&["report", out.to_str().unwrap()]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("ipopt-ms-1.json"), "{err}");
    // (its point has the single-shooting NLP's size)
    assert!(err.contains("its point has 30 entries"), "{err}");
}

/// `ipopt-ms` solves in multiple shooting: `solve` refuses a
/// `--transcription` that contradicts it, and the commands that solve in
/// the file's transcription or set it themselves refuse it, before
/// anything is loaded or solved (so on any machine, with or without
/// IPOPT's library).
#[test]
fn ipopt_in_multiple_shooting_is_refused_where_it_cannot_hold() {
    let problem = bundled_path("pkm-line-n10");
    let p = problem.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x");
    let o = out.to_str().unwrap();
    for (args, says) in [
        (
            vec![
                "solve",
                p,
                "--solver",
                "ipopt-ms",
                "--transcription",
                "single-shooting",
            ],
            "--transcription single-shooting contradicts it",
        ),
        (
            vec!["pareto", p, "--solver", "ipopt-ms", "--out", o],
            "`pareto` takes",
        ),
        (
            vec![
                "dataset", p, "--solver", "ipopt-ms", "--tasks", "2", "--out", o,
            ],
            "`dataset` takes",
        ),
        (
            vec!["scale", "--solvers", "ald,ipopt-ms", "--out", o],
            "`scale` takes",
        ),
    ] {
        let r = trajbench(&args);
        assert_eq!(r.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&r.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
        assert!(!out.exists(), "{args:?} wrote its output");
    }
}
