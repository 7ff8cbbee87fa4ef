//! The online planner end to end on the manipulator (fast solves): a
//! dataset, training, a plan in the solve's trajectory schema, and the
//! evaluation report.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use common::trajbench_ok;

fn problem() -> PathBuf {
    common::bundled_path("pkm-line-n10")
}

#[test]
fn dataset_train_plan_and_evaluate_work_end_to_end() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.csv");
    let model = dir.path().join("model.json");
    let p = problem();
    let p = p.to_str().unwrap();
    trajbench_ok(&[
        "dataset",
        p,
        "--tasks",
        "20",
        "--seed",
        "3",
        "--out",
        data.to_str().unwrap(),
    ]);
    let out = trajbench_ok(&[
        "nefumop",
        "train",
        data.to_str().unwrap(),
        "--out",
        model.to_str().unwrap(),
        "--epochs",
        "5",
    ]);
    let table = String::from_utf8_lossy(&out.stdout);
    assert!(table.contains("epoch"), "{table}");
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
    let history = m["history"].as_array().unwrap();
    assert_eq!(history.len(), 6);
    let first = history[0]["train_rms"].as_f64().unwrap();
    let last = history[5]["train_rms"].as_f64().unwrap();
    assert!(
        last <= first,
        "training must not raise the training error: {first} → {last}"
    );
    assert!(last < 0.2, "the network fits the data: RMS {last}");

    // Clustering and the epochs on samples of the rows, the consequents
    // fitted on every row at the end: every row still counts, and the
    // samples are what the model says.
    let sampled = dir.path().join("sampled.json");
    trajbench_ok(&[
        "nefumop",
        "train",
        data.to_str().unwrap(),
        "--out",
        sampled.to_str().unwrap(),
        "--epochs",
        "5",
        "--cluster-rows",
        "50",
        "--epoch-rows",
        "80",
    ]);
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&sampled).unwrap()).unwrap();
    assert_eq!(s["train_rows"], m["train_rows"]);
    assert_eq!(s["settings"]["cluster_rows"], 50);
    assert_eq!(s["settings"]["epoch_rows"], 80);
    assert_ne!(s["network"], m["network"], "a sample changes the rules");
    let sampled_last = s["history"][5]["train_rms"].as_f64().unwrap();
    assert!(
        sampled_last < 0.3,
        "the sampled model fits the data: RMS {sampled_last}"
    );

    // The model's plan as the offline solve's initial guess.
    let out = trajbench_ok(&[
        "solve",
        p,
        "--guess-from",
        model.to_str().unwrap(),
        "--json",
    ]);
    let learned: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(learned["status"], "converged", "{}", learned["message"]);
    let note = String::from_utf8_lossy(&out.stderr);
    assert!(
        note.contains("--guess-from") && note.contains("from the target"),
        "{note}"
    );
    let file: serde_json::Value =
        serde_json::from_slice(&trajbench_ok(&["solve", p, "--json"]).stdout).unwrap();
    assert_ne!(
        learned["w"], file["w"],
        "the plan is another start than the file's guess"
    );
    let both = common::trajbench(&[
        "solve",
        p,
        "--guess-from",
        model.to_str().unwrap(),
        "--warm-start",
        model.to_str().unwrap(),
    ]);
    assert_eq!(both.status.code(), Some(2));
    let bad = common::trajbench(&["solve", p, "--guess-from", p]);
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("not a model"));

    // `nefumop plan` of this model from (−0.6, −1.0) to (0.5, −1.5) m.
    let plan = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["nefumop", "plan", model.to_str().unwrap(), "--problem", p];
        args.extend_from_slice(&["--from", "-0.6,-1.0", "--to", "0.5,-1.5"]);
        args.extend_from_slice(extra);
        serde_json::from_slice(&trajbench_ok(&args).stdout).unwrap()
    };
    let r = plan(&[]);
    let t = &r["trajectory"];
    for key in ["t", "q", "qd", "v", "tau", "tau_end", "h", "ee"] {
        assert!(t[key].is_array(), "trajectory field {key}");
    }
    assert_eq!(t["h"].as_array().unwrap().len(), 10);
    let start = &t["ee"][0];
    assert!(
        (start[0].as_f64().unwrap() + 0.6).abs() < 1e-12
            && (start[1].as_f64().unwrap() + 1.0).abs() < 1e-12
    );
    // The repaired plan ends on the target at rest; the network's own
    // plan is there with --no-repair.
    assert!(
        r["repair"].as_str().unwrap().starts_with("repaired"),
        "{}",
        r["repair"]
    );
    assert!(
        r["final_position_error"].as_f64().unwrap() < 1e-9,
        "{}",
        r["final_position_error"]
    );
    let raw = plan(&["--no-repair"]);
    assert_eq!(raw["repair"], "not asked for");
    assert_eq!(
        raw["final_position_error"],
        r["unrepaired_final_position_error"]
    );
    // The base problem takes `--set`s, as everywhere.
    let r = plan(&["--set", "grid.steps=12"]);
    assert_eq!(r["trajectory"]["h"].as_array().unwrap().len(), 12);

    let report = dir.path().join("report");
    let wrong = dir.path().join("wrong");
    // `nefumop evaluate` of this model and dataset with `seed` into `out`.
    let evaluate = |seed: &str, out: &Path, extra: &[&str]| {
        Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args(["nefumop", "evaluate", model.to_str().unwrap(), "--data"])
            .arg(&data)
            .args(["--problem", p, "--tasks", "20", "--seed", seed, "--out"])
            .arg(out)
            .args(extra)
            .output()
            .unwrap()
    };
    let o = evaluate("3", &report, &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    assert!(md.contains("Tables 5.3/5.4"), "{md}");
    assert!(
        md.contains("\n| 9 |") || md.contains("\n| 19 |"),
        "a held-out task row: {md}"
    );
    assert!(report.join("rms.svg").is_file());
    // The fit study, each output against the data's roughness, and the
    // dataset's time from its run file.
    assert!(md.contains("| `target` |") && md.contains("| h |"), "{md}");
    assert!(md.contains("- The dataset of 20 tasks (target"), "{md}");
    // The learned starts beside the same solve restarted at the optimum.
    assert!(md.contains("From the offline optimum itself"), "{md}");

    // A wrong seed is caught: its held-out targets differ from the data's.
    let o = evaluate("4", &wrong, &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give the dataset's own settings"));
    // So is a `--set` the dataset was not made with, when it moves the box
    // the tasks are drawn in.
    let o = evaluate(
        "3",
        &wrong,
        &["--set", "limits.workspace_min=[-0.7, -1.65]"],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("give the dataset's own settings"));
}

/// A model plans with the inputs it was trained on: the default
/// `remaining` (seven inputs) and `target` (six) both plan onto the target;
/// a model file that names no inputs is one of the first models, with
/// `target`'s six, and one whose network disagrees is refused by field. A
/// dataset whose samples are out of order is refused at its line, since
/// `k/N` is read from them.
#[test]
fn a_model_plans_with_the_inputs_it_was_trained_on() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data.csv");
    let p = problem();
    let p = p.to_str().unwrap();
    trajbench_ok(&[
        "dataset",
        p,
        "--tasks",
        "10",
        "--seed",
        "5",
        "--out",
        data.to_str().unwrap(),
    ]);
    let plan = |model: &Path| {
        common::trajbench(&[
            "nefumop",
            "plan",
            model.to_str().unwrap(),
            "--problem",
            p,
            "--from",
            "-0.6,-1.0",
            "--to",
            "0.5,-1.5",
        ])
    };
    let mut models = Vec::new();
    for (inputs, n) in [("remaining", 7), ("target", 6)] {
        let model = dir.path().join(format!("{inputs}.json"));
        let mut args = vec!["nefumop", "train", data.to_str().unwrap()];
        args.extend(["--out", model.to_str().unwrap(), "--epochs", "3"]);
        if inputs != "remaining" {
            args.extend(["--inputs", inputs]);
        }
        trajbench_ok(&args);
        let m: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&model).unwrap()).unwrap();
        assert_eq!(m["settings"]["inputs"], inputs);
        assert_eq!(m["network"]["n_inputs"], n);
        let o = plan(&model);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert!(
            r["final_position_error"].as_f64().unwrap() < 1e-9,
            "{inputs}"
        );
        models.push((inputs, m));
    }
    for (inputs, mut m) in models {
        m["settings"].as_object_mut().unwrap().remove("inputs");
        let legacy = dir.path().join(format!("legacy-{inputs}.json"));
        std::fs::write(&legacy, m.to_string()).unwrap();
        let o = plan(&legacy);
        let err = String::from_utf8_lossy(&o.stderr);
        if inputs == "target" {
            assert!(o.status.success(), "{err}");
        } else {
            assert_eq!(o.status.code(), Some(1), "{err}");
            assert!(
                err.contains("settings.inputs") && err.contains("n_inputs"),
                "{err}"
            );
        }
    }
    let text = std::fs::read_to_string(&data).unwrap();
    let mut lines: Vec<&str> = text.lines().collect();
    lines.swap(3, 4);
    let shuffled = dir.path().join("shuffled.csv");
    std::fs::write(&shuffled, lines.join("\n") + "\n").unwrap();
    let o = common::train(&shuffled, &dir.path().join("never.json"), &[]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("shuffled.csv:4:") && err.contains("samples must be"),
        "{err}"
    );
}
