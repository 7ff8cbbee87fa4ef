//! The CLI tried as an adversarial user would: a user's folder, an input
//! named as the output, an interrupted bench, absurd settings, a full
//! standard output, a closed pipe, oversized and malformed inputs. Nothing
//! of the user's is lost, and nothing panics (exit 101) or aborts (134).

mod common;

use std::path::Path;
use std::process::{Command, Stdio};

use common::{bench_args, bundled_path, train, trajbench, trajbench_ok};

fn code(o: &std::process::Output) -> Option<i32> {
    o.status.code()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Every file under `dir` with its contents.
fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for f in trajbench::fsio::files_under(dir).unwrap() {
        out.push((
            f.display().to_string(),
            std::fs::read(dir.join(&f)).unwrap(),
        ));
    }
    out
}

#[test]
fn a_folder_with_a_foreign_manifest_or_study_is_refused_and_untouched() {
    let dir = tempfile::tempdir().unwrap();
    let user = dir.path().join("mine");
    for sub in ["runs", "figures", "problems"] {
        std::fs::create_dir_all(user.join(sub)).unwrap();
        std::fs::write(user.join(sub).join("keep.txt"), sub).unwrap();
    }
    std::fs::write(user.join("manifest.json"), "not json").unwrap();
    std::fs::write(user.join("runs.json"), "{}").unwrap();
    std::fs::write(user.join("report.md"), "my notes").unwrap();
    let before = snapshot(&user);
    let p = bundled_path("pkm-line-n10");
    let o = trajbench(&bench_args(&[&p], "ald", &user));
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    let o = trajbench(&[
        "scale",
        "--steps",
        "10",
        "--dofs",
        "2",
        "--out",
        user.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert_eq!(snapshot(&user), before);
}

#[test]
fn a_bench_folder_with_a_users_file_is_refused_and_one_without_is_replaced() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("bench");
    let p = bundled_path("pkm-line-n10");
    let args = bench_args(&[&p], "ald", &out);
    trajbench_ok(&args);
    std::fs::write(out.join("runs/notes.txt"), "mine").unwrap();
    let o = trajbench(&args);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("notes.txt"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(out.join("runs/notes.txt")).unwrap(),
        "mine"
    );
    std::fs::remove_file(out.join("runs/notes.txt")).unwrap();
    trajbench_ok(&args);
    trajbench_ok(&["report", out.to_str().unwrap()]);
    // Nothing is left beside it.
    let beside: Vec<_> = std::fs::read_dir(dir.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(beside, ["bench"]);
}

#[test]
fn an_interrupted_bench_leaves_the_old_bench_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("old");
    let quick = bundled_path("pkm-line-n10");
    trajbench_ok(&bench_args(&[&quick], "ald", &out));
    let before = snapshot(&out);
    // The SQP takes seconds on serial3r-line: interrupted well before its end.
    let slow = bundled_path("serial3r-line");
    let mut command = Command::new(env!("CARGO_BIN_EXE_trajbench"));
    // A shell that started the tests in the background left SIGINT
    // ignored, and a child inherits that: the child takes the default
    // action again, as a terminal's Ctrl-C meets it.
    // SAFETY: `signal` is async-signal-safe, the one call between fork and exec.
    unsafe {
        use std::os::unix::process::CommandExt;
        command.pre_exec(|| {
            libc::signal(libc::SIGINT, libc::SIG_DFL);
            Ok(())
        });
    }
    let mut child = command
        .args([
            "bench",
            slow.to_str().unwrap(),
            "--solvers",
            "sqp",
            "--repeat",
            "3",
            "--out",
            out.to_str().unwrap(),
        ])
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: signalling a child this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    assert!(!status.success());
    assert_eq!(snapshot(&out), before);
    trajbench_ok(&["report", out.to_str().unwrap()]);
}

#[test]
fn an_output_that_is_an_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let x = dir.path().join("x.toml");
    std::fs::copy(bundled_path("pkm-line-n10"), &x).unwrap();
    let before = std::fs::read(&x).unwrap();
    let xs = x.to_str().unwrap();
    for args in [
        vec!["solve", xs, "--out", xs],
        vec!["dataset", xs, "--tasks", "2", "--out", xs],
    ] {
        let o = trajbench(&args);
        assert_eq!(code(&o), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("is the input"), "{}", stderr(&o));
    }
    // Through another spelling of the same path.
    let other = format!(
        "{}/../{}/x.toml",
        dir.path().display(),
        dir.path().file_name().unwrap().to_str().unwrap()
    );
    let o = trajbench(&["solve", xs, "--out", &other]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read(&x).unwrap(), before);
    let data = dir.path().join("data.csv");
    std::fs::write(&data, "task,sample\n").unwrap();
    let o = train(&data, &data, &[]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&data).unwrap(), "task,sample\n");
}

#[test]
fn commands_whose_default_output_was_a_committed_report_need_out() {
    let o = trajbench(&["scale", "--steps", "10"]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    let p = bundled_path("pkm-line-n10");
    let o = trajbench(&[
        "nefumop",
        "evaluate",
        "m.json",
        "--data",
        "d.csv",
        "--problem",
        p.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--out"), "{}", stderr(&o));
}

#[test]
fn absurd_time_limits_and_sizes_are_refused_not_panics() {
    let p = bundled_path("pkm-line-n10");
    let p = p.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("b");
    for t in ["1e20", "1e300", "1e19", "inf"] {
        for args in [
            vec!["solve", p, "--max-time", t],
            vec!["bench", p, "--max-time", t, "--out", out.to_str().unwrap()],
            vec![
                "dataset",
                p,
                "--max-time",
                t,
                "--out",
                out.to_str().unwrap(),
            ],
            vec!["scale", "--max-time", t, "--out", out.to_str().unwrap()],
        ] {
            let o = trajbench(&args);
            assert_eq!(code(&o), Some(2), "{args:?}: {}", stderr(&o));
        }
    }
    // Settings that would allocate without bound are refused by validation.
    for set in [
        "solver.ald.lbfgs_memory=1000000000",
        "solver.penalty.lbfgs_memory=100000",
        "tolerances.primal=1e308",
    ] {
        let o = trajbench(&["solve", p, "--inner", "lbfgs", "--set", set]);
        assert_eq!(code(&o), Some(3), "{set}: {}", stderr(&o));
    }
    let o = train(
        Path::new("d.csv"),
        Path::new("m.json"),
        &["--max-rules", "0"],
    );
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    let o = trajbench(&[
        "solve",
        p,
        "--solver",
        "sqp",
        "--variant",
        "projected",
        "--inner",
        "newton",
    ]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
}

#[cfg(target_os = "linux")]
#[test]
fn a_full_standard_output_is_an_error_not_a_panic() {
    let p = bundled_path("pkm-line-n10");
    for args in [
        vec!["solve", p.to_str().unwrap()],
        vec!["solve", p.to_str().unwrap(), "--json"],
        vec!["check", p.to_str().unwrap(), "--json"],
    ] {
        let full = std::fs::OpenOptions::new()
            .write(true)
            .open("/dev/full")
            .unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_trajbench"))
            .args(&args)
            .stdout(full)
            .output()
            .unwrap();
        assert_eq!(code(&o), Some(1), "{args:?}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("cannot write to standard output"),
            "{}",
            stderr(&o)
        );
    }
}

#[cfg(unix)]
#[test]
fn an_endless_input_is_refused() {
    let o = trajbench(&["check", "/dev/zero"]);
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("larger than"), "{}", stderr(&o));
}

/// A dataset of `tasks` tasks of pkm-line-n10 in `dir`.
fn dataset(dir: &Path, tasks: &str) -> std::path::PathBuf {
    let data = dir.join(format!("data-{tasks}.csv"));
    let p = bundled_path("pkm-line-n10");
    trajbench_ok(&[
        "dataset",
        p.to_str().unwrap(),
        "--tasks",
        tasks,
        "--seed",
        "4",
        "--out",
        data.to_str().unwrap(),
    ]);
    data
}

#[test]
fn models_are_written_before_the_table_and_read_strictly() {
    let dir = tempfile::tempdir().unwrap();
    // Too few tasks for a held-out one: refused, with what to do.
    let small = dataset(dir.path(), "6");
    let model = dir.path().join("model.json");
    let o = train(&small, &model, &[]);
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("at least 10 tasks"), "{}", stderr(&o));
    assert!(!model.exists());

    // A reader that closes the pipe at once does not cost the model.
    let data = dataset(dir.path(), "10");
    let mut child = Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .args([
            "nefumop",
            "train",
            data.to_str().unwrap(),
            "--out",
            model.to_str().unwrap(),
            "--epochs",
            "2",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait().unwrap();
    let text = std::fs::read_to_string(&model).unwrap();
    assert!(!text.contains("null"), "no non-finite number as null");

    // A model whose arrays disagree with its sizes, or with no rule.
    let p = bundled_path("pkm-line-n10");
    let mut m: serde_json::Value = serde_json::from_str(&text).unwrap();
    m["network"]["rules"][0]["centre"] = serde_json::json!([0.5]);
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, m.to_string()).unwrap();
    let plan = |model: &Path| {
        trajbench(&[
            "nefumop",
            "plan",
            model.to_str().unwrap(),
            "--problem",
            p.to_str().unwrap(),
            "--from",
            "-0.6,-1.0",
            "--to",
            "0.5,-1.5",
        ])
    };
    let o = plan(&bad);
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("network.rules[0].centre"),
        "{}",
        stderr(&o)
    );
    m["network"]["rules"] = serde_json::json!([]);
    std::fs::write(&bad, m.to_string()).unwrap();
    let o = plan(&bad);
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("at least one rule"), "{}", stderr(&o));

    // An evaluation with another --tasks than the dataset's is refused.
    let out = dir.path().join("eval");
    let o = trajbench(&[
        "nefumop",
        "evaluate",
        model.to_str().unwrap(),
        "--data",
        data.to_str().unwrap(),
        "--problem",
        p.to_str().unwrap(),
        "--tasks",
        "20",
        "--seed",
        "4",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("--tasks"), "{}", stderr(&o));
    assert!(!out.exists());
}

/// Messages that point the right way: a date-time is named as such, an
/// absurd mass by its field and line, degrees for radians said so, a
/// target given on the command line blamed on the command line.
#[test]
fn messages_name_what_is_wrong_and_where() {
    let dir = tempfile::tempdir().unwrap();
    let p = bundled_path("serial3r-line");
    let text = std::fs::read_to_string(&p).unwrap();
    let write = |name: &str, text: &str| {
        let f = dir.path().join(name);
        std::fs::write(&f, text).unwrap();
        f
    };
    let dt = write(
        "dt.toml",
        &text.replace("steps = 30", "steps = 1979-05-27T07:32:00Z"),
    );
    let o = trajbench(&["check", dt.to_str().unwrap()]);
    assert_eq!(code(&o), Some(3));
    assert!(
        stderr(&o).contains("grid.steps: a date-time, expected"),
        "{}",
        stderr(&o)
    );

    let heavy = write(
        "heavy.toml",
        &text.replace("masses = [10.0, 8.0, 4.0]", "masses = [1e308, 8.0, 4.0]"),
    );
    let o = trajbench(&["check", heavy.to_str().unwrap()]);
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("robot.masses[0]: must be at most"),
        "{}",
        stderr(&o)
    );
    assert!(stderr(&o).contains("heavy.toml:"), "{}", stderr(&o));

    let o = trajbench(&[
        "check",
        p.to_str().unwrap(),
        "--set",
        "task.start=[0,30,30]",
    ]);
    assert_eq!(code(&o), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("look like degrees"), "{}", stderr(&o));
}

/// A time limit holds inside the projected variant's restorations too, at
/// their largest allowed length.
#[test]
fn the_projected_variant_honours_its_time_limit_at_the_largest_restorations() {
    let p = bundled_path("serial3r-line");
    let t0 = std::time::Instant::now();
    let o = trajbench(&[
        "solve",
        p.to_str().unwrap(),
        "--solver",
        "aldp",
        "--max-time",
        "0.2",
        "--set",
        "solver.ald.max_restoration_steps=1000",
        "--json",
    ]);
    let took = t0.elapsed();
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let record: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(record["status"], "max_time", "{}", record["message"]);
    // The process, its start and the record included.
    assert!(took < std::time::Duration::from_secs(3), "{took:?}");
}
