//! `trajbench dataset`: deterministic for a seed, the same bytes on one
//! thread or two, and shards merged into the file one run writes.

use std::path::{Path, PathBuf};
use std::process::Command;

fn base() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/pkm-line-n10.toml")
}

/// `dataset` of 6 tasks, seed 42, unless `extra` gives its own.
fn dataset(out: &Path, extra: &[&str], threads: &str) {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_trajbench"));
    cmd.arg("dataset").arg(base());
    for (flag, default) in [("--tasks", "6"), ("--seed", "42")] {
        if !extra.contains(&flag) {
            cmd.args([flag, default]);
        }
    }
    let o = cmd
        .env("RAYON_NUM_THREADS", threads)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn datasets_are_deterministic_across_threads_and_shards_merge_to_the_same_file() {
    let dir = tempfile::tempdir().unwrap();
    let one = dir.path().join("one.csv");
    let two = dir.path().join("two.csv");
    dataset(&one, &[], "1");
    dataset(&two, &[], "2");
    let text = std::fs::read_to_string(&one).unwrap();
    assert_eq!(text, std::fs::read_to_string(&two).unwrap());

    // Every task is either in the rows (N = 10 samples each) or listed.
    let failures = std::fs::read_to_string(dir.path().join("one.failures.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "task,sample,px,py,vx,vy,target_x,target_y,tau1,tau2,h"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let failed: Vec<usize> = failures
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    for task in 0..6 {
        let n = rows.iter().filter(|r| r[0] as usize == task).count();
        assert!(n == 10 || failed.contains(&task), "task {task}: {n} rows");
    }
    assert!(rows.len() >= 40, "most tasks solve: {} rows", rows.len());
    for r in rows.iter().filter(|r| r[1] == 0.0) {
        assert_eq!((r[4], r[5]), (0.0, 0.0), "every task starts at rest");
    }
    // The targets differ between tasks: the tasks cover the workspace.
    let mut targets: Vec<(u64, u64)> = rows
        .iter()
        .map(|r| (r[6].to_bits(), r[7].to_bits()))
        .collect();
    targets.dedup();
    assert!(targets.len() >= 4);

    let a = dir.path().join("a.csv");
    let b = dir.path().join("b.csv");
    dataset(&a, &["--shard", "1/2"], "2");
    dataset(&b, &["--shard", "2/2"], "2");
    let merged = dir.path().join("merged.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args(["dataset", "merge"])
        .arg(&b)
        .arg(&a)
        .arg("--out")
        .arg(&merged)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(std::fs::read_to_string(&merged).unwrap(), text);
    assert_eq!(
        std::fs::read_to_string(dir.path().join("merged.failures.csv")).unwrap(),
        failures
    );

    // A shard given twice is refused.
    let o = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args(["dataset", "merge"])
        .arg(&a)
        .arg(&a)
        .arg("--out")
        .arg(dir.path().join("twice.csv"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("given twice"));
    // The merged run's description is the whole run's, but for the whole
    // run's timing, which no merge has.
    let run = |name: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap()
    };
    let (merged, mut whole) = (run("merged.run.json"), run("one.run.json"));
    assert!(merged.get("timing").is_none());
    let timing = whole.as_object_mut().unwrap().remove("timing").unwrap();
    assert!(timing["wall_s"].as_f64().unwrap() > 0.0, "{timing}");
    assert!(timing["commit"].is_string() && timing["threads"].as_u64().unwrap() >= 1);
    assert_eq!(merged, whole);

    // Shards that no single run could write are refused: another seed,
    // another --tasks (tasks 3–4 of 7 would be missing), one shard alone,
    // a whole run.
    let other_seed = dir.path().join("c.csv");
    dataset(&other_seed, &["--shard", "2/2", "--seed", "43"], "2");
    let other_tasks = dir.path().join("d.csv");
    dataset(&other_tasks, &["--shard", "2/2", "--tasks", "7"], "2");
    let other_start = dir.path().join("e.csv");
    dataset(
        &other_start,
        &["--shard", "2/2", "--grid-continuation"],
        "2",
    );
    assert!(std::fs::read_to_string(dir.path().join("e.run.json"))
        .unwrap()
        .contains("\"grid_continuation\": true"));
    for (parts, says) in [
        (vec![&a, &other_seed], "another run"),
        (vec![&a, &other_tasks], "another run"),
        (vec![&a, &other_start], "another run"),
        (vec![&a], "is missing"),
        (vec![&one], "a whole run"),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args(["dataset", "merge"])
            .args(parts.iter().map(|p| p.as_os_str()))
            .arg("--out")
            .arg(dir.path().join("refused.csv"))
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{parts:?}: {err}");
        assert!(err.contains(says), "{parts:?}: {err}");
        assert!(!dir.path().join("refused.csv").exists());
    }
}
