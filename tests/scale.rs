//! `trajbench scale` end to end on a small sweep: a run per case ×
//! transcription × backend, the report with its targets and figures,
//! rebuilt byte for byte from runs.json; a second pass re-runs what ended
//! in time; a foreign folder is refused.

mod common;

use std::process::Command;

fn trajbench() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_trajbench"));
    c.current_dir(env!("CARGO_MANIFEST_DIR"));
    c
}

#[test]
fn a_small_study_runs_reports_and_rebuilds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("study");
    let run = trajbench()
        .args(["scale", "--bases", "problems/pkm-line-uniform.toml"])
        .args(["--steps", "10,20", "--dofs", "2", "--dof-steps", "10"])
        .args(["--solvers", "ald,sqp", "--max-time", "30", "--passes", "2"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs.json")).unwrap()).unwrap();
    let runs = study["runs"].as_array().unwrap();
    // (2 steps + 1 arm) × 2 transcriptions × 2 backends.
    assert_eq!(runs.len(), 12);
    assert_eq!(study["passes"], 2);
    for r in runs {
        assert!(r["n_vars"].as_u64().unwrap() > 0, "{r}");
        assert!(r["peak_memory_mib"].as_f64().unwrap() > 0.0, "{r}");
        // Every run that ended within its limit ran in both passes, and
        // the solves are deterministic: no pass ended otherwise.
        if r["status"] != "max_time" {
            assert_eq!(r["passes"], 2, "{r}");
            assert!(!r["message"].as_str().unwrap().contains("pass 2"), "{r}");
        }
    }
    // The multiple-shooting ALD converges on the manipulator at both N.
    let ms_ald: Vec<&serde_json::Value> = runs
        .iter()
        .filter(|r| {
            r["transcription"] == "multiple-shooting"
                && r["solver"] == "ald"
                && r["robot"] == "parallel"
        })
        .collect();
    assert_eq!(ms_ald.len(), 2);
    assert!(
        ms_ald.iter().all(|r| r["status"] == "converged"),
        "{ms_ald:?}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("## Targets"));
    assert!(report.contains("The study made 2 passes"));
    assert!(report.contains("multiple-shooting SQP, time per iteration"));
    for fig in ["figures/pkm-line-uniform-steps.svg", "figures/arms.svg"] {
        assert!(report.contains(fig));
        assert!(std::fs::read_to_string(out.join(fig))
            .unwrap()
            .starts_with("<svg"));
    }
    assert!(out.join("problems/pkm-line-uniform-N20.toml").exists());
    let before = report.clone();
    let rebuild = trajbench()
        .args(["scale", "--rebuild"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(rebuild.status.success());
    assert_eq!(
        std::fs::read_to_string(out.join("report.md")).unwrap(),
        before
    );
}

#[test]
fn a_foreign_folder_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("notes.txt"), "mine").unwrap();
    let run = trajbench()
        .args(["scale", "--steps", "10", "--dofs", "2", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    // A folder that is not the tool's is a usage error, and untouched.
    assert_eq!(run.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&run.stderr).contains("holds no scaling study"));
    assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
}

/// The grid study on one problem at one N: both grids × two backends,
/// the report's reference objective and answers computed from the runs,
/// rebuilt byte for byte; the arm sweep's option refused in it.
#[test]
fn a_small_grid_study_answers_from_its_runs_and_rebuilds() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("grids");
    let run = trajbench()
        .args([
            "scale",
            "--study",
            "grids",
            "--bases",
            "problems/pkm-line.toml",
        ])
        .args(["--steps", "10", "--solvers", "ald,sqp", "--max-time", "30"])
        .args(["--transcriptions", "multiple-shooting"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let study: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("runs.json")).unwrap()).unwrap();
    assert_eq!(study["kind"], "grids");
    let runs = study["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "2 grids × 2 backends");
    let grids: Vec<&str> = runs
        .iter()
        .map(|r| r["time_grid"].as_str().unwrap())
        .collect();
    assert_eq!(grids.iter().filter(|g| **g == "uniform").count(), 2);
    for r in runs {
        assert_eq!(r["transcription"], "multiple-shooting", "{r}");
        assert_eq!(r["status"], "converged", "{r}");
    }
    // J* is the best objective of the converged runs at the largest N.
    let best = runs
        .iter()
        .map(|r| r["objective"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        report.contains(&format!("J* = {best:.8} (N = 10)")),
        "{report}"
    );
    assert!(
        report.contains("| 1e-3 |") && report.contains("| 1e-4 |"),
        "{report}"
    );
    assert!(out.join("figures/pkm-line-grids.svg").exists());
    let before = std::fs::read(out.join("report.md")).unwrap();
    let rebuilt = trajbench()
        .args(["scale", "--rebuild"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(rebuilt.status.success());
    assert_eq!(std::fs::read(out.join("report.md")).unwrap(), before);

    let refused = trajbench()
        .args(["scale", "--study", "grids", "--dofs", "2", "--out"])
        .arg(dir.path().join("other"))
        .output()
        .unwrap();
    assert_eq!(refused.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--dofs"));
}

/// The committed grid study is rebuilt from its runs.json byte for byte.
#[test]
fn the_committed_grid_study_is_rebuilt_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let committed = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("reports/grids");
    let copy = dir.path().join("grids");
    common::copy_dir(&committed, &copy);
    let r = trajbench()
        .args(["scale", "--rebuild"])
        .arg(&copy)
        .output()
        .unwrap();
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    for f in [
        "report.md",
        "figures/pkm-line-grids.svg",
        "figures/serial3r-line-grids.svg",
    ] {
        assert_eq!(
            std::fs::read(copy.join(f)).unwrap(),
            std::fs::read(committed.join(f)).unwrap(),
            "reports/grids/{f}"
        );
    }
}
