//! Problem-file semantics beyond the bad-input bank: defaults, derived
//! quantities and cross-field rules.

mod common;

use trajbench::ocp::{GuessProfile, Target};
use trajbench::problem::{default_via_indices, parse, IssueKind};

#[test]
fn default_via_indices_follow_formulation() {
    assert_eq!(default_via_indices(3, 30), vec![8, 15, 23]);
    assert_eq!(default_via_indices(1, 10), vec![5]);
    let p = common::bundled_problem("serial3r-via");
    let idx: Vec<usize> = p.task.via.iter().map(|v| v.index).collect();
    assert_eq!(idx, vec![8, 15, 23]);
}

#[test]
fn bundled_problems_resolve_their_guesses_as_formulation_says() {
    let p = common::bundled_problem("serial3r-line");
    assert_eq!(p.guess.profile, GuessProfile::Cycloidal);
    let deg: Vec<f64> = p.guess.goal.iter().map(|q| q.to_degrees()).collect();
    for (got, want) in deg.iter().zip([70.99, -73.51, 62.52]) {
        assert!((got - want).abs() < 0.01, "{deg:?}");
    }
    // The guess posture reaches the target.
    let ee = p.robot.end_effector(&p.guess.goal);
    assert!(
        matches!(p.task.target, Target::Position(t) if (t[0] - ee[0]).abs() < 1e-12 && (t[1] - ee[1]).abs() < 1e-12)
    );
    let u = common::bundled_problem("serial3r-line-uniform");
    let deg: Vec<f64> = u.guess.goal.iter().map(|q| q.to_degrees()).collect();
    for (got, want) in deg.iter().zip([6.97, 73.51, -20.47]) {
        assert!((got - want).abs() < 0.01, "{deg:?}");
    }
    let k = common::bundled_problem("pkm-line");
    assert_eq!(k.guess.profile, GuessProfile::Trapezoidal);
    assert!((k.guess.duration - 7.716).abs() < 1e-3);
}

const MINIMAL: &str = r#"
[robot]
kind = "serial"
lengths = [1.0, 1.0]
masses = [1.0, 1.0]
inertias = [0.1, 0.1]
[task]
start = [0.0, 0.5]
target_joints = [1.0, 0.2]
[limits]
rate_max = [1.0, 1.0]
"#;

#[test]
fn a_minimal_file_gets_working_defaults() {
    let p = parse(MINIMAL, "min.toml", "min").unwrap();
    assert_eq!(p.name, "min");
    assert_eq!(p.grid.steps, 30);
    assert_eq!(p.limits.step.min, 1e-3);
    assert!(p.limits.step.max.is_infinite());
    assert_eq!(p.cost.time_weight, 1.0);
    // Cycloid duration from the rate limit alone: 2·|Δq|/q̇_max = 2 s.
    assert!((p.guess.duration - 2.0).abs() < 1e-12);
}

fn first_issue(src: &str) -> (IssueKind, Option<String>, String) {
    let e = parse(src, "t.toml", "t").unwrap_err();
    let i = &e.issues[0];
    (i.kind, i.field.clone(), i.reason.clone())
}

#[test]
fn cross_field_rules_are_enforced_with_their_field() {
    let both = MINIMAL.replace(
        "target_joints = [1.0, 0.2]",
        "target_joints = [1.0, 0.2]\ntarget_position = [1.0, 1.0]",
    );
    assert_eq!(first_issue(&both).1.as_deref(), Some("task.target_joints"));
    let none = MINIMAL.replace("target_joints = [1.0, 0.2]", "");
    assert_eq!(first_issue(&none).1.as_deref(), Some("task"));
    let other_kind = MINIMAL.replace(
        "inertias = [0.1, 0.1]",
        "inertias = [0.1, 0.1]\nleg_length = 2.0",
    );
    assert_eq!(
        first_issue(&other_kind).1.as_deref(),
        Some("robot.leg_length")
    );
    let inverted = MINIMAL.replace(
        "rate_max = [1.0, 1.0]",
        "rate_max = [1.0, 1.0]\ncoordinate_min = [0.0, 1.0]\ncoordinate_max = [1.0, 0.5]",
    );
    assert_eq!(
        first_issue(&inverted).1.as_deref(),
        Some("limits.coordinate_min[1]")
    );
    let start_out = MINIMAL.replace(
        "rate_max = [1.0, 1.0]",
        "rate_max = [1.0, 1.0]\ncoordinate_min = [0.1, 0.0]\ncoordinate_max = [1.5, 1.0]",
    );
    assert_eq!(first_issue(&start_out).1.as_deref(), Some("task.start[0]"));
    let t_max = MINIMAL.replace(
        "rate_max = [1.0, 1.0]",
        "rate_max = [1.0, 1.0]\ntotal_time_max = 0.01",
    );
    assert_eq!(
        first_issue(&t_max).1.as_deref(),
        Some("limits.total_time_max")
    );
    let short = MINIMAL
        .replace("n = 1", "")
        .replace("lengths = [1.0, 1.0]", "lengths = [1.0]");
    let (kind, field, _) = first_issue(&short);
    assert_eq!(
        (kind, field.as_deref()),
        (IssueKind::Invalid, Some("robot.lengths"))
    );
    let wrong_len = MINIMAL.replace("masses = [1.0, 1.0]", "masses = [1.0, 1.0, 1.0]");
    assert!(first_issue(&wrong_len).2.contains("expected 2"));
    let no_duration = MINIMAL.replace("rate_max = [1.0, 1.0]", "");
    assert_eq!(
        first_issue(&no_duration).1.as_deref(),
        Some("initial_guess.duration")
    );
    let margins = MINIMAL.replace(
        "rate_max = [1.0, 1.0]",
        "rate_max = [1.0, 1.0]\nsingularity_margins = [0.1, 0.1]",
    );
    assert_eq!(
        first_issue(&margins).1.as_deref(),
        Some("limits.singularity_margins")
    );
}
