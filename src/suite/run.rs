//! `trajbench bench`: every problem × backend, `repeat` times, one after
//! the other (never two solves at once, so that wall times compare).

use std::path::{Path, PathBuf};
use std::time::Duration;

use trajbench_solvers::observer::Silent;
use trajbench_solvers::{SolveOptions, Status};

use super::store::{problem_copy, run_path, Manifest, ProblemEntry, RunOutcome, MANIFEST};
use super::{utc_now, Machine, SolverName};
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
    /// Instances per problem: the file as given and `instances − 1` nearby
    /// ones ([`perturb_start`]).
    pub instances: usize,
    /// Per-run wall-time limit.
    pub max_time: Option<Duration>,
}

/// The relative change of the initial guess from one instance to the next
/// ([`perturb_start`]).
pub const START_PERTURBATION: f64 = 1e-12;

/// The initial guess of instance `instance` (1-based) from the problem's
/// own `w0`: every entry times `1 + (instance − 1)·1e-12`, so instance 1 is
/// `w0` bit for bit. The change is far below any tolerance or physical
/// meaning; what it changes in a backend's iterations and times is the
/// part of them that is rounding's chance (the ALD's inner iteration counts
/// on the bundled problems vary by up to a factor of two this way).
pub fn perturb_start(w0: &mut [f64], instance: usize) {
    let factor = 1.0 + instance.saturating_sub(1) as f64 * START_PERTURBATION;
    for w in w0 {
        *w *= factor;
    }
}

/// One run of a bench: `repeat` (1-based) of `instance` (1-based).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunId {
    pub instance: usize,
    pub repeat: usize,
}

impl std::fmt::Display for RunId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        if self.instance == 1 {
            write!(f, "run {}", self.repeat)
        } else {
            write!(f, "instance {} run {}", self.instance, self.repeat)
        }
    }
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
    /// The output folder holds files no bench wrote (the message says
    /// which, or why it is no bench).
    #[error("{0}")]
    NotABenchFolder(String),
    /// The finished bench could not be moved into place.
    #[error("cannot put the finished bench in place: {0}")]
    Swap(String),
    #[error("{path}: {reason}")]
    Read { path: String, reason: String },
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("--repeat must be at least 1")]
    NoRepeat,
    #[error("--instances must be at least 1")]
    NoInstance,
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
        instances: usize,
        max_time: Option<Duration>,
        overrides: &[crate::problem::Override],
    ) -> Result<Self, BenchError> {
        if repeat == 0 {
            return Err(BenchError::NoRepeat);
        }
        if instances == 0 {
            return Err(BenchError::NoInstance);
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
            let text =
                crate::fsio::read_capped(&f, crate::fsio::MAX_PROBLEM_FILE).map_err(|reason| {
                    BenchError::Read {
                        path: f.display().to_string(),
                        reason,
                    }
                })?;
            match crate::problem::parse_with(&text, &f.display().to_string(), &key, overrides) {
                Ok((problem, text)) => problems.push(PlannedProblem {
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
            instances,
            max_time,
        })
    }

    /// The number of solves.
    pub fn total_runs(&self) -> usize {
        self.problems.len() * self.solvers.len() * self.instances * self.repeat
    }
}

/// Told about each run as the bench goes (a progress bar, a log).
pub trait Progress {
    /// The bench is built in `dir`, beside its output folder; `stale`
    /// lists such folders that interrupted benches left (not removed: they
    /// may hold runs someone wants).
    fn building(&mut self, _dir: &Path, _stale: &[std::path::PathBuf]) {}
    fn run_started(&mut self, key: &str, solver: SolverName, run: RunId);
    fn run_finished(&mut self, key: &str, solver: SolverName, run: RunId, outcome: &RunOutcome);
}

/// The commit the binary was built from (`git describe --always --dirty`
/// at build time, see `build.rs`): the code that computes a report's numbers.
pub fn current_commit() -> String {
    env!("TRAJBENCH_COMMIT").to_string()
}

fn write(path: &Path, text: &str) -> Result<(), BenchError> {
    crate::fsio::write_atomic_in(path, text.as_bytes()).map_err(io(path))
}

/// Runs `plan` into `out`: the runs are saved as they finish, and the
/// manifest at the end, in a new folder beside `out`, which replaces
/// `out` once the bench is complete ([`crate::fsio::FolderSwap`]). `out`
/// must be absent, empty, or an earlier bench's folder holding only files
/// that bench wrote; anything else is refused before anything is solved.
/// An interrupted bench leaves `out` as it was. Returns the manifest.
pub fn run_bench(
    plan: &BenchPlan,
    out: &Path,
    progress: &mut dyn Progress,
) -> Result<Manifest, BenchError> {
    let started = utc_now();
    let swap = crate::fsio::FolderSwap::begin(out, "bench", super::store::bench_files)
        .map_err(BenchError::NotABenchFolder)?;
    progress.building(swap.dir(), &swap.stale);
    let dir = swap.dir();
    for p in &plan.problems {
        write(&problem_copy(dir, &p.key), &p.text)?;
    }
    for p in &plan.problems {
        let options = SolveOptions {
            tolerances: p.problem.tolerances,
            max_time: plan.max_time,
        };
        for &solver in &plan.solvers {
            let problem = solver.problem(&p.problem);
            let backend = solver.backend(&problem);
            for instance in 1..=plan.instances {
                for repeat in 1..=plan.repeat {
                    let id = RunId { instance, repeat };
                    progress.run_started(&p.key, solver, id);
                    // Each run transcribes the problem afresh, as `trajbench
                    // solve` does: no run starts with another's caches.
                    let nlp = crate::transcription::transcribe(&problem);
                    let solved = nlp.map_err(|e| e.to_string()).and_then(|nlp| {
                        let mut w0 = nlp.initial_point();
                        perturb_start(&mut w0, instance);
                        crate::solve::solve_from(
                            nlp.as_ref(),
                            &w0,
                            None,
                            &backend,
                            &options,
                            &mut Silent,
                        )
                        .map_err(|e| e.to_string())
                    });
                    let outcome = match solved {
                        Ok(report) => RunOutcome::Solved(Box::new(report)),
                        Err(error) => RunOutcome::Failed { error },
                    };
                    let json = serde_json::to_string_pretty(&outcome).expect("serializable");
                    write(&run_path(dir, &p.key, solver, instance, repeat), &json)?;
                    progress.run_finished(&p.key, solver, id, &outcome);
                }
            }
        }
    }
    let manifest = Manifest {
        trajbench_version: env!("CARGO_PKG_VERSION").to_string(),
        commit: current_commit(),
        date: started,
        machine: Machine::current(),
        repeat: plan.repeat,
        instances: plan.instances,
        solvers: plan.solvers.clone(),
        libraries: plan
            .solvers
            .iter()
            .filter_map(|s| s.library_version())
            .collect(),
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
    swap.finish().map_err(BenchError::Swap)?;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::suite::store::run_path;

    #[test]
    fn instance_one_starts_from_the_guess_bit_for_bit_and_the_others_nearby() {
        let w0 = vec![0.3, -2.5, 1e-3, 0.0];
        let mut w = w0.clone();
        perturb_start(&mut w, 1);
        assert!(w.iter().zip(&w0).all(|(a, b)| a.to_bits() == b.to_bits()));
        let mut w = w0.clone();
        perturb_start(&mut w, 3);
        for (a, b) in w.iter().zip(&w0) {
            assert_eq!(*a, b * (1.0 + 2.0 * START_PERTURBATION));
            assert!((a - b).abs() <= 3e-12 * b.abs());
        }
        assert!(w[0] != w0[0]);
    }

    #[test]
    fn the_first_instance_keeps_the_run_file_names_of_a_one_instance_bench() {
        let dir = Path::new("b");
        assert_eq!(
            run_path(dir, "p", SolverName::Ald, 1, 2),
            Path::new("b/runs/p/ald-2.json")
        );
        assert_eq!(
            run_path(dir, "p", SolverName::Sqp, 4, 1),
            Path::new("b/runs/p/sqp-i4-1.json")
        );
        assert_eq!(
            RunId {
                instance: 1,
                repeat: 2
            }
            .to_string(),
            "run 2"
        );
        assert_eq!(
            RunId {
                instance: 4,
                repeat: 1
            }
            .to_string(),
            "instance 4 run 1"
        );
    }
}
