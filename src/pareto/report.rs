//! A front folder's `front.csv`, `report.md` and `figures/front.svg`, made
//! from its saved files alone: every record is checked against its
//! problem copy first, so the same checked runs give the same bytes.

use std::fmt::Write as _;
use std::path::Path;

use trajbench_solvers::Status;

use super::front;
use super::{FrontManifest, Point, Scalarization};
use crate::ocp::Problem;
use crate::report::format::{sci, secs};
use crate::report::plot::{render, Panel, Series, Style, COLORS};
use crate::solve::SolveReport;
use crate::suite::RunOutcome;

/// One point as read back: its problem, and both runs.
struct Row {
    point: Point,
    problem: Problem,
    warm: RunOutcome,
    cold: RunOutcome,
}

impl Row {
    /// The warm run's record when it converged.
    fn converged(&self) -> Option<&SolveReport> {
        self.warm.report().filter(|r| r.status == Status::Converged)
    }
}

/// Reads a front folder and checks every record; `Err` names the file.
fn load(dir: &Path) -> Result<(FrontManifest, Vec<Row>), String> {
    let m = super::load_manifest(dir)?;
    let base_path = dir.join(super::BASE);
    let base = crate::problem::load(&base_path).map_err(|e| e.to_string().trim().to_string())?;
    if base.name != m.problem {
        return Err(format!(
            "{}: the problem \"{}\", where {} names \"{}\"",
            base_path.display(),
            base.name,
            super::MANIFEST,
            m.problem
        ));
    }
    let mut rows = Vec::with_capacity(m.sweep.len());
    for point in &m.sweep {
        let id = point.id();
        let path = super::problem_path(dir, &id);
        let problem = crate::problem::load(&path).map_err(|e| e.to_string().trim().to_string())?;
        check_copy(&problem, &base, point).map_err(|why| format!("{}: {why}", path.display()))?;
        let nlp = crate::transcription::transcribe(&problem)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        let read = |cold: bool| -> Result<RunOutcome, String> {
            let path = super::run_path(dir, &id, cold);
            let text = crate::fsio::read_capped(&path, crate::fsio::MAX_TEXT_FILE)
                .map_err(|e| format!("{}: {e}", path.display()))?;
            let outcome: RunOutcome = serde_json::from_str(&text)
                .map_err(|e| format!("{}: not a run record: {e}", path.display()))?;
            if let RunOutcome::Solved(r) = &outcome {
                crate::suite::check_record(r, &problem, nlp.as_ref(), m.solver)
                    .map_err(|why| format!("{}: {why}", path.display()))?;
            }
            Ok(outcome)
        };
        let (warm, cold) = (read(false)?, read(true)?);
        rows.push(Row {
            point: point.clone(),
            problem,
            warm,
            cold,
        });
    }
    Ok((m, rows))
}

/// Checks that a point's problem copy is the base problem with the
/// point's scalarization and name, and nothing else changed.
fn check_copy(copy: &Problem, base: &Problem, point: &Point) -> Result<(), String> {
    let mut expected = base.clone();
    expected.name = format!("{}-{}", base.name, point.id());
    match point.scalarization {
        Scalarization::Weighted { time_weight } => expected.cost.time_weight = time_weight,
        Scalarization::Epsilon { total_time_max } => {
            expected.cost.time_weight = 0.0;
            expected.limits.total_time_max = Some(total_time_max);
        }
    }
    // The description is free text; everything the solve reads must agree.
    expected.description = copy.description.clone();
    if *copy != expected {
        return Err(format!(
            "not the base problem with point {}'s {} and name",
            point.id(),
            match point.scalarization {
                Scalarization::Weighted { .. } => "time weight",
                Scalarization::Epsilon { .. } => "bound on T",
            }
        ));
    }
    Ok(())
}

/// The front's figures of each converged point, and the flags of the
/// front module over them (in row order; `false` for other points).
struct Geometry {
    points: Vec<(f64, f64)>,
    converged: Vec<bool>,
    non_dominated: Vec<bool>,
    supported: Vec<bool>,
    knee: Option<usize>,
    reference: (f64, f64),
    hypervolume: f64,
}

fn geometry(rows: &[Row]) -> Geometry {
    let points: Vec<(f64, f64)> = rows
        .iter()
        .map(|r| {
            r.warm
                .report()
                .map_or((f64::NAN, f64::NAN), |s| (s.total_time, s.energy))
        })
        .collect();
    let converged: Vec<bool> = rows.iter().map(|r| r.converged().is_some()).collect();
    let chosen: Vec<(f64, f64)> = points
        .iter()
        .zip(&converged)
        .map(|(&p, &c)| if c { p } else { (f64::INFINITY, f64::INFINITY) })
        .collect();
    let non_dominated: Vec<bool> = front::non_dominated(&chosen)
        .into_iter()
        .zip(&converged)
        .map(|(n, &c)| n && c)
        .collect();
    let supported = front::supported(&points, &non_dominated);
    let knee = front::knee(&points, &non_dominated);
    let reference = front::reference_point(&points, &non_dominated);
    let hypervolume = front::hypervolume(&points, &non_dominated, reference);
    Geometry {
        points,
        converged,
        non_dominated,
        supported,
        knee,
        reference,
        hypervolume,
    }
}

/// Writes `front.csv`, `report.md` and `figures/front.svg` into `dir`
/// from the files saved there.
pub fn write_report(dir: &Path) -> Result<(), String> {
    let (m, rows) = load(dir)?;
    let g = geometry(&rows);
    let write = |name: &str, text: &str| {
        let path = dir.join(name);
        crate::fsio::write_atomic_in(&path, text.as_bytes())
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))
    };
    write(super::CSV, &csv(&rows, &g))?;
    write(super::FIGURE, &figure(&m, &rows, &g)?)?;
    write(super::REPORT, &markdown(&m, &rows, &g))
}

/// The scalarization's parameter columns: the time weight and the bound
/// on `T` (empty where the point has none).
fn parameters(p: &Point, problem: &Problem) -> (f64, Option<f64>) {
    match p.scalarization {
        Scalarization::Weighted { time_weight } => (time_weight, problem.limits.total_time_max),
        Scalarization::Epsilon { total_time_max } => (0.0, Some(total_time_max)),
    }
}

/// The worst scaled violation of a record's constraint families.
fn worst_violation(r: &SolveReport) -> f64 {
    r.violations.iter().map(|v| v.scaled).fold(0.0, f64::max)
}

fn csv(rows: &[Row], g: &Geometry) -> String {
    let mut out = String::from(
        "method,index,time_weight,total_time_max,T,energy,objective,status,max_scaled_violation,non_dominated,supported,iterations_inner,wall_time_s,cold_wall_time_s,cold_status\n",
    );
    for (i, row) in rows.iter().enumerate() {
        let (w, tmax) = parameters(&row.point, &row.problem);
        let tmax = tmax.map_or(String::new(), |t| format!("{t:?}"));
        let status = |o: &RunOutcome| crate::suite::outcome_status(o);
        let fig = |f: fn(&SolveReport) -> f64| {
            row.warm
                .report()
                .map_or(String::new(), |r| format!("{:?}", f(r)))
        };
        let iters = row
            .warm
            .report()
            .map_or(String::new(), |r| r.iterations_inner.to_string());
        let cold_time = row
            .cold
            .report()
            .map_or(String::new(), |r| format!("{:?}", r.wall_time_s));
        let _ = writeln!(
            out,
            "{},{},{w:?},{tmax},{},{},{},{},{},{},{},{iters},{},{cold_time},{}",
            row.point.scalarization.method(),
            row.point.index,
            fig(|r| r.total_time),
            fig(|r| r.energy),
            fig(|r| r.objective),
            status(&row.warm),
            fig(worst_violation),
            g.non_dominated[i],
            g.supported[i],
            fig(|r| r.wall_time_s),
            status(&row.cold),
        );
    }
    out
}

/// The front: T against energy, each point marked by its method and
/// whether it is on the front, reached by a weighted sum, and the knee.
fn figure(m: &FrontManifest, rows: &[Row], g: &Geometry) -> Result<String, String> {
    let pick = |f: &dyn Fn(usize) -> bool| -> Vec<(f64, f64)> {
        (0..rows.len())
            .filter(|&i| f(i))
            .map(|i| g.points[i])
            .collect()
    };
    let method = |i: usize, name: &str| rows[i].point.scalarization.method() == name;
    let mut panel = Panel::new(
        format!("{}: time against energy ({})", m.problem, m.solver),
        "T (s)",
        "energy",
    );
    let mut front: Vec<(f64, f64)> = pick(&|i| g.non_dominated[i]);
    front.sort_by(|a, b| a.0.total_cmp(&b.0));
    panel
        .series
        .push(Series::new("non-dominated front", COLORS[5], front));
    for (name, color) in [("weighted", COLORS[0]), ("epsilon", COLORS[1])] {
        let label = if name == "weighted" {
            "weighted sum"
        } else {
            "ε-constraint"
        };
        let pts = pick(&|i| g.converged[i] && method(i, name) && g.supported[i]);
        panel
            .series
            .push(Series::new(label, color, pts).styled(Style::Points));
    }
    let unreachable = pick(&|i| g.non_dominated[i] && !g.supported[i]);
    panel
        .series
        .push(Series::new("no weighted sum reaches", COLORS[4], unreachable).styled(Style::Points));
    let dominated = pick(&|i| g.converged[i] && !g.non_dominated[i]);
    panel
        .series
        .push(Series::new("dominated", COLORS[3], dominated).styled(Style::Points));
    if let Some(k) = g.knee {
        panel
            .series
            .push(Series::new("knee", COLORS[2], vec![g.points[k]]).styled(Style::Points));
    }
    // A legend entry for what the front has.
    panel.series.retain(|s| !s.points.is_empty());
    render(&[panel], (1, 1), (760, 520))
}

/// The relative difference of two objectives.
fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-12)
}

fn markdown(m: &FrontManifest, rows: &[Row], g: &Geometry) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "# Pareto front of {}: time against energy\n",
        m.problem
    );
    let _ = writeln!(
        out,
        "Generated by `trajbench pareto` ({} points per sweep, method `{}`, backend `{}`{}) on {} ({} cores), {}, commit `{}`. Each point was solved twice, once warm-started from the point before it in its sweep and once cold from the problem file's guess; one run of each{}.\n",
        m.points,
        serde_json::to_value(m.method).ok().and_then(|v| v.as_str().map(String::from)).unwrap_or_default(),
        m.solver,
        m.library.as_ref().map_or(String::new(), |l| format!(", {l}")),
        m.machine.cpu,
        m.machine.cores,
        m.date,
        m.commit,
        m.max_time_s.map_or(String::new(), |t| format!(", each with a limit of {} s", secs(t))),
    );
    summary(&mut out, rows, g);
    ends(&mut out, rows);
    timing(&mut out, rows);
    table(&mut out, rows, g);
    out
}

fn summary(out: &mut String, rows: &[Row], g: &Geometry) {
    let converged = g.converged.iter().filter(|&&c| c).count();
    let nd = g.non_dominated.iter().filter(|&&c| c).count();
    let _ = writeln!(out, "## The front\n\n![front](figures/front.svg)\n");
    let _ = writeln!(
        out,
        "- {converged} of {} points converged; {nd} of them are on the non-dominated front (a point is dominated when another is no worse in T and energy and better in one, both by more than {:.0e} of the front's span in that figure).",
        rows.len(),
        front::DOMINANCE_MARGIN
    );
    let unreachable: Vec<String> = (0..rows.len())
        .filter(|&i| g.non_dominated[i] && !g.supported[i])
        .map(|i| format!("`{}`", rows[i].point.id()))
        .collect();
    if unreachable.is_empty() {
        let _ = writeln!(out, "- Every point of the front lies on its lower convex hull: a weighted sum of T and energy reaches each of them.");
    } else {
        let _ = writeln!(
            out,
            "- {} of the front {} above its lower convex hull, where no weighted sum of T and energy reaches: {}.",
            match unreachable.len() {
                1 => "One point".to_string(),
                n => format!("{n} points"),
            },
            if unreachable.len() == 1 { "lies" } else { "lie" },
            unreachable.join(", ")
        );
    }
    if let Some(k) = g.knee {
        let (t, e) = g.points[k];
        let _ = writeln!(
            out,
            "- The knee (the point farthest below the chord between the front's ends, in figures scaled to the front's span): `{}`, T = {t:.6} s, energy {e:.6}.",
            rows[k].point.id()
        );
    }
    let (rt, re) = g.reference;
    let _ = writeln!(
        out,
        "- Hypervolume {:.6e} (s × energy) against the reference point (T, energy) = ({rt:.6}, {re:.6}), the front's worst value in each figure moved out by a tenth of its span.\n",
        g.hypervolume
    );
}

/// The two ends of the weighted sweep (the file's problem and its
/// energy-only version), warm-chained against cold.
fn ends(out: &mut String, rows: &[Row]) {
    let weighted: Vec<&Row> = rows
        .iter()
        .filter(|r| matches!(r.point.scalarization, Scalarization::Weighted { .. }))
        .collect();
    let (Some(first), Some(last)) = (weighted.first(), weighted.last()) else {
        return;
    };
    let _ = writeln!(out, "## The ends against single solves\n");
    let _ = writeln!(out, "| end | time weight | objective (sweep) | objective (cold solve) | relative difference | T (sweep) | T (cold) |");
    let _ = writeln!(out, "|---|---|---|---|---|---|---|");
    for (label, row) in [
        ("time-weighted (the file's weights)", first),
        ("energy only", last),
    ] {
        let (w, _) = parameters(&row.point, &row.problem);
        match (row.warm.report(), row.cold.report()) {
            (Some(a), Some(b)) => {
                let _ = writeln!(
                    out,
                    "| {label} | {w} | {:.10} | {:.10} | {} | {:.6} | {:.6} |",
                    a.objective,
                    b.objective,
                    sci(relative(a.objective, b.objective)),
                    a.total_time,
                    b.total_time
                );
            }
            _ => {
                let _ = writeln!(out, "| {label} | {w} | — | — | — | — | — |");
            }
        }
    }
    for (label, row) in [("time-weighted", first), ("energy-only", last)] {
        if let (Some(a), Some(b)) = (row.warm.report(), row.cold.report()) {
            let d = relative(a.objective, b.objective);
            if d > 1e-6 {
                let _ = writeln!(
                    out,
                    "\nThe sweep's {label} end is {} than the cold solve's by {}: the two solves ended at different KKT points of the problem (on a variable grid the bundled problems have several nearby ones, docs/formulation.md §2.2).",
                    if a.objective < b.objective { "lower" } else { "higher" },
                    sci(d)
                );
            }
        }
    }
    let _ = writeln!(out);
}

/// The sweep's wall time against the cold solves of the same points,
/// for each method's sweep and for the whole front.
fn timing(out: &mut String, rows: &[Row]) {
    let one = rows
        .first()
        .and_then(|r| r.cold.report())
        .map(|s| s.wall_time_s);
    let _ = writeln!(
        out,
        "## Warm starts
"
    );
    let _ = writeln!(out, "| sweep | points | wall time, warm-started (s) | inner iterations | converged | wall time, cold (s) | inner iterations | converged | warm / one cold solve of the file's problem |");
    let _ = writeln!(out, "|---|---:|---:|---:|---|---:|---:|---|---:|");
    let sweeps: [(&str, Option<&str>); 3] = [
        ("weighted sum", Some("weighted")),
        ("ε-constraint", Some("epsilon")),
        ("the whole front", None),
    ];
    for (label, method) in sweeps {
        let chosen: Vec<&Row> = rows
            .iter()
            .filter(|r| method.is_none_or(|m| r.point.scalarization.method() == m))
            .collect();
        if chosen.is_empty() || (method.is_none() && sweeps_in(rows) < 2) {
            continue;
        }
        let sum = |f: &dyn Fn(&SolveReport) -> f64, cold: bool| -> f64 {
            chosen
                .iter()
                .filter_map(|r| {
                    if cold {
                        r.cold.report()
                    } else {
                        r.warm.report()
                    }
                })
                .map(f)
                .sum()
        };
        let count = |cold: bool| {
            chosen
                .iter()
                .filter(|r| {
                    let o = if cold { &r.cold } else { &r.warm };
                    o.report().is_some_and(|s| s.status == Status::Converged)
                })
                .count()
        };
        let warm = sum(&|s| s.wall_time_s, false);
        let _ = writeln!(
            out,
            "| {label} | {} | {} | {} | {} of {} | {} | {} | {} of {} | {} |",
            chosen.len(),
            secs(warm),
            sum(&|s| s.iterations_inner as f64, false),
            count(false),
            chosen.len(),
            secs(sum(&|s| s.wall_time_s, true)),
            sum(&|s| s.iterations_inner as f64, true),
            count(true),
            chosen.len(),
            one.filter(|&t| t > 0.0)
                .map_or("—".into(), |t| format!("{:.2}", warm / t)),
        );
    }
    if let Some(one) = one {
        let _ = writeln!(
            out,
            "\nOne cold solve of the file's problem (`weighted-00`) took {} s. The ε-constraint sweep starts from the weighted sum's first point, so its time does not count that point's solve.\n",
            secs(one)
        );
    }
}

/// How many methods' sweeps the front has.
fn sweeps_in(rows: &[Row]) -> usize {
    let w = rows
        .iter()
        .any(|r| r.point.scalarization.method() == "weighted");
    let e = rows
        .iter()
        .any(|r| r.point.scalarization.method() == "epsilon");
    usize::from(w) + usize::from(e)
}

fn table(out: &mut String, rows: &[Row], g: &Geometry) {
    let _ = writeln!(out, "## Every point\n");
    let _ = writeln!(out, "In the order solved; `warm from` is the point whose solution and multipliers started it. All figures are the warm-started run's but the last two columns.\n");
    let _ = writeln!(out, "| point | time weight | T ≤ | T (s) | energy | objective | status | worst violation | front | warm from | inner it. | wall (s) | cold inner it. | cold wall (s) |");
    let _ = writeln!(
        out,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for (i, row) in rows.iter().enumerate() {
        let (w, tmax) = parameters(&row.point, &row.problem);
        let tmax = match row.point.scalarization {
            Scalarization::Epsilon { .. } => tmax.map_or("—".into(), |t| format!("{t:.6}")),
            Scalarization::Weighted { .. } => "—".into(),
        };
        let mark = match (g.non_dominated[i], g.supported[i], g.knee == Some(i)) {
            (true, _, true) => "knee",
            (true, true, false) => "yes",
            (true, false, false) => "yes, no weighted sum",
            (false, _, _) if g.converged[i] => "dominated",
            _ => "—",
        };
        let figs = row.warm.report().map_or("| — | — | — |".into(), |r| {
            format!(
                "| {:.6} | {:.6} | {:.8} |",
                r.total_time, r.energy, r.objective
            )
        });
        let run = |o: &RunOutcome| {
            o.report().map_or("— | —".into(), |r| {
                format!("{} | {}", r.iterations_inner, secs(r.wall_time_s))
            })
        };
        let _ = writeln!(
            out,
            "| `{}` | {w:.4} | {tmax} {figs} {} | {} | {mark} | {} | {} | {} |",
            row.point.id(),
            crate::suite::outcome_status(&row.warm),
            row.warm
                .report()
                .map_or("—".into(), |r| sci(worst_violation(r))),
            row.point
                .warm_from
                .as_deref()
                .map_or("the file's guess".into(), |f| format!("`{f}`")),
            run(&row.warm),
            run(&row.cold),
        );
    }
}
