//! `trajbench solve`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use trajbench::ocp::TranscriptionKind;
use trajbench::solve::{solve_from, SolveReport};
use trajbench::suite::SolverName;
use trajbench::transcription::transcribe;
use trajbench::warm::warm_start;
use trajbench_solvers::ald::{InnerDirection, Preset, Variant};
use trajbench_solvers::observer::{Silent, TablePrinter};
use trajbench_solvers::{Backend, Observer, SolveOptions};

use super::check::load;
use super::EXIT_FAILURE;

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum VariantArg {
    /// Plain PHR augmented Lagrangian.
    Plain,
    /// ALDP: equalities kept by tangent projection and restoration.
    Projected,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PresetArg {
    /// The default schedule.
    Robust,
    /// The thesis's parameter values (thesis section 4.7.3).
    Thesis,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum InnerArg {
    /// Newton with a sparse Hessian (multiple shooting), preconditioned L-BFGS with a dense one (single shooting), else L-BFGS.
    Auto,
    /// L-BFGS with gradient projection and a diagonal initial matrix (the thesis's method).
    Lbfgs,
    /// L-BFGS whose initial matrix is the augmented Lagrangian's factored Hessian, refreshed every `preconditioner_refresh` iterations.
    Preconditioned,
    /// Newton directions with the augmented Lagrangian's Hessian.
    Newton,
}

#[derive(Debug, Args)]
pub struct SolveArgs {
    /// The problem file (TOML).
    pub problem: PathBuf,
    /// The backend.
    #[arg(long, value_enum, default_value = "ald")]
    pub solver: SolverName,
    /// ALD variant (overrides `[solver.ald] variant`).
    #[arg(long, value_enum)]
    pub variant: Option<VariantArg>,
    /// ALD schedule preset (overrides `[solver.ald] preset`).
    #[arg(long, value_enum)]
    pub preset: Option<PresetArg>,
    /// ALD inner direction (overrides `[solver.ald] inner`).
    #[arg(long, value_enum)]
    pub inner: Option<InnerArg>,
    /// Transcription (overrides `[grid] transcription`): the controls only,
    /// or the states too with the rollout as defect constraints.
    #[arg(long, value_enum)]
    pub transcription: Option<TranscriptionKind>,
    #[command(flatten)]
    pub set: super::Sets,
    /// Wall-time limit in seconds. The solve ends with status `max_time`
    /// and its best point. Work that cannot be interrupted (a Hessian
    /// assembly, a factorization, a polish step) is not started if, judged
    /// by what it took last time, it would end past the limit (the first
    /// of each kind has no such record, except the ALD's first polish step,
    /// judged by its last Hessian evaluation and factorization); a QP of
    /// the SQP stops at the first of Clarabel's interior-point iterations
    /// that ends past it.
    #[arg(long)]
    pub max_time: Option<f64>,
    /// Start from a saved solve instead of the problem's initial guess: a
    /// record that `solve --out` or `--json` wrote, or a run file of
    /// `bench`. Its trajectory's accelerations and step lengths (and, in
    /// multiple shooting, its states) give the start, so the record may be
    /// of either transcription, or of another problem with as many joints
    /// and steps (a uniform grid only one whose step lengths are equal). Its
    /// multipliers are carried over when it is of this problem (same name,
    /// same rows); otherwise they start at zero, and stderr says why.
    #[arg(long, value_name = "RECORD")]
    pub warm_start: Option<PathBuf>,
    /// Grid continuation: on a variable grid, solve the same problem on a
    /// uniform grid first and start the variable grid from its point and
    /// multipliers. The record is the second solve's; its wall time is
    /// both solves'.
    #[arg(long, conflicts_with = "warm_start")]
    pub grid_continuation: bool,
    /// Mesh refinement: solve the same problem on this many steps first
    /// (fewer than the file's, the step-length bounds scaled to match) and
    /// start the file's grid from that motion and its multipliers, read as
    /// functions of time. Several increasing counts (`30,100,300`) make a
    /// ladder, each grid started from the one before. The record is the
    /// last solve's; its wall time and iteration counts are every solve's.
    /// Not for problems with via points.
    #[arg(
        long,
        value_name = "STEPS",
        value_delimiter = ',',
        conflicts_with_all = ["warm_start", "grid_continuation"]
    )]
    pub refine_from: Vec<usize>,
    /// Start from a trained online planner's plan (a model that `nefumop
    /// train` wrote): its motion from the problem's start to its target,
    /// as the initial guess in place of the file's `[initial_guess]`
    /// (docs/formulation.md §5), with the least-squares multipliers at
    /// that point; stderr says how far the plan ends from the target.
    #[arg(long, value_name = "MODEL", conflicts_with_all = ["warm_start", "grid_continuation", "refine_from"])]
    pub guess_from: Option<PathBuf>,
    /// Print one JSON object (the full record, trajectory included) on
    /// stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON record to this file.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Print a table of the outer iterations on stderr while solving;
    /// given twice (`-vv`), the ALD's inner iterations too: for each
    /// accepted step the merit `Φ`, the measure it started from and the
    /// tolerance `ω` it must reach, the step length, the trial points of
    /// the line search and the free variables.
    #[arg(long, short, action = clap::ArgAction::Count)]
    pub verbose: u8,
}

fn backend(args: &SolveArgs, problem: &trajbench::ocp::Problem) -> Backend {
    let mut backend = args.solver.backend(problem);
    // (ALD flags with another backend are refused in `run`.)
    if let Backend::Ald(s) = &mut backend {
        if let Some(v) = args.variant {
            s.variant = match v {
                VariantArg::Plain => Variant::Plain,
                VariantArg::Projected => Variant::Projected,
            };
        }
        if let Some(i) = args.inner {
            s.inner = match i {
                InnerArg::Auto => InnerDirection::Auto,
                InnerArg::Lbfgs => InnerDirection::Lbfgs,
                InnerArg::Preconditioned => InnerDirection::Preconditioned,
                InnerArg::Newton => InnerDirection::Newton,
            };
        }
        if let Some(p) = args.preset {
            s.preset = match p {
                PresetArg::Robust => Preset::Robust,
                PresetArg::Thesis => Preset::Thesis,
            };
        }
    }
    backend
}

pub(super) fn run(args: &SolveArgs) -> ExitCode {
    if args.solver == SolverName::Aldp && args.variant == Some(VariantArg::Plain) {
        eprintln!(
            "error: --solver aldp is the ALD's projected variant; --variant plain contradicts it \
             (the plain variant is --solver ald)"
        );
        return ExitCode::from(2);
    }
    let ald_flags = [
        ("--variant", args.variant.is_some()),
        ("--inner", args.inner.is_some()),
        ("--preset", args.preset.is_some()),
    ];
    if !matches!(args.solver, SolverName::Ald | SolverName::Aldp) {
        if let Some((flag, _)) = ald_flags.iter().find(|(_, given)| *given) {
            eprintln!(
                "error: {flag} is a setting of the ALD (--solver ald or aldp), not of --solver {}",
                args.solver
            );
            return ExitCode::from(2);
        }
    }
    if let (Some(own), Some(asked)) = (args.solver.transcription(), args.transcription) {
        if own != asked {
            eprintln!(
                "error: --solver {} solves in {}; --transcription {} contradicts it (--solver ipopt \
                 takes --transcription)",
                args.solver,
                own.label(),
                asked.label()
            );
            return ExitCode::from(2);
        }
    }
    if let Err(code) = super::require_backends(&[args.solver]) {
        return code;
    }
    if let Some(out) = &args.out {
        let mut inputs = vec![args.problem.as_path()];
        inputs.extend(args.warm_start.as_deref());
        inputs.extend(args.guess_from.as_deref());
        if let Err(code) = super::refuse_input_as_output(out, &inputs) {
            return code;
        }
    }
    let mut problem = match load(&args.problem, &args.set.overrides, args.json) {
        Ok((p, _)) => p,
        Err(code) => return code,
    };
    if let Some(t) = args.transcription.or(args.solver.transcription()) {
        problem.grid.transcription = t;
    }
    let max_time = match super::max_time(args.max_time) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let options = SolveOptions {
        tolerances: problem.tolerances,
        max_time,
    };
    let backend = backend(args, &problem);
    let mut printer = TablePrinter::new(std::io::stderr());
    if args.verbose > 1 {
        printer = printer.with_inner();
    }
    let mut silent = Silent;
    let observer: &mut dyn Observer = if args.verbose > 0 {
        &mut printer
    } else {
        &mut silent
    };
    let nlp = match transcribe(&problem) {
        Ok(nlp) => nlp,
        Err(e) => {
            eprintln!("error: {}: {e}", args.problem.display());
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    if args.grid_continuation || !args.refine_from.is_empty() {
        let solved = if args.refine_from.is_empty() {
            trajbench::solve::solve_by_grid_continuation(&problem, &backend, &options, observer)
        } else {
            trajbench::solve::solve_by_refinement(
                &problem,
                &args.refine_from,
                &backend,
                &options,
                observer,
            )
        };
        return match solved {
            Ok(mut report) => {
                report.overrides = args.set.given();
                finish(args, report)
            }
            Err(e) => {
                eprintln!("error: {}: {e}", args.problem.display());
                ExitCode::from(EXIT_FAILURE)
            }
        };
    }
    let start = match (&args.warm_start, &args.guess_from) {
        (None, None) => Ok(None),
        (None, Some(path)) => trajbench::online::train::Model::read(path)
            .and_then(|m| trajbench::online::plan::learned_guess(&m, nlp.as_ref()))
            .map(|s| Some(("--guess-from", path, s)))
            .map_err(|e| format!("--guess-from: {e}")),
        (Some(path), _) => warm_start(path, nlp.as_ref())
            .map(|s| Some(("--warm-start", path, s)))
            .map_err(|e| format!("--warm-start: {e}")),
    };
    let (w0, warm) = match start {
        Ok(None) => (nlp.initial_point(), None),
        Ok(Some((flag, path, start))) => {
            for note in &start.notes {
                eprintln!("note: {flag} {}: {note}", path.display());
            }
            (start.w, start.multipliers)
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    let mut report = match solve_from(
        nlp.as_ref(),
        &w0,
        warm.as_ref(),
        &backend,
        &options,
        observer,
    ) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {}: {e}", args.problem.display());
            return ExitCode::from(EXIT_FAILURE);
        }
    };
    report.overrides = args.set.given();
    finish(args, report)
}

/// Notes, the record's file and the summary or JSON of a finished solve.
fn finish(args: &SolveArgs, report: SolveReport) -> ExitCode {
    // A direction asked for that the variant does not take is said.
    if let (Some(InnerArg::Newton), Backend::Ald(ran)) = (args.inner, &report.settings) {
        if ran.inner != InnerDirection::Newton {
            eprintln!(
                "note: --inner newton: the projected variant has no Newton directions (they would \
                 need the KKT system of the tangent space) and takes Hessian-preconditioned L-BFGS \
                 directions instead"
            );
        }
    }
    let json = serde_json::to_string_pretty(&report).expect("serializable");
    if let Some(out) = &args.out {
        if let Err(code) = super::write_output(out, json.as_bytes()) {
            return code;
        }
    }
    if args.json {
        super::emit(&(json + "\n"))
    } else {
        super::emit(&summary(&report, &report.settings))
    }
}

fn summary(r: &SolveReport, backend: &Backend) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let variant = match backend {
        Backend::Ald(s) => {
            // The schedule values that changed the preset's, as given.
            let number = |v: f64| match v.abs() {
                a if a == 0.0 || (1e-3..1e5).contains(&a) => format!("{v}"),
                _ => format!("{v:e}"),
            };
            let changed: Vec<String> = s.schedule.as_deref().map_or(Vec::new(), |c| {
                c.given()
                    .into_iter()
                    .map(|(name, v)| format!("{name} = {}", number(v)))
                    .collect()
            });
            let changed = if changed.is_empty() {
                String::new()
            } else {
                format!(" with {}", changed.join(", "))
            };
            let lower = |x: &dyn std::fmt::Debug| format!("{x:?}").to_lowercase();
            format!(
                " ({}, {} schedule{changed}, {} inner)",
                lower(&s.variant),
                lower(&s.preset),
                lower(&s.inner)
            )
        }
        Backend::Sqp(s) => format!(" ({:?} Hessian)", s.hessian).to_lowercase(),
        Backend::Penalty(_) => " (argmin L-BFGS, More–Thuente)".to_string(),
        Backend::Ipopt(s) => format!(
            " ({}, {} Hessian)",
            r.library.as_deref().unwrap_or("IPOPT"),
            match s.hessian_approximation {
                trajbench_solvers::ipopt::HessianApproximation::LimitedMemory => "limited-memory",
                _ => "exact",
            }
        ),
    };
    let _ = writeln!(
        o,
        "{} solved by {}{variant}, {}",
        r.problem,
        r.solver,
        r.transcription.label()
    );
    if !r.overrides.is_empty() {
        let _ = writeln!(o, "set          {}", r.overrides.join(", "));
    }
    let _ = writeln!(o, "status       {}: {}", r.status, r.message);
    let _ = writeln!(o, "objective    {:.10e}", r.objective);
    let _ = writeln!(o, "duration T   {:.6} s (of the motion)", r.total_time);
    let _ = writeln!(o, "energy       {:.6e}", r.energy);
    let _ = writeln!(o);
    let _ = writeln!(
        o,
        "                                   (common KKT evaluator)"
    );
    let _ = writeln!(
        o,
        "Objective...............................: {:.16e}",
        r.kkt.objective
    );
    let _ = writeln!(
        o,
        "Dual infeasibility (stationarity).......: {:.16e}",
        r.kkt.stationarity
    );
    let _ = writeln!(
        o,
        "Constraint violation....................: {:.16e}",
        r.kkt.primal_infeasibility
    );
    let _ = writeln!(
        o,
        "Complementarity.........................: {:.16e}",
        r.kkt.complementarity
    );
    let _ = writeln!(
        o,
        "Multiplier sign violation...............: {:.16e}",
        r.kkt.dual_infeasibility
    );
    let _ = writeln!(
        o,
        "Overall NLP error.......................: {:.16e}",
        r.kkt.overall_error()
    );
    let _ = writeln!(o);
    let iterations = match backend {
        Backend::Ald(_) => format!(
            "{} outer (multiplier or penalty updates), {} inner (steps of the subproblems)",
            r.iterations_outer, r.iterations_inner
        ),
        Backend::Sqp(_) => format!(
            "{} (one QP each; {} interior-point iterations of Clarabel in all)",
            r.iterations_outer, r.iterations_qp
        ),
        Backend::Penalty(_) => format!(
            "{} outer (penalty values), {} inner (argmin L-BFGS iterations)",
            r.iterations_outer, r.iterations_inner
        ),
        Backend::Ipopt(_) => format!("{} (IPOPT's)", r.iterations_outer),
    };
    let _ = writeln!(o, "iterations   {iterations}");
    let e = &r.evaluations;
    let _ = writeln!(
        o,
        "evaluations  {} objective, {} constraints, {} gradients of f, {} Lagrangian gradients, {} Jacobians, {} Hessians",
        e.objective, e.constraints, e.gradient, e.lagrangian_gradient, e.jacobian, e.hessian
    );
    let _ = writeln!(o, "wall time    {:.4} s (of the solve)", r.wall_time_s);
    o
}
