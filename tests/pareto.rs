//! `trajbench pareto` end to end on a small front (5 points per sweep, the
//! manipulator on a uniform grid, whose optimum is unique): every point
//! converges, no point of the front dominates another, the ends are the
//! single solves of the file and of its energy-only version, the rebuild
//! gives the same bytes, an edited record is refused, and bad input gets
//! a clear error.

mod common;

use std::path::Path;

use common::{bundled_path, rel, trajbench, trajbench_ok};

/// The manipulator's front on a uniform grid, 5 points per sweep.
fn small_front(out: &Path) {
    let problem = bundled_path("pkm-line-uniform");
    trajbench_ok(&[
        "pareto".as_ref(),
        problem.as_os_str(),
        "--points".as_ref(),
        "5".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
}

/// (T, energy, status) of every row of `front.csv`.
fn rows(dir: &Path) -> Vec<(String, f64, f64, String)> {
    let text = std::fs::read_to_string(dir.join("front.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (t, e, s, m) = (col("T"), col("energy"), col("status"), col("method"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[m].to_string(),
                f[t].parse().unwrap(),
                f[e].parse().unwrap(),
                f[s].to_string(),
            )
        })
        .collect()
}

/// The objective and T of a `trajbench solve --json` of `problem`.
fn single_solve(problem: &Path, sets: &[&str]) -> (f64, f64) {
    let mut args = vec![
        "solve".to_string(),
        problem.display().to_string(),
        "--json".into(),
    ];
    for s in sets {
        args.push("--set".into());
        args.push((*s).into());
    }
    let out = trajbench_ok(&args);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["status"], "converged", "{}", v["message"]);
    (
        v["objective"].as_f64().unwrap(),
        v["total_time"].as_f64().unwrap(),
    )
}

#[test]
fn a_small_front_converges_is_non_dominated_matches_its_ends_and_rebuilds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("front");
    small_front(&out);
    let rows = rows(&out);
    assert_eq!(rows.len(), 10, "5 weighted and 5 ε-constraint points");
    assert!(rows.iter().all(|r| r.3 == "converged"), "{rows:?}");
    // No point is better than another in both figures by more than
    // round-off: the front as solved, not only after the filter.
    for a in &rows {
        for b in &rows {
            let better = a.1 < b.1 - 1e-6 * b.1 && a.2 < b.2 - 1e-6 * b.2;
            assert!(!better, "{a:?} dominates {b:?}");
        }
    }
    // Along each sweep, T grows and the energy falls.
    for method in ["weighted", "epsilon"] {
        let sweep: Vec<_> = rows.iter().filter(|r| r.0 == method).collect();
        for w in sweep.windows(2) {
            assert!(w[1].1 >= w[0].1 - 1e-6, "{method}: T falls: {w:?}");
            assert!(w[1].2 <= w[0].2 + 1e-6, "{method}: energy grows: {w:?}");
        }
    }
    // The ends: the file's problem, and the same with time weight 0.
    let problem = bundled_path("pkm-line-uniform");
    let record = |id: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(out.join("runs").join(id)).unwrap()).unwrap()
    };
    for (id, sets) in [
        ("weighted-00.json", vec![]),
        ("weighted-04.json", vec!["cost.time_weight=0.0"]),
    ] {
        let (objective, t) = single_solve(&problem, &sets);
        let r = record(id);
        let (o, tt) = (
            r["objective"].as_f64().unwrap(),
            r["total_time"].as_f64().unwrap(),
        );
        assert!(
            rel(o, objective) < 1e-6,
            "{id}: {o} against the single solve's {objective}"
        );
        assert!(rel(tt, t) < 1e-4, "{id}: T {tt} against {t}");
    }
    // The ε sweep's last bound is the energy-only end's T; its first is
    // the time-weighted end's.
    let eps: Vec<_> = rows.iter().filter(|r| r.0 == "epsilon").collect();
    let wt: Vec<_> = rows.iter().filter(|r| r.0 == "weighted").collect();
    assert!(rel(eps[0].1, wt[0].1) < 1e-6 && rel(eps[4].1, wt[4].1) < 1e-4);
    // The report's figures are computed from the runs.
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("10 of 10 points converged"), "{report}");
    assert!(report.contains("Hypervolume"), "{report}");

    // The rebuild gives the same bytes.
    let before: Vec<Vec<u8>> = ["front.csv", "report.md", "figures/front.svg"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    std::fs::remove_file(out.join("report.md")).unwrap();
    trajbench_ok(&["pareto".as_ref(), "--rebuild".as_ref(), out.as_os_str()]);
    for (f, b) in ["front.csv", "report.md", "figures/front.svg"]
        .iter()
        .zip(&before)
    {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), b, "{f} differs");
    }

    // A record whose stored objective was edited is refused, naming it.
    let path = out.join("runs").join("epsilon-02.json");
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let o = v["kkt"]["objective"].as_f64().unwrap();
    v["kkt"]["objective"] = serde_json::json!(o * 0.99);
    std::fs::write(&path, serde_json::to_string(&v).unwrap()).unwrap();
    let bad = trajbench(&["pareto".as_ref(), "--rebuild".as_ref(), out.as_os_str()]);
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("epsilon-02.json") && err.contains("objective"),
        "{err}"
    );

    // A second front into the same folder replaces it (every file is the
    // front's own); a user's file in it makes it refused.
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let refused = trajbench(&[
        "pareto".as_ref(),
        problem.as_os_str(),
        "--points".as_ref(),
        "2".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
}

#[test]
fn bad_input_is_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("front");
    let line = bundled_path("pkm-line-uniform");
    let energy_only = bundled_path("pkm-energy-only");
    let run = |args: &[&std::ffi::OsStr]| trajbench(args);
    // One point is no front.
    let r = run(&[
        "pareto".as_ref(),
        line.as_os_str(),
        "--points".as_ref(),
        "1".as_ref(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--points"));
    // A problem that does not weigh time has no front of time against energy.
    let r = run(&[
        "pareto".as_ref(),
        energy_only.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert_eq!(r.status.code(), Some(3));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("time_weight") && err.contains("pkm-energy-only"),
        "{err}"
    );
    // A folder that holds no front cannot be rebuilt.
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("front.json"), "{}").unwrap();
    let r = run(&["pareto".as_ref(), "--rebuild".as_ref(), out.as_os_str()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("front.json"));
    assert!(!out.join("report.md").exists());
    // Nothing was written where no front was made.
    assert!(!out.join("runs").exists());
}

/// The committed fronts are rebuilt from their saved records byte for
/// byte (every record checked against its problem copy on the way).
#[test]
fn the_committed_fronts_are_rebuilt_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["serial3r-line", "pkm-line"] {
        let committed = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("reports/pareto")
            .join(name);
        let copy = dir.path().join(name);
        common::copy_dir(&committed, &copy);
        trajbench_ok(&["pareto".as_ref(), "--rebuild".as_ref(), copy.as_os_str()]);
        for f in ["report.md", "front.csv", "figures/front.svg"] {
            assert_eq!(
                std::fs::read(copy.join(f)).unwrap(),
                std::fs::read(committed.join(f)).unwrap(),
                "reports/pareto/{name}/{f}"
            );
        }
    }
}
