//! Reports rebuilt from a bench folder's saved JSON (see [`crate::suite`]):
//! `report.md` with per-problem tables, a performance profile, the thesis's
//! figures beside trajbench's, and SVG figures under `figures/`. Nothing is
//! solved here; the same saved runs give the same bytes.

mod figures;
pub(crate) mod format;
mod markdown;
pub(crate) mod plot;
mod profile;
mod summary;
mod thesis;

pub(crate) use figures::solver_color;
pub use markdown::{convergence_figure, trajectory_figure, PROFILE_FIGURE};
pub use profile::Profile;
pub use summary::{summarize, BackendSummary, ProblemSummary, Spread};

use std::path::Path;

use crate::suite::{load_bench, LoadError, SolverName};

/// The report's file name inside a bench folder.
pub const REPORT: &str = "report.md";

/// Why a report cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error("{path}: cannot write: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    #[error("figure {path}: {reason}")]
    Figure { path: String, reason: String },
}

/// The costs of the performance profile: per problem, per backend, the
/// median wall time of a backend that converged on every run.
fn profile_of(summaries: &[ProblemSummary<'_>], solvers: &[SolverName]) -> Profile {
    let costs: Vec<Vec<Option<f64>>> = summaries
        .iter()
        .map(|p| {
            solvers
                .iter()
                .map(|&s| {
                    p.backend(s)
                        .filter(|b| b.converged())
                        .and_then(|b| b.wall_time_s.map(|w| w.median))
                })
                .collect()
        })
        .collect();
    Profile::new(&costs)
}

/// Writes `report.md` and its figures into the bench folder `dir` from the
/// runs saved there; returns the per-problem summary as JSON.
pub fn write_report(dir: &Path) -> Result<serde_json::Value, ReportError> {
    let data = load_bench(dir)?;
    let summaries = summarize(&data);
    let solvers = &data.manifest.solvers;
    let profile = profile_of(&summaries, solvers);

    let fig_dir = dir.join("figures");
    let io = |path: &Path| {
        let path = path.display().to_string();
        move |source| ReportError::Io { path, source }
    };
    // Each figure replaces its own earlier version; nothing else in the
    // folder is touched.
    std::fs::create_dir_all(&fig_dir).map_err(io(&fig_dir))?;
    let save = |rel: &str, svg: Result<String, String>| -> Result<(), ReportError> {
        let path = dir.join(rel);
        let svg = svg.map_err(|reason| ReportError::Figure {
            path: path.display().to_string(),
            reason,
        })?;
        crate::fsio::write_atomic(&path, svg.as_bytes()).map_err(io(&path))
    };
    save(
        markdown::PROFILE_FIGURE,
        figures::profile(&profile, solvers),
    )?;
    for p in &summaries {
        let runs: Vec<_> = p
            .backends
            .iter()
            .filter_map(|b| b.first.map(|r| (b.solver, r)))
            .collect();
        save(
            &markdown::convergence_figure(p.key),
            figures::convergence(&runs),
        )?;
        if let Some(best) = p.best_run() {
            let best_solver = runs
                .iter()
                .find(|(_, r)| std::ptr::eq(*r, best))
                .map_or(SolverName::Ald, |(s, _)| *s);
            save(
                &markdown::trajectory_figure(p.key),
                figures::trajectory(p.problem, &runs, (best_solver, best)),
            )?;
        }
    }
    let text = markdown::report(&data.manifest, &summaries, &profile);
    let path = dir.join(REPORT);
    crate::fsio::write_atomic(&path, text.as_bytes()).map_err(io(&path))?;
    Ok(serde_json::json!({
        "manifest": data.manifest,
        "problems": summaries,
    }))
}
