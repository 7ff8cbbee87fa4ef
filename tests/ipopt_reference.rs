//! serial3r-line and pkm-line against a second transcription of each,
//! written apart from trajbench: `docs/ipopt/` writes both problems again
//! in CasADi from docs/formulation.md (its own Newton–Euler for the arm with
//! friction and gearing, the manipulator's Lagrange model, the trapezoid
//! quadrature, the singularity term, every row and its scale), solves them
//! with IPOPT and saves IPOPT's solutions with the script's objective and
//! rows there (`tests/data/reference/ipopt_*.json`).
//!
//! At those points, which trajbench never computed, trajbench's objective
//! and rows must be the script's; and on the uniform grids, where the
//! optimum from the bundled guess is unique (docs/formulation.md §2.2), the ALD
//! must reach IPOPT's optimum.

mod common;

use common::{bundled_problem, floats, reference, rel, solve_with};
use serde_json::Value;
use trajbench::suite::SolverName;
use trajbench::transcription::SingleShooting;
use trajbench_solvers::{Nlp, Status, Tolerances};

/// The reference points and the bundled problem each is of.
const POINTS: [(&str, &str); 4] = [
    ("ipopt_serial3r_line.json", "serial3r-line"),
    ("ipopt_serial3r_line_uniform.json", "serial3r-line-uniform"),
    ("ipopt_pkm_line.json", "pkm-line"),
    ("ipopt_pkm_line_uniform.json", "pkm-line-uniform"),
];

/// The rows sorted: the script orders them its own way, so they compare as
/// a multiset. That checks every row's value (the NLP's feasible set does
/// not depend on their order), not which row is which, i.e. not the family
/// and sample a message names (tests/ald_solve.rs's re-evaluation checks
/// each limit on the saved trajectory by its own meaning).
fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}

fn assert_rows_agree(what: &str, got: Vec<f64>, reference: &Value) {
    let (got, want) = (sorted(got), sorted(floats(reference)));
    assert_eq!(got.len(), want.len(), "{what}: row count");
    for (i, (g, w)) in got.iter().zip(&want).enumerate() {
        assert!(
            (g - w).abs() <= 1e-12,
            "{what}: sorted row {i}: trajbench {g:.15e}, CasADi {w:.15e}"
        );
    }
}

#[test]
fn the_objective_and_rows_at_ipopts_solutions_are_the_independent_scripts() {
    for (file, name) in POINTS {
        let r = reference(file);
        assert_eq!(r["problem"], name, "{file}");
        let nlp = SingleShooting::new(&bundled_problem(name)).unwrap();
        let d = nlp.dims();
        let w = floats(&r["w"]);
        assert_eq!(w.len(), d.n_vars, "{file}: variables");

        let f = nlp.objective(&w).unwrap();
        let want = r["objective"].as_f64().unwrap();
        assert!(
            rel(f, want) <= 1e-12,
            "{name}: objective {f:.15e}, CasADi {want:.15e}"
        );

        let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
        nlp.constraints(&w, &mut c, &mut g).unwrap();
        assert_rows_agree(&format!("{name}: equalities"), c, &r["eq"]);
        assert_rows_agree(&format!("{name}: inequalities"), g, &r["ineq"]);
    }
}

/// Both solved tighter than the defaults (the ALD to 1e-9; IPOPT to its
/// `tol` of 1e-10): within 1e-6 a converged point may lie further from the
/// optimum in objective than 1e-6 (see tests/multiple_shooting.rs).
#[test]
fn the_ald_reaches_ipopts_optimum_on_the_uniform_grids() {
    for (file, name) in POINTS {
        if !name.ends_with("-uniform") {
            continue;
        }
        let want = reference(file)["objective"].as_f64().unwrap();
        let mut p = bundled_problem(name);
        p.tolerances = Tolerances {
            primal: 1e-9,
            stationarity: 1e-9,
            complementarity: 1e-09,
            ..Default::default()
        };
        let run = solve_with(&p, SolverName::Ald);
        assert_eq!(run.status, Status::Converged, "{name}: {}", run.message);
        assert!(
            rel(run.objective, want) <= 1e-8,
            "{name}: the ALD's {:.12e} against IPOPT's {want:.12e}",
            run.objective
        );
    }
}
