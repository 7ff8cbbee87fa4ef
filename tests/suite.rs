//! `trajbench bench` and `trajbench report` end to end: every problem ×
//! backend gets a row, every referenced figure exists, the report is
//! rebuilt byte for byte from the saved JSON, and bad folders or files get
//! a named error before anything is solved.

mod common;

use std::path::Path;

use common::{bundled_path, trajbench, trajbench_ok};

/// Deletes the bench folder `out`'s report, rebuilds it with
/// `trajbench report` and asserts that it is `report` again, byte for byte.
fn assert_report_rebuilds(out: &Path, report: &str) {
    std::fs::remove_file(out.join("report.md")).unwrap();
    trajbench_ok(&["report", out.to_str().unwrap()]);
    assert_eq!(
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        report
    );
}

/// The markdown image targets of a report.
fn figures(report: &str) -> Vec<String> {
    report
        .split("](")
        .skip(1)
        .filter_map(|rest| rest.split(')').next())
        .filter(|t| t.ends_with(".svg"))
        .map(str::to_string)
        .collect()
}

#[test]
fn a_bench_writes_a_complete_report_that_report_rebuilds_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let (a, b) = (
        bundled_path("pkm-line-uniform"),
        bundled_path("pkm-line-n10"),
    );
    let run = trajbench_ok(&[
        "bench",
        a.to_str().unwrap(),
        b.to_str().unwrap(),
        "--repeat",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(summary["problems"].as_array().unwrap().len(), 2);

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for key in ["pkm-line-uniform", "pkm-line-n10"] {
        let section = report
            .split(&format!("### {key}\n"))
            .nth(1)
            .unwrap_or_else(|| panic!("no section for {key}"));
        let section = section.split("\n### ").next().unwrap();
        for solver in ["ald", "sqp", "penalty"] {
            assert!(
                section.contains(&format!("\n| {solver} | ")),
                "{key}: no row for {solver}"
            );
            for r in 1..=2 {
                assert!(out.join(format!("runs/{key}/{solver}-{r}.json")).is_file());
            }
        }
    }
    let figs = figures(&report);
    assert_eq!(figs.len(), 1 + 2 * 2, "{figs:?}");
    for f in &figs {
        let text = std::fs::read_to_string(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(text.starts_with("<svg"), "{f}");
    }
    // The ALD converges on both; the performance profile says so.
    assert!(report.contains("| ald | 1.00 |"), "{report}");

    let svg_before = std::fs::read(out.join(&figs[1])).unwrap();
    assert_report_rebuilds(&out, &report);
    assert_eq!(std::fs::read(out.join(&figs[1])).unwrap(), svg_before);

    // A damaged run is named, not skipped.
    let damaged = out.join("runs/pkm-line-n10/sqp-2.json");
    std::fs::write(&damaged, "{ not json").unwrap();
    let bad = trajbench(&["report", out.to_str().unwrap()]);
    assert_eq!(bad.status.code(), Some(1));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(
        err.contains("sqp-2.json") && err.contains("not a saved run"),
        "{err}"
    );

    // Benching again into the same folder replaces the earlier bench.
    trajbench_ok(&[
        "bench",
        a.to_str().unwrap(),
        "--solvers",
        "ald",
        "--repeat",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(!out.join("runs/pkm-line-n10").exists());
}

#[test]
fn invalid_files_and_foreign_folders_are_refused_before_anything_runs() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[robot]\nkind = \"serial\"\nlengths = [1.0, -2.0]\n").unwrap();
    let out = dir.path().join("out");
    let good = bundled_path("pkm-line-uniform");
    let r = trajbench(&[
        "bench",
        good.to_str().unwrap(),
        bad.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(3));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(
        err.contains("bad.toml:") && err.contains("nothing was run"),
        "{err}"
    );
    assert!(!out.exists(), "nothing may be written for an invalid bench");

    let foreign = dir.path().join("foreign");
    std::fs::create_dir(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    let r = trajbench(&[
        "bench",
        good.to_str().unwrap(),
        "--solvers",
        "ald",
        "--repeat",
        "1",
        "--out",
        foreign.to_str().unwrap(),
    ]);
    // A folder that is not a bench's is a usage error.
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("holds no bench"));
    assert_eq!(
        std::fs::read_to_string(foreign.join("notes.txt")).unwrap(),
        "mine"
    );

    // A missing problem file is exit 3, as from `solve` and `check`.
    let r = trajbench(&["bench", "no/such/file.toml"]);
    assert_eq!(r.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&r.stderr).contains("no such file or folder"));
    let r = trajbench(&["report", dir.path().to_str().unwrap()]);
    assert_eq!(r.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&r.stderr).contains("manifest.json"));
}

/// `--instances 3`: each problem is also solved from two nearby initial
/// guesses, saved beside the runs of the file as given; the report gives
/// the spread over the three and is rebuilt byte for byte; `--instances 0`
/// is refused before anything runs.
#[test]
fn nearby_instances_are_run_saved_and_reported() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let p = bundled_path("pkm-line-n10");
    let run = trajbench_ok(&[
        "bench",
        p.to_str().unwrap(),
        "--solvers",
        "ald",
        "--repeat",
        "1",
        "--instances",
        "3",
        "--out",
        out.to_str().unwrap(),
        "--json",
    ]);
    let runs = out.join("runs/pkm-line-n10");
    let w = |file: &str| -> Vec<f64> {
        let text = std::fs::read_to_string(runs.join(file)).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        serde_json::from_value(v["w"].clone()).unwrap()
    };
    let (w1, w2, w3) = (w("ald-1.json"), w("ald-i2-1.json"), w("ald-i3-1.json"));
    assert!(
        w1 != w2 && w2 != w3,
        "the instances start from different points"
    );
    let manifest: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["instances"], 3);
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    let ald = &summary["problems"][0]["backends"][0];
    assert_eq!(ald["instances"]["instances"], 3, "{ald}");
    assert_eq!(ald["instances"]["converged"], 3, "{ald}");

    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("| instances | 3 per problem"), "{report}");
    let section = report.split("## Nearby instances\n").nth(1).unwrap();
    assert!(
        section.contains("| [pkm-line-n10](#pkm-line-n10) | ald | 3 of 3 |"),
        "{section}"
    );
    assert_report_rebuilds(&out, &report);

    let none = dir.path().join("none");
    let r = trajbench(&[
        "bench",
        p.to_str().unwrap(),
        "--instances",
        "0",
        "--out",
        none.to_str().unwrap(),
    ]);
    assert_eq!(r.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&r.stderr).contains("--instances must be at least 1"));
    assert!(!none.exists());
}

/// Both ALD variants in one bench (`--solvers ald,aldp`): the projected
/// variant's runs are saved under its own name with its settings, both
/// converge, the report gives each its row, and `report` rebuilds it byte
/// for byte. `solve --solver aldp --variant plain` is refused.
#[test]
fn both_ald_variants_are_benchmarked_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let p = bundled_path("pkm-line-uniform");
    trajbench_ok(&[
        "bench",
        p.to_str().unwrap(),
        "--solvers",
        "ald,aldp",
        "--repeat",
        "1",
        "--out",
        out.to_str().unwrap(),
    ]);
    let record = |file: &str| -> serde_json::Value {
        let path = out.join("runs/pkm-line-uniform").join(file);
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let (plain, projected) = (record("ald-1.json"), record("aldp-1.json"));
    assert_eq!(
        plain["settings"]["ald"]["variant"], "plain",
        "{}",
        plain["settings"]
    );
    assert_eq!(
        projected["settings"]["ald"]["variant"], "projected",
        "{}",
        projected["settings"]
    );
    for r in [&plain, &projected] {
        assert_eq!(r["status"], "converged", "{}", r["message"]);
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for name in ["| ald |", "| aldp |"] {
        assert!(report.contains(name), "{name} in {report}");
    }
    assert_report_rebuilds(&out, &report);

    let refused = trajbench(&[
        "solve",
        p.to_str().unwrap(),
        "--solver",
        "aldp",
        "--variant",
        "plain",
    ]);
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--solver aldp"));
}

/// The committed bench reports are rebuilt from their saved runs byte for
/// byte: the seed report (one instance, written before instances existed)
/// and the nearby-instances report.
#[test]
fn the_committed_bench_reports_are_rebuilt_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    for name in ["seed", "instances"] {
        let committed = Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("reports")
            .join(name);
        let copy = dir.path().join(name);
        common::copy_dir(&committed, &copy);
        let r = trajbench(&["report", copy.to_str().unwrap()]);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert_eq!(
            std::fs::read_to_string(copy.join("report.md")).unwrap(),
            std::fs::read_to_string(committed.join("report.md")).unwrap(),
            "reports/{name}"
        );
    }
}
