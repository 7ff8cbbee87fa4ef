//! Start/target pairs around a base problem, each a validated problem.
//!
//! A task is the base problem file with `task.start` and the target
//! replaced, parsed and validated exactly as a user's file would be, so a
//! sampled task that is out of reach, outside the workspace or that the
//! limits cannot hold is rejected and another one drawn. The draws follow
//! from the seed alone.
//!
//! - Parallel manipulator with a workspace box: start and target uniform
//!   in the box shrunk by 10 % of its size on each side.
//! - Otherwise (the serial arm): the start's coordinates are the base
//!   start's plus `U(−0.25, 0.25)` rad each, a Cartesian target the base
//!   target plus `U(−0.35, 0.35)` m per axis (a joint target the base's
//!   plus `U(−0.25, 0.25)` rad): the region of the workspace around the
//!   base task, where the base's guess (its elbow and orientation) fits.

use toml_edit::{value, Array, DocumentMut};

use super::rng::SplitMix64;
use crate::ocp::{Problem, Target};
use crate::problem::ProblemError;
use crate::robot::Robot;

/// Draws per task before giving up.
pub const MAX_DRAWS: usize = 200;

/// One sampled task.
#[derive(Debug, Clone)]
pub struct SampledTask {
    pub id: usize,
    pub problem: Problem,
    /// The file text the task was validated from.
    pub text: String,
}

/// Why tasks cannot be sampled.
#[derive(Debug, thiserror::Error)]
pub enum TaskError {
    #[error("the base problem file is not valid TOML: {0}")]
    Toml(String),
    #[error(
        "task {id}: no valid start/target pair in {MAX_DRAWS} draws; the last draw's error: {last}"
    )]
    NoValidDraw { id: usize, last: Box<ProblemError> },
}

fn array(v: &[f64]) -> Array {
    v.iter().copied().collect()
}

/// Draws a start and a target for `base`.
fn draw(base: &Problem, rng: &mut SplitMix64) -> (Vec<f64>, Target) {
    if let (Robot::Parallel(_), Some(ws)) = (&base.robot, &base.limits.workspace) {
        let mut point = || -> [f64; 2] {
            let mut p = [0.0; 2];
            for a in 0..2 {
                let m = 0.1 * (ws.max[a] - ws.min[a]);
                p[a] = rng.range(ws.min[a] + m, ws.max[a] - m);
            }
            p
        };
        let s = point();
        return (s.to_vec(), Target::Position(point()));
    }
    let start = base
        .task
        .start
        .iter()
        .map(|q| q + rng.range(-0.25, 0.25))
        .collect();
    let target = match &base.task.target {
        Target::Position(p) => {
            Target::Position([p[0] + rng.range(-0.35, 0.35), p[1] + rng.range(-0.35, 0.35)])
        }
        Target::Joints(q) => Target::Joints(q.iter().map(|x| x + rng.range(-0.25, 0.25)).collect()),
    };
    (start, target)
}

/// The base file `doc` with its start and target replaced, validated.
pub fn with_task(
    doc: &DocumentMut,
    file: &str,
    base: &Problem,
    id: usize,
    start: &[f64],
    target: &Target,
) -> Result<SampledTask, ProblemError> {
    let mut d = doc.clone();
    d["name"] = value(format!("{}-task-{id}", base.name));
    d["task"]["start"] = value(array(start));
    if let Some(t) = d["task"].as_table_mut() {
        // Via points belong to the base task's path, not to a new one.
        for key in [
            "via_points",
            "via_indices",
            "target_position",
            "target_joints",
        ] {
            t.remove(key);
        }
    }
    match target {
        Target::Position(p) => d["task"]["target_position"] = value(array(p)),
        Target::Joints(q) => d["task"]["target_joints"] = value(array(q)),
    }
    let text = d.to_string();
    let problem = crate::problem::parse(&text, &format!("{file} (task {id})"), &base.name)?;
    Ok(SampledTask { id, problem, text })
}

/// The parsed base file.
pub fn document(base_text: &str) -> Result<DocumentMut, TaskError> {
    base_text
        .parse()
        .map_err(|e: toml_edit::TomlError| TaskError::Toml(e.to_string()))
}

/// Samples `count` tasks from `base` (its file text `base_text`, shown in
/// errors as `file`), deterministically for `seed`. Task `i` depends only on
/// the seed and `i`'s predecessors, so a shard draws the same tasks.
pub fn sample(
    base_text: &str,
    file: &str,
    base: &Problem,
    count: usize,
    seed: u64,
) -> Result<Vec<SampledTask>, TaskError> {
    let doc: DocumentMut = base_text
        .parse()
        .map_err(|e: toml_edit::TomlError| TaskError::Toml(e.to_string()))?;
    let mut rng = SplitMix64::new(seed);
    let mut tasks = Vec::with_capacity(count);
    for id in 0..count {
        let mut last = None;
        let mut found = None;
        for _ in 0..MAX_DRAWS {
            let (start, target) = draw(base, &mut rng);
            match with_task(&doc, file, base, id, &start, &target) {
                Ok(t) => {
                    found = Some(t);
                    break;
                }
                Err(e) => last = Some(e),
            }
        }
        match found {
            Some(t) => tasks.push(t),
            None => {
                return Err(TaskError::NoValidDraw {
                    id,
                    last: Box::new(last.expect("at least one draw")),
                })
            }
        }
    }
    Ok(tasks)
}
