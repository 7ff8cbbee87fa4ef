//! Fuzzing (proptest) of problem-file parsing and validation, and of NLP
//! evaluation at arbitrary finite points. Neither may panic; an evaluation
//! that succeeds must return finite numbers (a non-finite value is a typed
//! error at the boundary).
//!
//! In the test suite each target runs a few hundred cases. A long run, for
//! a number of seconds per target:
//!
//! ```sh
//! TRAJBENCH_FUZZ_SECONDS=600 cargo test --release --test fuzz -- --nocapture
//! ```
//!
//! A failure prints the minimal case; keep it as a regression file in
//! `tests/bad_inputs/` (parsing) or as a test here (evaluation).

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use proptest::prelude::*;
use proptest::test_runner::{Config, TestCaseError, TestRunner};
use trajbench::transcription::SingleShooting;
use trajbench_solvers::Nlp;

fn bundled() -> Vec<(String, String)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("problems");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
        .into_iter()
        .map(|p| {
            let name = p.file_stem().unwrap().to_string_lossy().into_owned();
            (name, std::fs::read_to_string(&p).unwrap())
        })
        .collect()
}

/// Runs `test` on cases of `strategy` for the configured time, or for
/// `cases` cases when no time is set.
fn fuzz<S: Strategy>(
    name: &str,
    strategy: S,
    cases: u32,
    test: impl Fn(S::Value) -> Result<(), TestCaseError>,
) where
    S::Value: std::fmt::Debug,
{
    let seconds: Option<u64> = std::env::var("TRAJBENCH_FUZZ_SECONDS")
        .ok()
        .and_then(|s| s.parse().ok());
    let deadline = seconds.map(|s| Instant::now() + Duration::from_secs(s));
    let mut rounds = 0u64;
    loop {
        let mut runner = TestRunner::new(Config {
            cases,
            failure_persistence: None,
            ..Config::default()
        });
        if let Err(e) = runner.run(&strategy, &test) {
            panic!("{name}: {e}");
        }
        rounds += 1;
        match deadline {
            Some(d) if Instant::now() < d => continue,
            _ => break,
        }
    }
    if seconds.is_some() {
        eprintln!(
            "{name}: {} cases without a failure",
            rounds * u64::from(cases)
        );
    }
}

/// Values that break numbers, types and shapes.
const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "0",
    "-0.0",
    "-1",
    "1e300",
    "-1e300",
    "1e-300",
    "\"text\"",
    "[]",
    "[1.0]",
    "[1.0, 2.0, 3.0, 4.0, 5.0]",
    "[nan, 1.0]",
    "[[1.0], [2.0]]",
    "true",
    "{}",
    "{ a = 1 }",
    "100000000",
    "18446744073709551616",
    "-5",
    "[0.0, 0.0]",
    "\"\"",
];

#[derive(Debug, Clone)]
enum Mutation {
    /// Replace the value of line `line` (after its `=`) with a token.
    Value {
        line: usize,
        token: usize,
    },
    /// Replace the value with a random number.
    Number {
        line: usize,
        x: f64,
    },
    DeleteLine(usize),
    DuplicateLine(usize),
    /// Insert raw bytes at a relative position.
    Bytes {
        at: f64,
        bytes: Vec<u8>,
    },
    Truncate(f64),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        4 => (any::<usize>(), 0..TOKENS.len()).prop_map(|(line, token)| Mutation::Value { line, token }),
        3 => (any::<usize>(), any::<f64>()).prop_map(|(line, x)| Mutation::Number { line, x }),
        1 => any::<usize>().prop_map(Mutation::DeleteLine),
        1 => any::<usize>().prop_map(Mutation::DuplicateLine),
        1 => (0.0..1.0f64, proptest::collection::vec(any::<u8>(), 1..6))
            .prop_map(|(at, bytes)| Mutation::Bytes { at, bytes }),
        1 => (0.0..1.0f64).prop_map(Mutation::Truncate),
    ]
}

fn apply(text: &str, m: &Mutation) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let n = lines.len().max(1);
    let set_value = |lines: &mut Vec<String>, line: usize, v: &str| {
        let i = line % n;
        if let Some(l) = lines.get_mut(i) {
            if let Some((key, _)) = l.split_once('=') {
                *l = format!("{key}= {v}");
            }
        }
    };
    match m {
        Mutation::Value { line, token } => set_value(&mut lines, *line, TOKENS[*token]),
        Mutation::Number { line, x } => set_value(&mut lines, *line, &format!("{x:?}")),
        Mutation::DeleteLine(i) => {
            if !lines.is_empty() {
                lines.remove(i % n);
            }
        }
        Mutation::DuplicateLine(i) => {
            if !lines.is_empty() {
                let l = lines[i % n].clone();
                lines.insert(i % n, l);
            }
        }
        Mutation::Bytes { at, bytes } => {
            let mut b = lines.join("\n").into_bytes();
            let pos = ((*at * b.len() as f64) as usize).min(b.len());
            b.splice(pos..pos, bytes.iter().copied());
            return String::from_utf8_lossy(&b).into_owned();
        }
        Mutation::Truncate(at) => {
            let s = lines.join("\n");
            let mut cut = ((*at * s.len() as f64) as usize).min(s.len());
            while !s.is_char_boundary(cut) {
                cut -= 1;
            }
            return s[..cut].to_string();
        }
    }
    lines.join("\n")
}

/// Mutated problem files: parsing and validation answer with a problem or
/// a located error; a problem that passes validation transcribes and its
/// initial guess evaluates (or fails with a typed error), never a panic.
#[test]
fn fuzz_problem_files() {
    let files = bundled();
    let strategy = (0..files.len(), proptest::collection::vec(mutation(), 1..4));
    let (valid, invalid) = (AtomicUsize::new(0), AtomicUsize::new(0));
    fuzz("problem files", strategy, 256, |(file, mutations)| {
        let (name, text) = &files[file];
        let mut src = text.clone();
        for m in &mutations {
            src = apply(&src, m);
        }
        match trajbench::problem::parse(&src, "fuzz.toml", name) {
            Err(e) => {
                invalid.fetch_add(1, Ordering::Relaxed);
                prop_assert!(!e.issues.is_empty());
                for issue in &e.issues {
                    prop_assert!(!issue.reason.is_empty());
                }
            }
            Ok(problem) => {
                valid.fetch_add(1, Ordering::Relaxed);
                if problem.grid.steps <= 2000 {
                    if let Ok(nlp) = SingleShooting::new(&problem) {
                        let w0 = nlp.initial_point();
                        if let Ok(f) = nlp.objective(&w0) {
                            prop_assert!(f.is_finite(), "objective {f} returned as Ok");
                        }
                    }
                }
            }
        }
        Ok(())
    });
    let (valid, invalid) = (valid.into_inner(), invalid.into_inner());
    eprintln!("problem files: {valid} valid, {invalid} rejected");
    assert!(
        valid > 0 && invalid > 0,
        "the mutations must reach both answers"
    );
}

/// Arbitrary `--set KEY=VALUE` arguments on the bundled files: each is
/// refused as an argument, or the file answers with a problem or errors
/// whose every issue in a set field names its `--set` and has no line.
#[test]
fn fuzz_set_overrides() {
    let files = bundled();
    let keys = prop_oneof![
        3 => prop::sample::select(vec![
            "name",
            "grid.steps",
            "grid.time_grid",
            "grid.transcription",
            "task.start",
            "task.target_position",
            "robot.masses",
            "robot.kind",
            "limits.effort_max",
            "limits.step_min",
            "tolerances.primal",
            "solver.ald.schedule.initial_penalty",
            "solver.ald.variant",
            "solver.sqp.hessian",
            "solver",
        ])
        .prop_map(String::from),
        1 => "[a-z_]{1,8}(\\.[a-z_]{1,8}){0,2}",
        1 => "[a-z_.\\[\\] ]{0,24}",
    ];
    let values = prop_oneof![
        2 => prop::sample::select(vec![
            "0", "-1", "40", "1e-3", "1e400", "nan", "inf", "true", "uniform", "\"\"",
            "[]", "[1.0]", "[1.0, 2.0]", "[0.0, 0.5, 0.5]", "{}", "{ a = 1 }",
        ])
        .prop_map(String::from),
        1 => "[-0-9a-z.,\\[\\]\\{\\} \"=+]{0,14}",
    ];
    // Settings that every bundled file takes, so that a fair share of the
    // cases is valid (with random pairs alone, 256 cases sometimes had
    // none).
    let valid_arg = prop::sample::select(vec![
        "grid.steps=40",
        "solver.ald.polish=false",
        "solver.ald.variant=projected",
        "solver.ald.schedule.initial_penalty=300",
        "tolerances.primal=1e-5",
    ])
    .prop_map(String::from);
    let arg = prop_oneof![
        2 => valid_arg,
        3 => (keys, values).prop_map(|(k, v)| format!("{k}={v}")),
    ];
    let strategy = (0..files.len(), proptest::collection::vec(arg, 1..4));
    let (valid, invalid, refused) = (
        AtomicUsize::new(0),
        AtomicUsize::new(0),
        AtomicUsize::new(0),
    );
    fuzz("--set", strategy, 256, |(file, args)| {
        let (name, text) = &files[file];
        let Ok(sets) = args
            .iter()
            .map(|a| a.parse::<trajbench::problem::Override>())
            .collect::<Result<Vec<_>, _>>()
        else {
            refused.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        };
        match trajbench::problem::parse_with(text, "fuzz.toml", name, &sets) {
            Ok(_) => {
                valid.fetch_add(1, Ordering::Relaxed);
            }
            Err(e) => {
                invalid.fetch_add(1, Ordering::Relaxed);
                prop_assert!(!e.issues.is_empty());
                for issue in &e.issues {
                    let set = issue
                        .field
                        .as_deref()
                        .is_some_and(|f| sets.iter().any(|s| s.covers(f)));
                    if set {
                        prop_assert!(issue.line.is_none(), "{issue:?}");
                        prop_assert!(issue.reason.contains("--set"), "{issue:?}");
                    }
                }
            }
        }
        Ok(())
    });
    let (valid, invalid, refused) = (
        valid.into_inner(),
        invalid.into_inner(),
        refused.into_inner(),
    );
    eprintln!("--set: {valid} valid, {invalid} rejected files, {refused} refused arguments");
    assert!(
        valid > 0 && invalid > 0 && refused > 0,
        "the arguments must reach all three answers"
    );
}

/// Arbitrary finite points of every bundled problem: every evaluation
/// returns finite values or a typed error.
#[test]
fn fuzz_nlp_evaluation() {
    let problems: Vec<_> = bundled()
        .iter()
        .map(|(name, text)| trajbench::problem::parse(text, name, name).unwrap())
        .collect();
    let nlps: Vec<SingleShooting> = problems
        .iter()
        .map(|p| SingleShooting::new(p).unwrap())
        .collect();
    let strategy = (
        0..nlps.len(),
        any::<u64>(),
        prop_oneof![Just(1e-3), Just(1.0), Just(10.0), Just(1e3)],
    );
    let evaluated = AtomicUsize::new(0);
    fuzz("NLP evaluation", strategy, 64, |(which, seed, spread)| {
        let nlp = &nlps[which];
        let d = nlp.dims();
        // A point around the guess, pushed out by `spread` (outside the
        // bounds too), with a deterministic generator from `seed`.
        let mut state = seed | 1;
        let mut next = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let w: Vec<f64> = nlp
            .initial_point()
            .iter()
            .map(|x| x + spread * next() * x.abs().max(1.0))
            .collect();
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        // The equalities alone first, before anything caches `w`.
        let (mut c, mut gi) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
        if nlp.equality_constraints(&w, &mut c, &mut gi).is_ok() {
            prop_assert!(finite(&c), "equalities");
        }
        if let Ok(f) = nlp.objective(&w) {
            prop_assert!(f.is_finite());
        }
        let mut g = vec![0.0; d.n_vars];
        if nlp.gradient(&w, &mut g).is_ok() {
            evaluated.fetch_add(1, Ordering::Relaxed);
            prop_assert!(finite(&g), "gradient");
        }
        if nlp.constraints(&w, &mut c, &mut gi).is_ok() {
            prop_assert!(finite(&c) && finite(&gi), "constraints");
        }
        let s = nlp.jacobian_structure();
        let (mut jc, mut jg) = (vec![0.0; s.eq.nnz()], vec![0.0; s.ineq.nnz()]);
        if nlp.jacobian_values(&w, &mut jc, &mut jg).is_ok() {
            prop_assert!(finite(&jc) && finite(&jg), "Jacobian");
        }
        if let Some(h) = nlp.hessian() {
            let lambda: Vec<f64> = (0..d.n_eq).map(|_| next()).collect();
            let mu: Vec<f64> = (0..d.n_ineq).map(|_| next().abs()).collect();
            let mut hv = vec![0.0; h.hessian_structure().nnz()];
            if h.hessian_values(&w, 1.0, &lambda, &mu, &mut hv).is_ok() {
                prop_assert!(finite(&hv), "Hessian");
            }
        }
        Ok(())
    });
    let evaluated = evaluated.into_inner();
    eprintln!("NLP evaluation: {evaluated} gradients evaluated");
    assert!(evaluated > 0);
}

/// Regression (found by `fuzz_problem_files`): a valid file whose finite
/// but absurd weight makes the objective overflow. `check` answers with a
/// typed evaluation error naming the objective, never `Ok(inf)`.
#[test]
fn an_overflowing_objective_is_a_typed_error() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/regressions/weight-overflows-objective.toml");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_trajbench"))
        .arg("check")
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("the objective f is not finite"), "{err}");
    let text = std::fs::read_to_string(&path).unwrap();
    let problem = trajbench::problem::parse(&text, "regression", "regression").unwrap();
    let nlp = SingleShooting::new(&problem).unwrap();
    assert!(nlp.objective(&nlp.initial_point()).is_err());
}
