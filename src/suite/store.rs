//! The bench folder on disk: what is saved and how it is read back.

use std::borrow::Cow;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{Machine, SolverName};
use crate::ocp::Problem;
use crate::solve::SolveReport;
use crate::transcription::Transcription;

/// The file that describes a bench folder.
pub const MANIFEST: &str = "manifest.json";

/// What a bench ran, where and when.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub trajbench_version: String,
    /// The commit the binary was built from (`git describe`, `+dirty` when
    /// the tree had uncommitted changes), or `unknown`.
    pub commit: String,
    /// When the bench started.
    pub date: String,
    pub machine: Machine,
    /// Runs per problem × backend × instance.
    pub repeat: usize,
    /// Instances per problem: the file as given and `instances − 1` nearby
    /// ones ([`crate::suite::perturb_start`]); 1 in a bench folder written
    /// before instances existed.
    #[serde(default = "one")]
    pub instances: usize,
    pub solvers: Vec<SolverName>,
    pub problems: Vec<ProblemEntry>,
    /// The per-run wall-time limit (s), if one was set.
    pub max_time_s: Option<f64>,
    /// The libraries the backends ran on, with their versions ("IPOPT
    /// 3.11.9, MUMPS"); empty when every backend is trajbench's own.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub libraries: Vec<String>,
}

fn one() -> usize {
    1
}

/// One problem of a bench.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProblemEntry {
    /// The file stem: the key of the problem's folder and figures.
    pub key: String,
    /// The path the file was given by.
    pub source: String,
}

/// One run: the solve's record, or why it could not run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum RunOutcome {
    Solved(Box<SolveReport>),
    Failed { error: String },
}

impl RunOutcome {
    pub fn report(&self) -> Option<&SolveReport> {
        match self {
            RunOutcome::Solved(r) => Some(r),
            RunOutcome::Failed { .. } => None,
        }
    }
}

/// The path of a problem's copy inside the bench folder.
pub fn problem_copy(dir: &Path, key: &str) -> PathBuf {
    dir.join("problems").join(format!("{key}.toml"))
}

/// The path of run `r` (1-based) of `solver` on instance `instance`
/// (1-based; 1 is the problem as given) of problem `key`.
pub fn run_path(dir: &Path, key: &str, solver: SolverName, instance: usize, r: usize) -> PathBuf {
    let name = if instance == 1 {
        format!("{solver}-{r}.json")
    } else {
        format!("{solver}-i{instance}-{r}.json")
    };
    dir.join("runs").join(key).join(name)
}

/// Everything saved about one problem.
#[derive(Debug, Clone)]
pub struct ProblemRuns {
    pub entry: ProblemEntry,
    pub problem: Problem,
    /// Per backend, the runs of the problem as given, in order.
    pub runs: BTreeMap<SolverName, Vec<RunOutcome>>,
    /// Per backend, the runs of the nearby instances 2, 3, … (one list of
    /// runs per instance; empty for a bench of one instance).
    pub nearby: BTreeMap<SolverName, Vec<Vec<RunOutcome>>>,
}

/// A bench folder read back.
#[derive(Debug, Clone)]
pub struct BenchData {
    pub manifest: Manifest,
    pub problems: Vec<ProblemRuns>,
}

/// Why a bench folder cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{path}: cannot read: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("{path}: not a saved {what}: {source}")]
    Json {
        path: String,
        what: &'static str,
        source: serde_json::Error,
    },
    #[error(transparent)]
    Problem(#[from] crate::problem::ProblemError),
    #[error("{path}: {reason}")]
    Record { path: String, reason: String },
    #[error("{path}: the problem key \"{key}\" is not a file stem (no '/', '\\', and not starting with '.')")]
    Key { path: String, key: String },
}

fn read_json<T: serde::de::DeserializeOwned>(
    path: &Path,
    what: &'static str,
) -> Result<T, LoadError> {
    let text = crate::fsio::read_capped(path, crate::fsio::MAX_TEXT_FILE).map_err(|reason| {
        LoadError::Record {
            path: path.display().to_string(),
            reason,
        }
    })?;
    serde_json::from_str(&text).map_err(|source| LoadError::Json {
        path: path.display().to_string(),
        what,
        source,
    })
}

/// The files a bench writes into its folder, as its manifest in `dir`
/// lists them (relative paths): the manifest, the report and its figures,
/// the problem copies and every run. `Err` when `dir` holds no manifest
/// this tool can read, or one whose keys would lead out of the folder.
pub fn bench_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let m: Manifest =
        read_json(&dir.join(MANIFEST), "bench manifest").map_err(|e| e.to_string())?;
    let mut files = vec![
        PathBuf::from(MANIFEST),
        PathBuf::from(crate::report::REPORT),
        PathBuf::from(crate::report::PROFILE_FIGURE),
    ];
    for e in &m.problems {
        if !crate::fsio::is_plain_name(&e.key) {
            return Err(format!("its manifest names the problem key \"{}\"", e.key));
        }
        files.push(problem_copy(Path::new(""), &e.key));
        files.push(PathBuf::from(crate::report::convergence_figure(&e.key)));
        files.push(PathBuf::from(crate::report::trajectory_figure(&e.key)));
        for &s in &m.solvers {
            for i in 1..=m.instances {
                for r in 1..=m.repeat {
                    files.push(run_path(Path::new(""), &e.key, s, i, r));
                }
            }
        }
    }
    Ok(files)
}

/// Reads a bench folder: the manifest, every problem's copy and every run
/// the manifest lists. A missing or malformed file is an error naming it,
/// and so is a run whose record is not what its place says or whose
/// stored figures the common evaluator does not find again at its point
/// (`verify::check_record`); every path stays inside `dir`.
pub fn load_bench(dir: &Path) -> Result<BenchData, LoadError> {
    let manifest: Manifest = read_json(&dir.join(MANIFEST), "bench manifest")?;
    let mut problems = Vec::with_capacity(manifest.problems.len());
    for entry in &manifest.problems {
        if !crate::fsio::is_plain_name(&entry.key) {
            return Err(LoadError::Key {
                path: dir.join(MANIFEST).display().to_string(),
                key: entry.key.clone(),
            });
        }
        let copy = problem_copy(dir, &entry.key);
        let problem = crate::problem::load(&copy)?;
        let (mut runs, mut nearby) = (BTreeMap::new(), BTreeMap::new());
        // The copy as each backend entry solved it (`ipopt-ms` in multiple
        // shooting), transcribed once per transcription.
        let mut transcribed: Vec<(Cow<Problem>, Box<dyn Transcription>)> = Vec::new();
        for &solver in &manifest.solvers {
            let kind = solver.transcription().unwrap_or(problem.grid.transcription);
            let at = match transcribed
                .iter()
                .position(|(p, _)| p.grid.transcription == kind)
            {
                Some(at) => at,
                None => {
                    let solved = solver.problem(&problem);
                    let nlp = crate::transcription::transcribe(&solved).map_err(|e| {
                        LoadError::Record {
                            path: copy.display().to_string(),
                            reason: e.to_string(),
                        }
                    })?;
                    transcribed.push((solved, nlp));
                    transcribed.len() - 1
                }
            };
            let (solved, nlp) = &transcribed[at];
            let read = |path: PathBuf| -> Result<RunOutcome, LoadError> {
                let outcome: RunOutcome = read_json(&path, "run")?;
                if let RunOutcome::Solved(r) = &outcome {
                    super::verify::check_record(r, solved, nlp.as_ref(), solver).map_err(
                        |reason| LoadError::Record {
                            path: path.display().to_string(),
                            reason,
                        },
                    )?;
                }
                Ok(outcome)
            };
            let instance = |i: usize| {
                (1..=manifest.repeat)
                    .map(|r| read(run_path(dir, &entry.key, solver, i, r)))
                    .collect::<Result<Vec<RunOutcome>, _>>()
            };
            runs.insert(solver, instance(1)?);
            nearby.insert(
                solver,
                (2..=manifest.instances)
                    .map(instance)
                    .collect::<Result<Vec<_>, _>>()?,
            );
        }
        // The transcriptions borrow `problem`, which the entry takes next.
        drop(transcribed);
        problems.push(ProblemRuns {
            entry: entry.clone(),
            problem,
            runs,
            nearby,
        });
    }
    Ok(BenchData { manifest, problems })
}
