//! The scaling study (`trajbench scale`): wall time, iterations,
//! time per iteration, peak memory and status of every backend in both
//! transcriptions, as `N` grows on both robots and as the arm's number of
//! links grows; saved as `runs.json` and written up in `report.md` with
//! log–log figures and fitted growth exponents.

pub mod cases;
mod grids;
mod report;
pub mod run;

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

pub use cases::{Case, Sweep};
pub use report::{fit_exponent, write_report};
pub use run::{Method, ScaleRun};

use crate::ocp::TranscriptionKind;
use crate::suite::{Machine, SolverName};

/// Which study: what is swept, and what the report asks of it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "snake_case")]
pub enum StudyKind {
    /// Growth with N and with the arm's links: exponents and the scaling
    /// targets.
    #[default]
    Scaling,
    /// Both time grids at each N: which grid, N and backend reach a given
    /// accuracy of the objective fastest.
    Grids,
}

/// What to sweep.
#[derive(Debug, Clone)]
pub struct StudySettings {
    pub kind: StudyKind,
    /// Base problem files of the step sweep.
    pub bases: Vec<PathBuf>,
    /// The time grids each base is swept on (empty: the base's own).
    pub grids: Vec<crate::ocp::TimeGrid>,
    pub steps: Vec<usize>,
    /// Link counts of the arm sweep.
    pub dofs: Vec<usize>,
    /// `N` of the arm sweep.
    pub dof_steps: usize,
    pub solvers: Vec<SolverName>,
    pub transcriptions: Vec<TranscriptionKind>,
    /// Wall-time limit of one solve (s).
    pub max_time: f64,
    /// Passes over the study (at least 1): the second and later re-run
    /// every solve that ended within its time limit, and the fastest run
    /// of each is kept ([`run::keep_fastest`]).
    pub passes: usize,
    /// The backends that also run by mesh refinement, and the coarsest
    /// grid they start from: at N steps, the ladder of the study's step
    /// counts from `refine_from` up to below N ([`ladder`]).
    pub refined: Vec<SolverName>,
    pub refine_from: usize,
}

/// The coarser grids a refined run of `steps` steps solves first: the
/// study's step counts `study_steps` from `from` up to below `steps`
/// (none at or below `from`, where the run is the problem's own solve).
pub fn ladder(study_steps: &[usize], from: usize, steps: usize) -> Vec<usize> {
    let mut out: Vec<usize> = study_steps
        .iter()
        .copied()
        .filter(|&n| n >= from && n < steps)
        .collect();
    out.sort_unstable();
    out.dedup();
    out
}

/// A finished study, as saved in `runs.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Study {
    /// Which study (absent in studies saved before the grid study: scaling).
    #[serde(default)]
    pub kind: StudyKind,
    pub machine: Machine,
    pub date: String,
    pub commit: String,
    pub max_time_s: f64,
    /// Solves shorter than this many seconds were repeated, and how many
    /// times (absent in studies saved before repeats: one run each).
    #[serde(default)]
    pub short_runs: Option<(f64, usize)>,
    /// Passes over the study (1 in studies saved before passes).
    #[serde(default = "run::one")]
    pub passes: usize,
    pub runs: Vec<ScaleRun>,
}

/// The file of the runs inside a study folder.
pub const RUNS: &str = "runs.json";

/// Builds every case of `settings` (validated as problem files).
pub fn cases(settings: &StudySettings) -> Result<Vec<Case>, String> {
    let mut out = Vec::new();
    for base in &settings.bases {
        let text = crate::fsio::read_capped(base, crate::fsio::MAX_PROBLEM_FILE)
            .map_err(|e| format!("{}: {e}", base.display()))?;
        let problem = crate::problem::load(base).map_err(|e| e.to_string())?;
        for &n in &settings.steps {
            let case = cases::with_steps(&text, &problem.name, n)?;
            for &g in &settings.grids {
                out.push(cases::with_grid(case.clone(), g)?);
            }
            if settings.grids.is_empty() {
                out.push(case);
            }
        }
    }
    for &n in &settings.dofs {
        out.push(cases::arm_text(n, settings.dof_steps));
    }
    for c in &out {
        crate::problem::parse(&c.text, &c.name, &c.name).map_err(|e| e.to_string())?;
    }
    Ok(out)
}

/// Runs the study into `dir` (problem files under `dir/problems/`, the
/// runs in `dir/runs.json`), reporting each run to `progress` with its
/// pass (from 1).
///
/// The first pass runs every case × transcription × backend, small N
/// first; a run that reaches the time limit or fails ends its sweep. Each
/// later pass re-runs, in the same order, every run of the first that
/// ended within its limit, and the fastest of its runs is kept: on a
/// machine whose speed drifts (the same solve took 0.66–1.86 times as long
/// from one study to the next), a fitted exponent then rests on each
/// size's least-disturbed run rather than on when each size happened to
/// run.
pub fn run_study(
    exe: &Path,
    settings: &StudySettings,
    dir: &Path,
    mut progress: impl FnMut(usize, &ScaleRun),
) -> Result<Study, String> {
    if settings.passes == 0 {
        return Err("passes must be at least 1".into());
    }
    let cases = cases(settings)?;
    let problems = dir.join("problems");
    std::fs::create_dir_all(&problems)
        .map_err(|e| format!("{}: cannot create: {e}", problems.display()))?;
    let mut runs: Vec<ScaleRun> = Vec::new();
    // What each run solved, to run it again: (case, transcription,
    // backend), or `None` for a run not to repeat (skipped, out of time or
    // failed).
    let mut made: Vec<Option<(&Case, TranscriptionKind, Method)>> = Vec::new();
    let once = |case: &Case, file: &Path, n_vars, t, m: Method| {
        let ladder = if m.refined && case.sweep == Sweep::Steps {
            ladder(&settings.steps, settings.refine_from, case.steps)
        } else {
            Vec::new()
        };
        run::repeated_if_short(|| {
            run::run_one(exe, case, file, n_vars, t, m, &ladder, settings.max_time)
        })
    };
    let methods: Vec<Method> = settings
        .solvers
        .iter()
        .copied()
        .map(Method::plain)
        .chain(settings.refined.iter().copied().map(Method::refined))
        .collect();
    // (sweep, base, transcription, method) → the case that ended its sweep
    // (out of time, or failed), and why.
    type Sweeping = (Sweep, String, TranscriptionKind, Method);
    let mut stopped: Vec<(Sweeping, String, &str)> = Vec::new();
    for case in &cases {
        let file = run::case_file(dir, case);
        crate::fsio::write_atomic(&file, case.text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", file.display()))?;
        let problem =
            crate::problem::parse(&case.text, &case.name, &case.name).map_err(|e| e.to_string())?;
        let family = case
            .name
            .rsplit_once("-N")
            .map_or(case.name.clone(), |(a, _)| a.to_string());
        for &t in &settings.transcriptions {
            let mut p = problem.clone();
            p.grid.transcription = t;
            // From the layout: transcribing here would make this process
            // large (single shooting at N = 1000 holds an 18-million-entry
            // Jacobian pattern).
            let n_vars = crate::transcription::variable_count(&p);
            // Refinement refines N: the arm sweep's cases have no coarser
            // grid to come from.
            for &s in methods
                .iter()
                .filter(|m| !m.refined || case.sweep == Sweep::Steps)
            {
                let key = (case.sweep, family.clone(), t, s);
                let run = match stopped.iter().find(|(k, _, _)| *k == key) {
                    Some((_, smaller, why)) => {
                        made.push(None);
                        run::skipped(case, n_vars, t, s, smaller, why)
                    }
                    None => {
                        let r = once(case, &file, n_vars, t, s);
                        let stop = run::stops_the_sweep(&r);
                        if let Some(why) = stop.filter(|_| case.sweep == Sweep::Steps) {
                            stopped.push((key, case.name.clone(), why));
                        }
                        made.push(stop.is_none().then_some((case, t, s)));
                        r
                    }
                };
                progress(1, &run);
                runs.push(run);
            }
        }
    }
    for pass in 2..=settings.passes {
        for (kept, what) in runs.iter_mut().zip(&made) {
            if let Some((case, t, s)) = *what {
                let file = run::case_file(dir, case);
                let again = once(case, &file, kept.n_vars, t, s);
                progress(pass, &again);
                run::keep_fastest(kept, again, pass);
            }
        }
    }
    let now = crate::suite::utc_now();
    let study = Study {
        kind: settings.kind,
        machine: Machine::current(),
        date: now,
        commit: crate::suite::current_commit(),
        max_time_s: settings.max_time,
        short_runs: Some((run::SHORT_RUN_S, run::SHORT_RUN_REPEATS)),
        passes: settings.passes,
        runs,
    };
    let json = serde_json::to_string_pretty(&study).map_err(|e| e.to_string())?;
    let path = dir.join(RUNS);
    crate::fsio::write_atomic(&path, json.as_bytes())
        .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
    Ok(study)
}

/// The files a study writes into its folder, as its `runs.json` in `dir`
/// lists them (relative paths): `runs.json`, the report and its figures,
/// and each case's problem file. `Err` when `dir` holds no study this
/// tool can read, or one whose case names would lead out of the folder.
pub fn study_files(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let study = load_study(dir)?;
    let mut files = vec![PathBuf::from(RUNS), PathBuf::from("report.md")];
    match study.kind {
        StudyKind::Scaling => {
            files.push(PathBuf::from("figures/arms.svg"));
            for f in report::families(&study) {
                files.push(PathBuf::from(format!("figures/{f}-steps.svg")));
            }
        }
        StudyKind::Grids => {
            for p in grids::problems(&study) {
                if !crate::fsio::is_plain_name(&p) {
                    return Err(format!("its runs name the problem \"{p}\""));
                }
                files.push(PathBuf::from(grids::figure_path(&p)));
            }
        }
    }
    for r in &study.runs {
        if !crate::fsio::is_plain_name(&r.case) {
            return Err(format!("its runs name the case \"{}\"", r.case));
        }
        let p = PathBuf::from("problems").join(format!("{}.toml", r.case));
        if !files.contains(&p) {
            files.push(p);
        }
    }
    Ok(files)
}

/// Reads a study folder's `runs.json`.
pub fn load_study(dir: &Path) -> Result<Study, String> {
    let path = dir.join(RUNS);
    let text = crate::fsio::read_capped(&path, crate::fsio::MAX_TEXT_FILE)
        .map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: not a scaling study: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::ladder;

    /// A refined run solves the study's coarser grids from `from` up; at
    /// `from` and below it has none.
    #[test]
    fn a_refined_run_climbs_the_study_s_coarser_grids() {
        let steps = [10, 30, 100, 300, 1000];
        assert_eq!(ladder(&steps, 30, 1000), vec![30, 100, 300]);
        assert_eq!(ladder(&steps, 30, 100), vec![30]);
        assert!(ladder(&steps, 30, 30).is_empty());
        assert!(ladder(&steps, 30, 10).is_empty());
        assert_eq!(ladder(&[300, 30, 30], 10, 1000), vec![30, 300]);
    }
}
