//! `trajbench bench`: every problem × backend, `repeat` times, one after
//! the other (never two solves at once, so that wall times compare).

use std::path::{Path, PathBuf};
use std::time::Duration;

use trajbench_solvers::observer::Silent;
use trajbench_solvers::{SolveOptions, Status};

use super::store::{problem_copy, run_path, Manifest, ProblemEntry, RunOutcome, MANIFEST};
use super::{utc_timestamp, Machine, SolverName};
use crate::ocp::Problem;
use crate::problem::ProblemError;

/// A problem file read and validated for a bench.
#[derive(Debug, Clone)]
pub struct PlannedProblem {
    pub key: String,
    pub source: PathBuf,
    /// The file's text, copied into the bench folder.
    pub text: String,
    pub problem: Problem,
}

/// What a bench runs.
#[derive(Debug, Clone)]
pub struct BenchPlan {
    pub problems: Vec<PlannedProblem>,
    pub solvers: Vec<SolverName>,
    pub repeat: usize,
    /// Per-run wall-time limit.
    pub max_time: Option<Duration>,
}

/// Why a bench cannot start or finish.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("{0}: no such file or folder")]
    Missing(String),
    #[error("{0}: the folder holds no .toml problem file")]
    EmptyFolder(String),
    #[error("{first} and {second} have the same file name; a bench keys problems by file name")]
    DuplicateKey { first: String, second: String },
    #[error("the problem files have errors")]
    Invalid(Vec<ProblemError>),
    #[error("{0}: the folder is not empty and holds no bench ({MANIFEST}); give a new or empty folder, or an earlier bench's folder to replace it")]
    NotABenchFolder(String),
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("--repeat must be at least 1")]
    NoRepeat,
    #[error("no backend to run")]
    NoSolver,
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> BenchError + '_ {
    move |source| BenchError::Io {
        path: path.display().to_string(),
        source,
    }
}

impl BenchPlan {
    /// Reads the problem files given as files or folders (a folder
    /// contributes its `*.toml` files in name order) and validates every one
    /// before anything is solved; all invalid files are reported together.
    pub fn from_paths(
        paths: &[PathBuf],
        solvers: Vec<SolverName>,
        repeat: usize,
        max_time: Option<Duration>,
    ) -> Result<Self, BenchError> {
        if repeat == 0 {
            return Err(BenchError::NoRepeat);
        }
        if solvers.is_empty() {
            return Err(BenchError::NoSolver);
        }
        let mut files = Vec::new();
        for p in paths {
            if p.is_dir() {
                let mut found: Vec<PathBuf> = std::fs::read_dir(p)
                    .map_err(io(p))?
                    .filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|f| f.is_file() && f.extension().is_some_and(|x| x == "toml"))
                    .collect();
                if found.is_empty() {
                    return Err(BenchError::EmptyFolder(p.display().to_string()));
                }
                found.sort();
                files.extend(found);
            } else if p.is_file() {
                files.push(p.clone());
            } else {
                return Err(BenchError::Missing(p.display().to_string()));
            }
        }
        let mut problems: Vec<PlannedProblem> = Vec::new();
        let mut invalid = Vec::new();
        for f in files {
            let key = f
                .file_stem()
                .map_or("problem".into(), |s| s.to_string_lossy().into_owned());
            if let Some(other) = problems.iter().find(|p| p.key == key) {
                return Err(BenchError::DuplicateKey {
                    first: other.source.display().to_string(),
                    second: f.display().to_string(),
                });
            }
            let text = std::fs::read_to_string(&f).map_err(io(&f))?;
            match crate::problem::parse(&text, &f.display().to_string(), &key) {
                Ok(problem) => problems.push(PlannedProblem {
                    key,
                    source: f,
                    text,
                    problem,
                }),
                Err(e) => invalid.push(e),
            }
        }
        if !invalid.is_empty() {
            return Err(BenchError::Invalid(invalid));
        }
        Ok(Self {
            problems,
            solvers,
            repeat,
            max_time,
        })
    }

    /// The number of solves.
    pub fn total_runs(&self) -> usize {
        self.problems.len() * self.solvers.len() * self.repeat
    }
}

/// Told about each run as the bench goes (a progress bar, a log).
pub trait Progress {
    fn run_started(&mut self, key: &str, solver: SolverName, run: usize);
    fn run_finished(&mut self, key: &str, solver: SolverName, run: usize, outcome: &RunOutcome);
}

/// The commit the binary was built from (`git describe --always --dirty`
/// at build time, see `build.rs`): the code that computes a report's numbers.
pub fn current_commit() -> String {
    env!("TRAJBENCH_COMMIT").to_string()
}

/// Prepares `dir`: creates it, or empties what an earlier bench wrote in it.
fn prepare(dir: &Path) -> Result<(), BenchError> {
    if dir.exists() {
        let mut entries = std::fs::read_dir(dir).map_err(io(dir))?;
        let holds_bench = dir.join(MANIFEST).is_file();
        if !holds_bench && entries.next().is_some() {
            return Err(BenchError::NotABenchFolder(dir.display().to_string()));
        }
        for sub in ["runs", "problems", "figures"] {
            let p = dir.join(sub);
            if p.is_dir() {
                std::fs::remove_dir_all(&p).map_err(io(&p))?;
            }
        }
        for file in [MANIFEST, crate::report::REPORT] {
            let p = dir.join(file);
            if p.is_file() {
                std::fs::remove_file(&p).map_err(io(&p))?;
            }
        }
    }
    std::fs::create_dir_all(dir.join("problems")).map_err(io(dir))
}

fn write(path: &Path, text: &str) -> Result<(), BenchError> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    std::fs::write(path, text).map_err(io(path))
}

/// Runs `plan`, saving every run under `dir` as it finishes and the
/// manifest at the end. Returns the manifest.
pub fn run_bench(
    plan: &BenchPlan,
    dir: &Path,
    progress: &mut dyn Progress,
) -> Result<Manifest, BenchError> {
    let started = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    prepare(dir)?;
    for p in &plan.problems {
        write(&problem_copy(dir, &p.key), &p.text)?;
    }
    for p in &plan.problems {
        let options = SolveOptions {
            tolerances: p.problem.tolerances,
            max_time: plan.max_time,
        };
        for &solver in &plan.solvers {
            let backend = solver.backend(&p.problem);
            for r in 1..=plan.repeat {
                progress.run_started(&p.key, solver, r);
                let outcome = match crate::solve::solve(&p.problem, &backend, &options, &mut Silent)
                {
                    Ok(report) => RunOutcome::Solved(Box::new(report)),
                    Err(e) => RunOutcome::Failed {
                        error: e.to_string(),
                    },
                };
                let json = serde_json::to_string_pretty(&outcome).expect("serializable");
                write(&run_path(dir, &p.key, solver, r), &json)?;
                progress.run_finished(&p.key, solver, r, &outcome);
            }
        }
    }
    let manifest = Manifest {
        trajbench_version: env!("CARGO_PKG_VERSION").to_string(),
        commit: current_commit(),
        date: utc_timestamp(started),
        machine: Machine::current(),
        repeat: plan.repeat,
        solvers: plan.solvers.clone(),
        problems: plan
            .problems
            .iter()
            .map(|p| ProblemEntry {
                key: p.key.clone(),
                source: p.source.display().to_string(),
            })
            .collect(),
        max_time_s: plan.max_time.map(|d| d.as_secs_f64()),
    };
    write(
        &dir.join(MANIFEST),
        &serde_json::to_string_pretty(&manifest).expect("serializable"),
    )?;
    Ok(manifest)
}

/// A one-word summary of an outcome for progress lines.
pub fn outcome_status(outcome: &RunOutcome) -> String {
    match outcome {
        RunOutcome::Solved(r) => r.status.to_string(),
        RunOutcome::Failed { .. } => "error".to_string(),
    }
}

/// Whether an outcome converged.
pub fn converged(outcome: &RunOutcome) -> bool {
    matches!(outcome, RunOutcome::Solved(r) if r.status == Status::Converged)
}
