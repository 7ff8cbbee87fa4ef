//! From a [`ProblemFile`] as written to a checked [`Problem`]: dimensions
//! agree, numbers are finite, masses and lengths positive, limits ordered,
//! the start admissible, target and via points reachable, and the initial
//! guess resolvable. Every issue names its field.

use super::checker::{Checker, Rule};
use super::file::*;
use crate::ocp::guess::{cycloid_duration, trapezoid_duration};
use crate::ocp::*;
use crate::robot::{ParallelManipulator, Robot, SerialArm};

/// The first two entries of a vector checked to have two.
fn pair(v: &[f64]) -> [f64; 2] {
    [v[0], v[1]]
}

/// The largest number of steps accepted.
pub const MAX_STEPS: usize = 100_000;

/// Validates `file`; `default_name` names a problem without `name`.
pub(super) fn validate(
    file: ProblemFile,
    default_name: &str,
) -> Result<Problem, Vec<(String, String)>> {
    let mut ck = Checker::default();
    let Some(robot) = robot(&mut ck, &file.robot) else {
        return Err(ck.issues);
    };
    let n = robot.dof();
    let grid = grid(&mut ck, &file.grid);
    let limits = limits(&mut ck, &file.limits, &robot);
    let task = task(&mut ck, &file.task, n, grid.steps);
    if let Err(e) = file.tolerances.validate() {
        ck.fail("tolerances", e);
    }
    let s = &file.solver;
    for (table, checked) in [
        ("ald", s.ald.validate()),
        ("sqp", s.sqp.validate()),
        ("penalty", s.penalty.validate()),
        ("ipopt", s.ipopt.validate()),
    ] {
        // Each backend's message starts with the field it names.
        if let Err(e) = checked {
            let field = e.split_whitespace().next().unwrap_or("").to_string();
            ck.fail(format!("solver.{table}.{field}"), e);
        }
    }
    let (Some(limits), Some(task)) = (limits, task) else {
        return Err(ck.issues);
    };
    let cost = cost(&mut ck, &file.cost, n, &limits);
    if !ck.is_clean() {
        return Err(ck.issues);
    }
    feasibility(&mut ck, &robot, &task, &limits, &grid);
    if !ck.is_clean() {
        return Err(ck.issues);
    }
    let guess = guess(
        &mut ck,
        &file.initial_guess,
        &robot,
        &task,
        &limits,
        grid.steps,
    );
    if !ck.is_clean() {
        return Err(ck.issues);
    }
    Ok(Problem {
        name: file.name.unwrap_or_else(|| default_name.to_string()),
        description: file.description,
        robot,
        task,
        grid,
        limits,
        cost: cost.expect("checked"),
        guess: guess.expect("checked"),
        tolerances: file.tolerances,
        solver: SolverSettings {
            ald: file.solver.ald,
            sqp: file.solver.sqp,
            penalty: file.solver.penalty,
            ipopt: file.solver.ipopt,
        },
    })
}

fn robot(ck: &mut Checker, r: &RobotFile) -> Option<Robot> {
    let (other, kind) = match r.kind {
        RobotKind::Serial => (r.parallel_fields().to_vec(), "serial"),
        RobotKind::Parallel => (r.serial_fields().to_vec(), "parallel"),
    };
    for (field, set) in other {
        if set {
            ck.fail(
                format!("robot.{field}"),
                format!("does not apply to a robot of kind \"{kind}\""),
            );
        }
    }
    let gravity = r.gravity.unwrap_or(9.81);
    let ok = ck.is_clean() & ck.scalar("robot.gravity", gravity, Rule::Finite);
    match r.kind {
        RobotKind::Serial => serial_arm(ck, r, gravity, ok),
        RobotKind::Parallel => parallel_manipulator(ck, r, gravity, ok),
    }
}

/// The serial arm of `r` (its gravity checked; `ok` whether the fields
/// so far were).
fn serial_arm(ck: &mut Checker, r: &RobotFile, gravity: f64, mut ok: bool) -> Option<Robot> {
    let (Some(lengths), Some(masses), Some(inertias)) = (&r.lengths, &r.masses, &r.inertias) else {
        for (field, v) in [
            ("lengths", &r.lengths),
            ("masses", &r.masses),
            ("inertias", &r.inertias),
        ] {
            if v.is_none() {
                ck.fail(
                    "robot",
                    format!("missing field `{field}`, required for a serial arm"),
                );
            }
        }
        return None;
    };
    let n = lengths.len();
    if n < 2 {
        ck.fail(
            "robot.lengths",
            format!("a serial arm needs at least 2 links, got {n}"),
        );
        return None;
    }
    let link = "link";
    let size = Rule::Physical { zero: false };
    ok &= ck.vector("robot.lengths", lengths, n, link, size);
    ok &= ck.vector("robot.masses", masses, n, link, size);
    ok &= ck.vector(
        "robot.inertias",
        inertias,
        n,
        link,
        Rule::Physical { zero: true },
    );
    let mut opt = |field: &str, v: &Option<Vec<f64>>, default: f64, rule: Rule| -> Vec<f64> {
        match v {
            Some(v) => {
                ok &= ck.vector(field, v, n, "joint", rule);
                v.clone()
            }
            None => vec![default; n],
        }
    };
    let viscous_friction = opt(
        "robot.viscous_friction",
        &r.viscous_friction,
        0.0,
        Rule::NonNegative,
    );
    let coulomb_friction = opt(
        "robot.coulomb_friction",
        &r.coulomb_friction,
        0.0,
        Rule::NonNegative,
    );
    let gear_ratio = opt("robot.gear_ratio", &r.gear_ratio, 1.0, Rule::Positive);
    let rotor_inertia = opt(
        "robot.rotor_inertia",
        &r.rotor_inertia,
        0.0,
        Rule::NonNegative,
    );
    let rotor_damping = opt(
        "robot.rotor_damping",
        &r.rotor_damping,
        0.0,
        Rule::NonNegative,
    );
    let coulomb_smoothing = r.coulomb_smoothing.unwrap_or(0.01);
    ok &= ck.scalar("robot.coulomb_smoothing", coulomb_smoothing, Rule::Positive);
    ok.then(|| {
        Robot::Serial(SerialArm {
            lengths: lengths.clone(),
            masses: masses.clone(),
            inertias: inertias.clone(),
            viscous_friction,
            coulomb_friction,
            coulomb_smoothing,
            gravity,
            gear_ratio,
            rotor_inertia,
            rotor_damping,
        })
    })
}

/// The parallel manipulator of `r` (its gravity checked; `ok` whether
/// the fields so far were).
fn parallel_manipulator(
    ck: &mut Checker,
    r: &RobotFile,
    gravity: f64,
    mut ok: bool,
) -> Option<Robot> {
    let mut get = |field: &str, v: Option<f64>, rule: Rule| -> f64 {
        match v {
            Some(x) => {
                ok &= ck.scalar(&format!("robot.{field}"), x, rule);
                x
            }
            None => {
                ck.fail(
                    "robot",
                    format!("missing field `{field}`, required for the parallel manipulator"),
                );
                ok = false;
                f64::NAN
            }
        }
    };
    let (size, size_or_zero) = (
        Rule::Physical { zero: false },
        Rule::Physical { zero: true },
    );
    let p = ParallelManipulator {
        platform_radius: get("platform_radius", r.platform_radius, size),
        base_radius: get("base_radius", r.base_radius, size),
        leg_length: get("leg_length", r.leg_length, size),
        platform_mass: get("platform_mass", r.platform_mass, size),
        slider_mass: get("slider_mass", r.slider_mass, size_or_zero),
        leg_mass: get("leg_mass", r.leg_mass, size_or_zero),
        gravity,
    };
    ok.then_some(Robot::Parallel(p))
}

fn grid(ck: &mut Checker, g: &GridFile) -> Grid {
    if g.steps == 0 {
        ck.fail("grid.steps", "must be at least 1");
    } else if g.steps > MAX_STEPS {
        ck.fail(
            "grid.steps",
            format!(
                "{} is more than the {MAX_STEPS} steps trajbench accepts",
                g.steps
            ),
        );
    }
    Grid {
        steps: g.steps,
        time_grid: g.time_grid,
        quadrature: g.quadrature,
        transcription: g.transcription,
    }
}

/// `round(l N / (L+1))`, halves away from zero (docs/formulation.md §2.3).
pub fn default_via_indices(count: usize, steps: usize) -> Vec<usize> {
    (1..=count)
        .map(|l| ((l * steps) as f64 / (count + 1) as f64).round() as usize)
        .collect()
}

fn task(ck: &mut Checker, t: &TaskFile, n: usize, steps: usize) -> Option<Task> {
    let mut ok = ck.vector("task.start", &t.start, n, "coordinate", Rule::Finite);
    let target = match (&t.target_position, &t.target_joints) {
        (Some(p), None) => {
            if !ck.vector("task.target_position", p, 2, "axis", Rule::Finite) {
                return None;
            }
            Target::Position(pair(p))
        }
        (None, Some(q)) => {
            ok &= ck.vector("task.target_joints", q, n, "coordinate", Rule::Finite);
            Target::Joints(q.clone())
        }
        (Some(_), Some(_)) => {
            ck.fail(
                "task.target_joints",
                "give either target_position or target_joints, not both",
            );
            return None;
        }
        (None, None) => {
            ck.fail(
                "task",
                "missing the target: give target_position (Cartesian, m) or target_joints",
            );
            return None;
        }
    };
    for (l, p) in t.via_points.iter().enumerate() {
        ok &= ck.vector(&format!("task.via_points[{l}]"), p, 2, "axis", Rule::Finite);
    }
    let count = t.via_points.len();
    let indices = match &t.via_indices {
        Some(idx) => {
            if idx.len() != count {
                ck.fail(
                    "task.via_indices",
                    format!("has {} entries for {count} via points", idx.len()),
                );
                return None;
            }
            idx.clone()
        }
        None => default_via_indices(count, steps),
    };
    let origin = if t.via_indices.is_some() {
        "task.via_indices"
    } else {
        "task.via_points"
    };
    for (l, &k) in indices.iter().enumerate() {
        if k == 0 || k >= steps {
            ck.fail(
                format!("{origin}[{l}]"),
                format!("via point {l} falls on sample {k}, outside 1..{} (N = {steps} steps); the start and end are fixed", steps.saturating_sub(1)),
            );
            ok = false;
        } else if l > 0 && k <= indices[l - 1] {
            ck.fail(
                format!("{origin}[{l}]"),
                format!(
                    "sample indices must increase, got {} then {k}",
                    indices[l - 1]
                ),
            );
            ok = false;
        }
    }
    ok.then(|| Task {
        start: t.start.clone(),
        target,
        via: t
            .via_points
            .iter()
            .zip(indices)
            .map(|(p, index)| ViaPoint {
                position: pair(p),
                index,
            })
            .collect(),
    })
}

fn ordered(ck: &mut Checker, field_min: &str, field_max: &str, min: &[f64], max: &[f64]) -> bool {
    let mut ok = true;
    for (i, (a, b)) in min.iter().zip(max).enumerate() {
        if a >= b {
            ck.fail(
                format!("{field_min}[{i}]"),
                format!("{a} must be below {field_max}[{i}] = {b}"),
            );
            ok = false;
        }
    }
    ok
}

/// The actuator limits: `effort_max`, and `effort_min` (by default
/// `−effort_max`, which then must be positive), ordered.
fn effort(ck: &mut Checker, l: &LimitsFile, n: usize) -> Option<Interval<Vec<f64>>> {
    let act = "actuator";
    match (&l.effort_min, &l.effort_max) {
        (_, Some(max)) => {
            let max_ok = ck.vector("limits.effort_max", max, n, act, Rule::Finite);
            let min = match &l.effort_min {
                Some(min) => ck
                    .vector("limits.effort_min", min, n, act, Rule::Finite)
                    .then(|| min.clone()),
                None => Some(max.iter().map(|v| -v).collect()),
            };
            match (max_ok, min) {
                (true, Some(min)) => {
                    let field = if l.effort_min.is_some() {
                        "limits.effort_min"
                    } else {
                        "limits.effort_max"
                    };
                    if l.effort_min.is_none() {
                        for (i, &m) in max.iter().enumerate() {
                            if m <= 0.0 {
                                ck.fail(format!("limits.effort_max[{i}]"), format!("must be > 0 when effort_min is not given (it defaults to −effort_max), got {m}"));
                            }
                        }
                    } else {
                        ordered(ck, field, "limits.effort_max", &min, max);
                    }
                    Some(Interval {
                        min,
                        max: max.clone(),
                    })
                }
                _ => None,
            }
        }
        (Some(_), None) => {
            ck.fail("limits.effort_min", "is given without limits.effort_max");
            None
        }
        (None, None) => None,
    }
}

/// A pair `limits.{name}_min`, `limits.{name}_max` of `len` finite
/// entries (`what` each): both given and ordered, or neither.
fn min_max(
    ck: &mut Checker,
    name: &str,
    (min, max): (&Option<Vec<f64>>, &Option<Vec<f64>>),
    len: usize,
    what: &str,
) -> Option<(Vec<f64>, Vec<f64>)> {
    let (min_field, max_field) = (format!("limits.{name}_min"), format!("limits.{name}_max"));
    match (min, max) {
        (Some(min), Some(max)) => {
            let ok = ck.vector(&min_field, min, len, what, Rule::Finite)
                & ck.vector(&max_field, max, len, what, Rule::Finite);
            (ok && ordered(ck, &min_field, &max_field, min, max))
                .then(|| (min.clone(), max.clone()))
        }
        (None, None) => None,
        (Some(_), None) => {
            ck.fail(min_field, format!("is given without {max_field}"));
            None
        }
        (None, Some(_)) => {
            ck.fail(max_field, format!("is given without {min_field}"));
            None
        }
    }
}

fn limits(ck: &mut Checker, l: &LimitsFile, robot: &Robot) -> Option<Limits> {
    let n = robot.dof();
    let before = ck.issues.len();
    let act = "actuator";
    let effort = effort(ck, l, n);
    let rate_max = ck.opt_vector("limits.rate_max", &l.rate_max, n, act, Rule::Positive);
    let acceleration_max = ck.opt_vector(
        "limits.acceleration_max",
        &l.acceleration_max,
        n,
        "coordinate",
        Rule::Positive,
    );
    let h_min = l.step_min.unwrap_or(1e-3);
    let h_max = l.step_max.unwrap_or(f64::INFINITY);
    ck.scalar("limits.step_min", h_min, Rule::Positive);
    if l.step_max.is_some() && ck.scalar("limits.step_max", h_max, Rule::Positive) && h_min > h_max
    {
        ck.fail(
            "limits.step_min",
            format!("{h_min} s is above limits.step_max = {h_max} s"),
        );
    }
    let coordinates = min_max(
        ck,
        "coordinate",
        (&l.coordinate_min, &l.coordinate_max),
        n,
        "coordinate",
    )
    .map(|(min, max)| Interval { min, max });
    // `pair` needs the two entries the checks demand.
    let workspace = min_max(
        ck,
        "workspace",
        (&l.workspace_min, &l.workspace_max),
        2,
        "axis",
    )
    .map(|(min, max)| Interval {
        min: pair(&min),
        max: pair(&max),
    });
    if let Some(t) = l.total_time_max {
        ck.scalar("limits.total_time_max", t, Rule::Positive);
    }
    let mut margins = None;
    if let Some(m) = &l.singularity_margins {
        if matches!(robot, Robot::Serial(_)) {
            ck.fail(
                "limits.singularity_margins",
                "applies to the parallel manipulator only",
            );
        } else {
            if ck.vector("limits.singularity_margins", m, 2, "margin", Rule::Positive) {
                margins = Some(pair(m));
            }
        }
    }
    (ck.issues.len() == before).then_some(Limits {
        effort,
        rate_max,
        acceleration_max,
        step: Interval {
            min: h_min,
            max: h_max,
        },
        coordinates,
        workspace,
        total_time_max: l.total_time_max,
        singularity_margins: margins,
    })
}

fn cost(ck: &mut Checker, c: &CostFile, n: usize, limits: &Limits) -> Option<Cost> {
    let before = ck.issues.len();
    let effort_weights = match &c.effort_weights {
        Some(u) => {
            ck.vector("cost.effort_weights", u, n, "actuator", Rule::NonNegative);
            u.clone()
        }
        None => match &limits.effort {
            Some(e) => e
                .min
                .iter()
                .zip(&e.max)
                .map(|(a, b)| 1.0 / a.abs().max(b.abs()).powi(2))
                .collect(),
            None => vec![0.0; n],
        },
    };
    let rate_weights = match &c.rate_weights {
        Some(q) => {
            ck.vector("cost.rate_weights", q, n, "coordinate", Rule::NonNegative);
            q.clone()
        }
        None => vec![0.0; n],
    };
    let time_weight = c.time_weight.unwrap_or(1.0);
    ck.scalar("cost.time_weight", time_weight, Rule::NonNegative);
    let singularity_weight = c.singularity_weight.unwrap_or(0.0);
    ck.scalar(
        "cost.singularity_weight",
        singularity_weight,
        Rule::NonNegative,
    );
    let centring = match &c.centring_weights {
        Some(w) => {
            ck.vector(
                "cost.centring_weights",
                w,
                n,
                "coordinate",
                Rule::NonNegative,
            );
            match &limits.coordinates {
                Some(lim) => Some((
                    w.clone(),
                    lim.min
                        .iter()
                        .zip(&lim.max)
                        .map(|(a, b)| 0.5 * (a + b))
                        .collect(),
                )),
                None => {
                    ck.fail(
                        "cost.centring_weights",
                        "needs limits.coordinate_min and coordinate_max: it centres q between them",
                    );
                    None
                }
            }
        }
        None => None,
    };
    (ck.issues.len() == before).then_some(Cost {
        effort_weights,
        rate_weights,
        time_weight,
        singularity_weight,
        centring,
    })
}

fn guess(
    ck: &mut Checker,
    g: &GuessFile,
    robot: &Robot,
    task: &Task,
    limits: &Limits,
    steps: usize,
) -> Option<GuessSpec> {
    let n = robot.dof();
    let before = ck.issues.len();
    let profile = g.profile.unwrap_or(match robot {
        Robot::Serial(_) => GuessProfile::Cycloidal,
        Robot::Parallel(_) => GuessProfile::Trapezoidal,
    });
    let posture = ck.opt_vector(
        "initial_guess.posture",
        &g.posture,
        n,
        "coordinate",
        Rule::Finite,
    );
    let jerk = ck.opt_vector(
        "initial_guess.jerk_max",
        &g.jerk_max,
        n,
        "coordinate",
        Rule::Positive,
    );
    for (field, v) in [
        ("initial_guess.duration", g.duration),
        ("initial_guess.speed", g.speed),
        ("initial_guess.acceleration", g.acceleration),
    ] {
        if let Some(v) = v {
            ck.scalar(field, v, Rule::Positive);
        }
    }
    if let Some(o) = g.orientation {
        ck.scalar("initial_guess.orientation", o, Rule::Finite);
    }
    if ck.issues.len() != before {
        return None;
    }
    let start = &task.start;
    let goal = guess_goal(ck, g, robot, task, posture)?;
    let delta: Vec<f64> = goal.iter().zip(start).map(|(g, s)| g - s).collect();
    let (speed, acceleration) = match profile {
        GuessProfile::Cycloidal => (0.0, 0.0),
        GuessProfile::Trapezoidal => {
            let min = |v: &Option<Vec<f64>>| {
                v.as_ref()
                    .map(|v| v.iter().cloned().fold(f64::INFINITY, f64::min))
            };
            let speed = g.speed.or_else(|| min(&limits.rate_max));
            let acc = g.acceleration.or_else(|| min(&limits.acceleration_max));
            match (speed, acc) {
                (Some(s), Some(a)) => (s, a),
                (None, _) => {
                    ck.fail("initial_guess.speed", "is required for the trapezoidal profile (there is no limits.rate_max to take it from)");
                    return None;
                }
                (_, None) => {
                    ck.fail("initial_guess.acceleration", "is required for the trapezoidal profile (there is no limits.acceleration_max to take it from)");
                    return None;
                }
            }
        }
    };
    let duration = match (g.duration, profile) {
        (Some(t), _) => t,
        (None, GuessProfile::Cycloidal) => {
            // Rate limits bound q̇ only where J_a = I (the serial arm).
            let rate = match robot {
                Robot::Serial(_) => limits.rate_max.as_deref(),
                Robot::Parallel(_) => None,
            };
            match cycloid_duration(
                &delta,
                rate,
                limits.acceleration_max.as_deref(),
                jerk.as_deref(),
            ) {
                Some(t) => t,
                None => {
                    ck.fail("initial_guess.duration", "is required: there are no rate, acceleration or jerk limits to derive the cycloid's duration from");
                    return None;
                }
            }
        }
        (None, GuessProfile::Trapezoidal) => {
            let d = delta.iter().map(|d| d * d).sum::<f64>().sqrt();
            trapezoid_duration(d, speed, acceleration)
        }
    };
    // A task that does not move still needs a grid.
    let duration = if duration > 0.0 {
        duration
    } else {
        steps as f64 * limits.step.min
    };
    Some(GuessSpec {
        profile,
        goal,
        duration,
        speed,
        acceleration,
    })
}

/// The posture the initial guess moves to: `initial_guess.posture`, the
/// joint target, or the inverse kinematics of a Cartesian target (at the
/// guess's or the start's orientation, on the start's elbow).
fn guess_goal(
    ck: &mut Checker,
    g: &GuessFile,
    robot: &Robot,
    task: &Task,
    posture: Option<Vec<f64>>,
) -> Option<Vec<f64>> {
    let (n, start) = (robot.dof(), &task.start);
    match (posture, &task.target, robot) {
        (Some(p), _, _) => Some(p),
        (None, Target::Joints(q), _) => Some(q.clone()),
        (None, Target::Position(p), Robot::Parallel(_)) => Some(p.to_vec()),
        (None, Target::Position(p), Robot::Serial(arm)) => {
            if n > 3 {
                ck.fail("initial_guess.posture", format!("is required for a {n}-link arm with a Cartesian target (inverse kinematics is built in for n ≤ 3)"));
                return None;
            }
            let phi = g.orientation.unwrap_or_else(|| start.iter().sum());
            let elbow = g
                .elbow
                .map_or(if start[1] < 0.0 { -1.0 } else { 1.0 }, |e| e.sign());
            match arm.inverse_kinematics(*p, phi, elbow) {
                Some(q) => Some(q),
                None => {
                    let whence = if g.orientation.is_some() {
                        ""
                    } else {
                        " (the start's: the sum of task.start's angles)"
                    };
                    // Angles beyond a turn are most likely degrees.
                    let degrees = if start.iter().any(|q| q.abs() > std::f64::consts::TAU) {
                        "; angles are in radians, and task.start's look like degrees"
                    } else {
                        ""
                    };
                    ck.fail(
                        if g.orientation.is_some() { "initial_guess.orientation" } else { "task.target_position" },
                        format!("no posture reaches ({}, {}) m with end-effector orientation {:.2}°{whence}: set initial_guess.orientation or initial_guess.posture{degrees}", p[0], p[1], phi.to_degrees()),
                    );
                    None
                }
            }
        }
    }
}

/// Checks that need the whole problem: reachability and an admissible start.
fn feasibility(ck: &mut Checker, robot: &Robot, task: &Task, limits: &Limits, grid: &Grid) {
    let mut points: Vec<(String, [f64; 2])> = Vec::new();
    if let Target::Position(p) = task.target {
        points.push(("task.target_position".into(), p));
    }
    for (l, v) in task.via.iter().enumerate() {
        points.push((format!("task.via_points[{l}]"), v.position));
    }
    match robot {
        Robot::Serial(arm) => {
            let (r_in, r_out) = arm.reach_annulus();
            for (field, p) in &points {
                let r = p[0].hypot(p[1]);
                if r > r_out * (1.0 + 1e-12) || r < r_in * (1.0 - 1e-12) {
                    ck.fail(field.clone(), format!("({}, {}) m is out of reach: its distance {r:.4} m from the base lies outside the arm's reach [{r_in:.4}, {r_out:.4}] m", p[0], p[1]));
                }
            }
        }
        Robot::Parallel(pkm) => {
            points.push(("task.start".into(), [task.start[0], task.start[1]]));
            if let Target::Joints(q) = &task.target {
                points.push(("task.target_joints".into(), [q[0], q[1]]));
            }
            let off = pkm.platform_radius - pkm.base_radius;
            for (field, p) in &points {
                let u = [p[0] + off, p[0] - off];
                if u.iter().any(|u| u.abs() >= pkm.leg_length) {
                    ck.fail(field.clone(), format!("platform position ({}, {}) m cannot be reached: a leg of length {} m cannot span the horizontal offsets ({:.4}, {:.4}) m to its slider line", p[0], p[1], pkm.leg_length, u[0], u[1]));
                } else if let Some([e1, e2]) = limits.singularity_margins {
                    let (m1, m2) = (pkm.leg_margin(p), pkm.jacobian_determinant(p).powi(2));
                    if m1 < e1 || m2 < e2 {
                        ck.fail(field.clone(), format!("platform position ({}, {}) m violates the singularity margins: (y−y1)(y−y2) = {m1:.4} (≥ {e1} required), det J² = {m2:.4} (≥ {e2} required)", p[0], p[1]));
                    }
                }
            }
        }
    }
    if let Some(lim) = &limits.coordinates {
        let mut check = |field: &str, q: &[f64]| {
            for j in 0..q.len() {
                if q[j] < lim.min[j] || q[j] > lim.max[j] {
                    ck.fail(
                        format!("{field}[{j}]"),
                        format!(
                            "{} lies outside the coordinate limits [{}, {}]",
                            q[j], lim.min[j], lim.max[j]
                        ),
                    );
                }
            }
        };
        check("task.start", &task.start);
        if let Target::Joints(q) = &task.target {
            check("task.target_joints", q);
        }
    }
    if let Some(b) = &limits.workspace {
        let mut pts = vec![("task.start".to_string(), robot.end_effector(&task.start))];
        match &task.target {
            Target::Position(p) => pts.push(("task.target_position".into(), *p)),
            Target::Joints(q) => pts.push(("task.target_joints".into(), robot.end_effector(q))),
        }
        for (l, v) in task.via.iter().enumerate() {
            pts.push((format!("task.via_points[{l}]"), v.position));
        }
        for (field, p) in pts {
            if (0..2).any(|a| p[a] < b.min[a] || p[a] > b.max[a]) {
                ck.fail(field, format!("end-effector position ({:.4}, {:.4}) m lies outside the workspace box [{}, {}] × [{}, {}] m", p[0], p[1], b.min[0], b.max[0], b.min[1], b.max[1]));
            }
        }
    }
    if let Some(lim) = &limits.effort {
        // The task starts (and a joint target ends) at rest: the robot must
        // be held there against gravity, τ = ID(q, 0, 0).
        let mut postures = vec![("task.start", task.start.clone())];
        if let Target::Joints(q) = &task.target {
            postures.push(("task.target_joints", q.clone()));
        }
        let zeros = vec![0.0; task.start.len()];
        for (field, q) in postures {
            let mut tau = vec![0.0; robot.n_actuators()];
            robot.inverse_dynamics(&q, &zeros, &zeros, &mut tau);
            for (j, &t) in tau.iter().enumerate() {
                if t > lim.max[j] || t < lim.min[j] {
                    ck.fail(
                        "limits.effort_max",
                        format!(
                            "the efforts cannot hold the robot at rest against gravity at {field}: actuator {} needs {t:.4}, outside [{}, {}]",
                            j + 1, lim.min[j], lim.max[j]
                        ),
                    );
                }
            }
        }
    }
    if let Some(t_max) = limits.total_time_max {
        let t_min = grid.steps as f64 * limits.step.min;
        if t_min > t_max {
            ck.fail(
                "limits.total_time_max",
                format!(
                    "{t_max} s is below N · step_min = {} · {} = {t_min} s: no time grid fits",
                    grid.steps, limits.step.min
                ),
            );
        }
    }
}
