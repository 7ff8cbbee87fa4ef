//! Datasets of offline optima (docs/formulation.md §5): every sample `k < N` of
//! every solved task is a row with the columns `(p_k, ṗ_k, p_T)` and outputs
//! `(τ_k⁻, h_k)`.
//!
//! The target `p_T` is a column beside the thesis's `(p_k, ṗ_k)`: with
//! tasks that differ in their targets, `(p_k, ṗ_k) ↦ (τ_k, h_k)` is not a
//! function, and the online planner is asked to plan *to a target*. The
//! network's inputs are computed from the columns and the sample's place
//! on the grid ([`super::features`]).
//!
//! Files: `data.csv` with the header
//! `task,sample,px,py,vx,vy,target_x,target_y,tau1,…,taun,h`, rows sorted by
//! task then sample, numbers in Rust's shortest round-trip form; and
//! `data.failures.csv` (`task,status,message`) listing every task that did
//! not converge — failed tasks are listed, never silently dropped.

use std::path::{Path, PathBuf};
use std::time::Duration;

use num_dual::Dual64;
use rayon::prelude::*;
use trajbench_solvers::observer::Silent;
use trajbench_solvers::{SolveOptions, Status};

use super::tasks::SampledTask;
use crate::ocp::Target;
use crate::suite::SolverName;

/// One row of a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct Row {
    pub task: usize,
    pub sample: usize,
    /// End-effector position `p_k` and velocity `ṗ_k = J(q_k) q̇_k`.
    pub p: [f64; 2],
    pub pd: [f64; 2],
    /// The task's target position.
    pub target: [f64; 2],
    /// Efforts `τ_k⁻` at the step's start.
    pub tau: Vec<f64>,
    /// Step length `h_k`.
    pub h: f64,
}

/// What solving one task gave.
#[derive(Debug, Clone, PartialEq)]
pub enum TaskOutcome {
    Solved(Vec<Row>),
    Failed { status: String, message: String },
}

/// A slice `index` (1-based) of `count` of a dataset's tasks.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let (i, m) = s
            .split_once('/')
            .ok_or_else(|| format!("'{s}': a shard is I/M, e.g. 2/8"))?;
        let parse = |x: &str| {
            x.trim()
                .parse::<usize>()
                .map_err(|_| format!("'{s}': I and M must be positive integers"))
        };
        let (index, count) = (parse(i)?, parse(m)?);
        if count == 0 || index == 0 || index > count {
            return Err(format!("'{s}': need 1 ≤ I ≤ M"));
        }
        Ok(Self { index, count })
    }
}

impl Shard {
    /// The task ids of this shard among `total`: a contiguous slice.
    pub fn range(&self, total: usize) -> std::ops::Range<usize> {
        (self.index - 1) * total / self.count..self.index * total / self.count
    }
}

/// The rows of a solved task's trajectory.
pub fn rows_of(task: &SampledTask, traj: &crate::trajectory::Trajectory) -> Vec<Row> {
    let robot = &task.problem.robot;
    let target = match &task.problem.task.target {
        Target::Position(p) => *p,
        Target::Joints(q) => robot.end_effector(q),
    };
    (0..traj.h.len())
        .map(|k| {
            let q: Vec<Dual64> = traj.q[k]
                .iter()
                .zip(&traj.qd[k])
                .map(|(&q, &qd)| Dual64::new(q, qd))
                .collect();
            let p = robot.end_effector(&q);
            Row {
                task: task.id,
                sample: k,
                p: [p[0].re, p[1].re],
                pd: [p[0].eps, p[1].eps],
                target,
                tau: traj.tau[k].clone(),
                h: traj.h[k],
            }
        })
        .collect()
}

/// How each task is solved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solving {
    /// The backend, with the base problem's settings for it.
    pub solver: SolverName,
    /// Wall-time limit per task.
    pub max_time: Option<Duration>,
    /// Solve a variable-grid task on a uniform grid first and start the
    /// variable grid from its solution (`solve --grid-continuation`). The
    /// rows are those of the variable grid's optimum either way; from the
    /// other start a solve may reach another local optimum.
    pub grid_continuation: bool,
}

/// Solves every task in parallel (rayon; each solve is single-threaded and
/// deterministic, so the outcomes do not depend on the thread count), in
/// task order. `progress` is called as each task finishes.
pub fn solve_tasks(
    tasks: &[SampledTask],
    how: Solving,
    progress: &(dyn Fn(usize, &TaskOutcome) + Sync),
) -> Vec<(usize, TaskOutcome)> {
    tasks
        .par_iter()
        .map(|t| {
            let options = SolveOptions {
                tolerances: t.problem.tolerances,
                max_time: how.max_time,
            };
            let backend = how.solver.backend(&t.problem);
            let solved = if how.grid_continuation {
                crate::solve::solve_by_grid_continuation(
                    &t.problem,
                    &backend,
                    &options,
                    &mut Silent,
                )
            } else {
                crate::solve::solve(&t.problem, &backend, &options, &mut Silent)
            };
            let outcome = match solved {
                Ok(r) if r.status == Status::Converged => {
                    TaskOutcome::Solved(rows_of(t, &r.trajectory))
                }
                Ok(r) => TaskOutcome::Failed {
                    status: r.status.to_string(),
                    message: r.message,
                },
                Err(e) => TaskOutcome::Failed {
                    status: "error".into(),
                    message: e.to_string(),
                },
            };
            progress(t.id, &outcome);
            (t.id, outcome)
        })
        .collect()
}

/// The header of a dataset with `n` actuators.
pub fn header(n: usize) -> String {
    let mut h = "task,sample,px,py,vx,vy,target_x,target_y".to_string();
    for j in 1..=n {
        h.push_str(&format!(",tau{j}"));
    }
    h.push_str(",h");
    h
}

/// What a `dataset` run was: its base problem (name and a digest of its
/// text as read, `--set`s written in), seed, task count, backend and shard.
/// Saved beside the dataset as `<stem>.run.json`, so that `merge` can
/// check that its parts are the slices of one run.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunInfo {
    pub base: String,
    /// FNV-1a (64-bit) of the base problem's text, in hex.
    pub base_digest: String,
    pub seed: u64,
    pub tasks: usize,
    pub solver: SolverName,
    /// `[I, M]` for slice I of M; absent for the whole run.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<[usize; 2]>,
    /// Whether the tasks were solved by grid continuation; absent when
    /// not.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub grid_continuation: bool,
    /// How long the run took, where and when: not part of the run's
    /// identity (`merge` ignores it, and a merged file has none, since no
    /// single run wrote it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub timing: Option<RunTiming>,
}

/// The wall time of a `dataset` run and what it ran on.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunTiming {
    /// Wall time of solving every task (s).
    pub wall_s: f64,
    /// Worker threads.
    pub threads: usize,
    /// The machine's CPU and logical cores.
    pub cpu: String,
    pub cores: usize,
    /// When the run ended (UTC) and the commit it was built from.
    pub date: String,
    pub commit: String,
}

impl RunTiming {
    /// A run that took `wall_s` on `threads` threads, ending now.
    pub fn now(wall_s: f64, threads: usize) -> Self {
        let machine = crate::suite::Machine::current();
        Self {
            wall_s,
            threads,
            cpu: machine.cpu,
            cores: machine.cores,
            date: crate::suite::utc_now(),
            commit: crate::suite::current_commit(),
        }
    }
}

impl RunInfo {
    /// The description of a run of `tasks` tasks of the base problem
    /// `name` read as `text`, solved `how`.
    pub fn new(
        name: &str,
        text: &str,
        seed: u64,
        tasks: usize,
        how: &Solving,
        shard: Option<Shard>,
    ) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        for b in text.bytes() {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
        Self {
            base: name.to_string(),
            base_digest: format!("{h:016x}"),
            seed,
            tasks,
            solver: how.solver,
            shard: shard.map(|s| [s.index, s.count]),
            grid_continuation: how.grid_continuation,
            timing: None,
        }
    }
}

impl RunInfo {
    /// The run file beside the dataset `data`, checked as strictly as a
    /// problem file; `None` where there is none (a dataset written before
    /// run files, or by hand).
    pub fn beside(data: &Path) -> Result<Option<RunInfo>, String> {
        let path = run_info_path(data);
        if !path.exists() {
            return Ok(None);
        }
        let text = crate::fsio::read_capped(&path, crate::fsio::MAX_TEXT_FILE)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        serde_json::from_str(&text)
            .map(Some)
            .map_err(|e| format!("{}: not a dataset run file: {e}", path.display()))
    }
}

/// The run file beside a dataset file (`data.csv` → `data.run.json`).
pub fn run_info_path(data: &Path) -> PathBuf {
    let stem = data
        .file_stem()
        .map_or("data".into(), |s| s.to_string_lossy().into_owned());
    data.with_file_name(format!("{stem}.run.json"))
}

/// The failures file beside a dataset file (`data.csv` → `data.failures.csv`).
pub fn failures_path(data: &Path) -> PathBuf {
    let stem = data
        .file_stem()
        .map_or("data".into(), |s| s.to_string_lossy().into_owned());
    data.with_file_name(format!("{stem}.failures.csv"))
}

const FAILURES_HEADER: &str = "task,status,message";

fn csv_text(field: &str) -> String {
    format!("\"{}\"", field.replace('"', "\"\"").replace('\n', " "))
}

/// The text of the dataset and of its failures file.
pub fn render(outcomes: &[(usize, TaskOutcome)], n: usize) -> (String, String) {
    let mut data = header(n);
    data.push('\n');
    let mut failures = FAILURES_HEADER.to_string();
    failures.push('\n');
    for (id, o) in outcomes {
        match o {
            TaskOutcome::Solved(rows) => {
                for r in rows {
                    data.push_str(&format!(
                        "{},{},{:?},{:?},{:?},{:?},{:?},{:?}",
                        r.task,
                        r.sample,
                        r.p[0],
                        r.p[1],
                        r.pd[0],
                        r.pd[1],
                        r.target[0],
                        r.target[1]
                    ));
                    for t in &r.tau {
                        data.push_str(&format!(",{t:?}"));
                    }
                    data.push_str(&format!(",{:?}\n", r.h));
                }
            }
            TaskOutcome::Failed { status, message } => {
                failures.push_str(&format!("{id},{status},{}\n", csv_text(message)));
            }
        }
    }
    (data, failures)
}

/// Why shards cannot be merged.
#[derive(Debug, thiserror::Error)]
pub enum MergeError {
    #[error("{path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{0}: empty file, not a dataset")]
    Empty(String),
    #[error("{path}: its header differs from {first}'s")]
    Header { path: String, first: String },
    #[error("{path}:{line}: not a dataset row (task and sample must be integers)")]
    Row { path: String, line: usize },
    #[error("task {task} appears in two shards ({a} and {b})")]
    Duplicate { task: usize, a: String, b: String },
    #[error("{path}: {reason}")]
    Part { path: String, reason: String },
}

fn read(path: &Path) -> Result<String, MergeError> {
    crate::fsio::read_capped(path, crate::fsio::MAX_DATA_FILE).map_err(|reason| MergeError::Read {
        path: path.display().to_string(),
        reason,
    })
}

/// A CSV line keyed by (task, sample) for sorting.
type KeyedLine = ((usize, usize), String);

/// Lines of a CSV file after its header, keyed by (task, second key).
fn keyed_lines(
    path: &Path,
    text: &str,
    second_is_int: bool,
) -> Result<(String, Vec<KeyedLine>), MergeError> {
    let mut lines = text.lines();
    let head = lines
        .next()
        .ok_or_else(|| MergeError::Empty(path.display().to_string()))?;
    let mut out = Vec::new();
    for (i, l) in lines.enumerate() {
        let mut f = l.split(',');
        let bad = || MergeError::Row {
            path: path.display().to_string(),
            line: i + 2,
        };
        let task = f.next().and_then(|x| x.parse().ok()).ok_or_else(bad)?;
        let second = if second_is_int {
            f.next().and_then(|x| x.parse().ok()).ok_or_else(bad)?
        } else {
            0
        };
        out.push(((task, second), l.to_string()));
    }
    Ok((head.to_string(), out))
}

/// Checks that `parts` are the slices of one run, each once, and returns
/// that run's description with no shard: every part has its run file
/// (`<stem>.run.json`) and its failures file; the run files agree but for
/// the shard; the shards are `1/M … M/M` of one `M`; each part's tasks
/// lie in its slice, and together they are every task of the run.
fn one_run(parts: &[PathBuf]) -> Result<RunInfo, MergeError> {
    let part_err = |p: &Path, reason: String| MergeError::Part {
        path: p.display().to_string(),
        reason,
    };
    let mut infos = Vec::new();
    for p in parts {
        let rp = run_info_path(p);
        let text = read(&rp).map_err(|_| {
            part_err(p, format!("no run file {} beside it: merge takes the shards that `dataset --shard` writes", rp.display()))
        })?;
        let info: RunInfo = serde_json::from_str(&text)
            .map_err(|e| part_err(&rp, format!("not a dataset run file: {e}")))?;
        if !failures_path(p).is_file() {
            return Err(part_err(
                p,
                format!("no failures file {} beside it", failures_path(p).display()),
            ));
        }
        infos.push(info);
    }
    let whole = |i: &RunInfo| RunInfo {
        shard: None,
        timing: None,
        ..i.clone()
    };
    let first = whole(&infos[0]);
    let Some(count) = infos[0].shard.map(|s| s[1]) else {
        return Err(part_err(
            &parts[0],
            "a whole run, not a shard: nothing to merge".into(),
        ));
    };
    let mut seen = vec![false; count];
    for (p, info) in parts.iter().zip(&infos) {
        if whole(info) != first {
            return Err(part_err(
                p,
                format!(
                    "a shard of another run than {} (base, seed, --tasks, backend or grid continuation differ)",
                    parts[0].display()
                ),
            ));
        }
        match info.shard {
            Some([i, m]) if m == count && (1..=m).contains(&i) => {
                if std::mem::replace(&mut seen[i - 1], true) {
                    return Err(part_err(p, format!("shard {i}/{m} is given twice")));
                }
            }
            _ => {
                return Err(part_err(
                    p,
                    format!("not one of the {count} shards of {}", parts[0].display()),
                ))
            }
        }
    }
    if let Some(i) = seen.iter().position(|s| !s) {
        return Err(MergeError::Part {
            path: parts[0].display().to_string(),
            reason: format!("shard {}/{count} is missing", i + 1),
        });
    }
    Ok(first)
}

/// Joins shard files (and their failures files, where present) into the
/// file one run would have written.
pub fn merge(parts: &[PathBuf], out: &Path) -> Result<(usize, usize), MergeError> {
    let run = one_run(parts)?;
    let mut data_head: Option<(String, String)> = None;
    let mut rows = Vec::new();
    let mut failures = Vec::new();
    let mut owner: std::collections::BTreeMap<usize, (usize, String)> = Default::default();
    for (part, p) in parts.iter().enumerate() {
        let (head, lines) = keyed_lines(p, &read(p)?, true)?;
        match &data_head {
            None => data_head = Some((head, p.display().to_string())),
            Some((h, first)) if *h != head => {
                return Err(MergeError::Header {
                    path: p.display().to_string(),
                    first: first.clone(),
                })
            }
            Some(_) => {}
        }
        let fp = failures_path(p);
        let mut tasks: Vec<usize> = lines.iter().map(|((t, _), _)| *t).collect();
        let (_, flines) = keyed_lines(&fp, &read(&fp)?, false)?;
        tasks.extend(flines.iter().map(|((t, _), _)| *t));
        failures.extend(flines);
        tasks.sort_unstable();
        tasks.dedup();
        // Its tasks are its slice's: every one of them, and no other.
        let info: RunInfo =
            serde_json::from_str(&read(&run_info_path(p))?).map_err(|e| MergeError::Part {
                path: run_info_path(p).display().to_string(),
                reason: e.to_string(),
            })?;
        let [i, m] = info.shard.expect("checked by one_run");
        let slice: Vec<usize> = Shard { index: i, count: m }.range(run.tasks).collect();
        if tasks != slice {
            return Err(MergeError::Part {
                path: p.display().to_string(),
                reason: format!(
                    "its rows and failures hold tasks other than its slice {i}/{m}, tasks {}..{}",
                    slice.first().copied().unwrap_or(0),
                    slice.last().map_or(0, |l| l + 1)
                ),
            });
        }
        for t in tasks {
            if let Some((other, a)) = owner.insert(t, (part, p.display().to_string())) {
                if other != part {
                    return Err(MergeError::Duplicate {
                        task: t,
                        a,
                        b: p.display().to_string(),
                    });
                }
            }
        }
        rows.extend(lines);
    }
    rows.sort_by_key(|(k, _)| *k);
    failures.sort_by_key(|(k, _)| *k);
    let head = data_head.map(|(h, _)| h).unwrap_or_default();
    let mut text = head + "\n";
    for (_, l) in &rows {
        text.push_str(l);
        text.push('\n');
    }
    let mut ftext = format!("{FAILURES_HEADER}\n");
    for (_, l) in &failures {
        ftext.push_str(l);
        ftext.push('\n');
    }
    let write = |path: &Path, t: &str| {
        crate::fsio::write_atomic_in(path, t.as_bytes()).map_err(|source| MergeError::Io {
            path: path.display().to_string(),
            source,
        })
    };
    write(out, &text)?;
    write(&failures_path(out), &ftext)?;
    let run_text = serde_json::to_string_pretty(&run).expect("serializable") + "\n";
    write(&run_info_path(out), &run_text)?;
    Ok((rows.len(), failures.len()))
}

#[cfg(test)]
mod tests {
    use super::Shard;

    #[test]
    fn shards_partition_the_tasks() {
        let total = 10;
        let mut all = Vec::new();
        for i in 1..=3 {
            all.extend(Shard { index: i, count: 3 }.range(total));
        }
        assert_eq!(all, (0..10).collect::<Vec<_>>());
        assert!("0/3".parse::<Shard>().is_err());
        assert!("4/3".parse::<Shard>().is_err());
        assert!("x".parse::<Shard>().is_err());
        assert_eq!(
            "2/3".parse::<Shard>().unwrap(),
            Shard { index: 2, count: 3 }
        );
    }
}
