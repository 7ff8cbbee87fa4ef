//! Time–energy Pareto fronts (`trajbench pareto`): one problem solved for a
//! sweep of scalarizations of its two objectives, the motion's duration
//! `T` and its energy (docs/formulation.md §2.2), each point warm-started
//! from its neighbour and solved once more cold for comparison.
//!
//! * **Weighted sum**: the time weight `ι` from the file's value (the
//!   time-optimal end) down to 0 (the energy-only end), in equal steps;
//!   every other weight as the file has it.
//! * **ε-constraint**: time weight 0 and `T ≤ T_k`, `T_k` in equal steps
//!   from the first end's `T` to the second's. It reaches the parts of a
//!   non-convex front that no weighted sum can.
//!
//! A front folder holds `front.json` (what was swept, on which machine),
//! the problem of every point in `problems/`, every point's record of its
//! warm-started solve in `runs/` and of its cold one in `cold/`, and what
//! is made from them: `front.csv`, `report.md` and `figures/front.svg`.
//! [`write_report`] makes those from the saved files alone, checking
//! every record against its problem copy first.

pub mod front;
mod report;
mod run;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use report::write_report;
pub use run::{base_problem, run_front, FrontSettings, MAX_POINTS};

use crate::suite::{Machine, SolverName};

/// Which scalarizations to sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// The weighted sum alone.
    Weighted,
    /// The ε-constraint alone (its two ends are solved as weighted sums
    /// first, to place its bounds).
    Epsilon,
    /// Both sweeps.
    Both,
}

/// One point's scalarization.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "method")]
pub enum Scalarization {
    /// The file's cost with this time weight.
    Weighted { time_weight: f64 },
    /// Time weight 0 and `T ≤ total_time_max`.
    Epsilon { total_time_max: f64 },
}

impl Scalarization {
    /// `weighted` or `epsilon`.
    pub fn method(&self) -> &'static str {
        match self {
            Scalarization::Weighted { .. } => "weighted",
            Scalarization::Epsilon { .. } => "epsilon",
        }
    }
}

/// One point of the sweep, in the order it was solved.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Point {
    /// Its position in its method's sweep (from 0).
    pub index: usize,
    pub scalarization: Scalarization,
    /// The point whose solve started this one (its `id`), or `None` for a
    /// start from the problem's own initial guess.
    pub warm_from: Option<String>,
}

impl Point {
    /// `weighted-03`: its problem, run and cold-run files' stem.
    pub fn id(&self) -> String {
        format!("{}-{:02}", self.scalarization.method(), self.index)
    }
}

/// A front's index, saved as `front.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrontManifest {
    /// The problem the front is of (its name).
    pub problem: String,
    pub solver: SolverName,
    pub method: Method,
    /// Points per sweep.
    pub points: usize,
    /// The wall-time limit of each solve (s), if any.
    pub max_time_s: Option<f64>,
    pub machine: Machine,
    pub date: String,
    pub commit: String,
    /// The library the backend ran on, if not trajbench's own.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub library: Option<String>,
    /// Every point, in the order solved.
    pub sweep: Vec<Point>,
}

/// The index file of a front folder.
pub const MANIFEST: &str = "front.json";
/// The table of the points.
pub const CSV: &str = "front.csv";
/// The report.
pub const REPORT: &str = "report.md";
/// The front's figure.
pub const FIGURE: &str = "figures/front.svg";
/// The copy of the problem the front is of.
pub const BASE: &str = "problems/base.toml";

/// The problem file of `id` inside a front folder.
pub fn problem_path(dir: &Path, id: &str) -> PathBuf {
    dir.join("problems").join(format!("{id}.toml"))
}

/// The record of `id`'s warm-started solve (`cold`: its cold solve).
pub fn run_path(dir: &Path, id: &str, cold: bool) -> PathBuf {
    dir.join(if cold { "cold" } else { "runs" })
        .join(format!("{id}.json"))
}

/// Reads and checks a front folder's `front.json`: its sweep must be one
/// this tool makes (each method's points numbered from 0 in order, a
/// warm start from a point solved before it).
pub fn load_manifest(dir: &Path) -> Result<FrontManifest, String> {
    let path = dir.join(MANIFEST);
    let text = crate::fsio::read_capped(&path, crate::fsio::MAX_TEXT_FILE)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    let m: FrontManifest = serde_json::from_str(&text)
        .map_err(|e| format!("{}: not a Pareto front's index: {e}", path.display()))?;
    let bad = |why: String| format!("{}: {why}", path.display());
    if m.points < 2 || m.points > run::MAX_POINTS {
        return Err(bad(format!(
            "points is {}, not in 2..={}",
            m.points,
            run::MAX_POINTS
        )));
    }
    let mut seen: Vec<String> = Vec::new();
    for method in ["weighted", "epsilon"] {
        let indices: Vec<usize> = m
            .sweep
            .iter()
            .filter(|p| p.scalarization.method() == method)
            .map(|p| p.index)
            .collect();
        if indices.iter().enumerate().any(|(i, &k)| i != k) {
            return Err(bad(format!(
                "its {method} points are not numbered 0, 1, … in order"
            )));
        }
    }
    for p in &m.sweep {
        let finite = match p.scalarization {
            Scalarization::Weighted { time_weight } => time_weight.is_finite(),
            Scalarization::Epsilon { total_time_max } => total_time_max.is_finite(),
        };
        if !finite {
            return Err(bad(format!(
                "point {} has a parameter that is not finite",
                p.id()
            )));
        }
        if let Some(from) = &p.warm_from {
            if !seen.contains(from) {
                return Err(bad(format!(
                    "point {} starts from {from}, not a point solved before it",
                    p.id()
                )));
            }
        }
        seen.push(p.id());
    }
    if seen.is_empty() {
        return Err(bad("its sweep is empty".into()));
    }
    Ok(m)
}

/// The files a front writes into its folder, as its `front.json` in `dir`
/// lists them (relative paths); `Err` when `dir` holds no front this tool
/// can read.
pub fn front_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let m = load_manifest(dir)?;
    let mut files: Vec<PathBuf> = [MANIFEST, CSV, REPORT, FIGURE, BASE]
        .iter()
        .map(PathBuf::from)
        .collect();
    for p in &m.sweep {
        let id = p.id();
        files.push(problem_path(Path::new(""), &id));
        files.push(run_path(Path::new(""), &id, false));
        files.push(run_path(Path::new(""), &id, true));
    }
    Ok(files)
}
