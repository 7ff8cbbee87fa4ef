//! Every backend on the classic test set (62 Hock–Schittkowski problems,
//! `testproblems::classic`) from the collection's starts, judged by the
//! common KKT evaluator: how many each solves (converged at the known
//! optimal objective) may not fall below what it solves today, and the
//! defects once found on such problems stay fixed.

use trajbench_solvers::ald::{AldSettings, Variant};
use trajbench_solvers::testproblems::classic::{self, Outcome};
use trajbench_solvers::{Backend, SolveOptions, Status, Tolerances};

fn options() -> SolveOptions {
    SolveOptions {
        tolerances: Tolerances::default(),
        max_time: Some(std::time::Duration::from_secs(30)),
    }
}

fn run(backend: &Backend) -> Vec<(&'static str, Outcome)> {
    classic::all()
        .iter()
        .map(|p| (p.name, classic::solve(p, backend, &options())))
        .collect()
}

fn solved(outcomes: &[(&'static str, Outcome)]) -> Vec<&'static str> {
    outcomes
        .iter()
        .filter(|(_, o)| o.solved())
        .map(|(n, _)| *n)
        .collect()
}

/// Asserts that `backend` solves at least `floor` problems, and every one
/// of `must`; the message lists what it did not solve and how it ended.
fn check(label: &str, backend: Backend, floor: usize, must: &[&str]) {
    let outcomes = run(&backend);
    let ok = solved(&outcomes);
    let missed: Vec<String> = outcomes
        .iter()
        .filter(|(_, o)| !o.solved())
        .map(|(n, o)| format!("{n}: {} (f = {:.6}) {}", o.status, o.objective, o.message))
        .collect();
    assert!(
        ok.len() >= floor,
        "{label} solved {} of {}, at least {floor} expected; not solved:\n{}",
        ok.len(),
        outcomes.len(),
        missed.join("\n")
    );
    for name in must {
        assert!(
            ok.contains(name),
            "{label} no longer solves {name}:\n{}",
            missed.join("\n")
        );
    }
    // Every problem of the set is feasible: `infeasible` is a claim that
    // needs evidence (a stationary point of the violation), and a backend
    // that stalls short of feasibility says so instead. The penalty method
    // called HS019 infeasible at ρ = 1e10 where its violation, 0.49, still
    // fell along its gradient; the ALD and the penalty method called HS106
    // infeasible where its one violated row, whose gradient is 1e6 times
    // smaller than the others', could still fall.
    for (n, o) in &outcomes {
        assert!(
            o.status != Status::Infeasible,
            "{label} calls the feasible {n} infeasible: {}",
            o.message
        );
    }
    // A status other than converged names what the point still lacks.
    for (n, o) in &outcomes {
        if o.status != Status::Converged {
            assert!(
                !o.message.is_empty(),
                "{label} on {n}: {} without a message",
                o.status
            );
        }
    }
}

#[test]
fn the_ald_solves_the_classic_set() {
    check(
        "ald",
        Backend::Ald(AldSettings::default()),
        56,
        &["hs009", "hs016", "hs019", "hs034"],
    );
}

/// HS116's KKT points are degenerate vertices: 11 rows and 2 bounds active
/// in 13 variables, their gradients linearly dependent, so the multipliers
/// form a set, not a point. The ALD's polish judged its Newton steps by
/// least-squares multipliers with the negative ones clipped, which left
/// stationarity at 0.1 at every point near the optimum: every step was
/// refused, every subproblem from the ninth outer iteration on hit its
/// 5 000-iteration cap, and the solve ended at the 50 000 cap with the
/// objective right to 1.8e-7. With the multipliers found under their sign
/// constraints, it converges at a KKT point well within the caps (at
/// f = 97.591035, a vertex 3.6e-5 above IPOPT's 97.587511, since the
/// Newton steps take the held variables' move into account).
#[test]
fn the_ald_does_not_stall_at_hs116s_degenerate_vertex() {
    let p = classic::named("hs116").unwrap();
    for variant in [Variant::Plain, Variant::Projected] {
        let s = AldSettings {
            variant,
            ..AldSettings::default()
        };
        let cap = s.max_total_inner_iterations;
        let o = classic::solve(&p, &Backend::Ald(s), &options());
        assert_eq!(o.status, Status::Converged, "{variant:?}: {}", o.message);
        assert!(
            o.iterations < cap / 2,
            "{variant:?}: {} inner iterations",
            o.iterations
        );
        assert!(o.error < 1e-4, "{variant:?}: f = {}", o.objective);
    }
}

#[test]
fn the_projected_ald_solves_the_classic_set() {
    let s = AldSettings {
        variant: Variant::Projected,
        ..AldSettings::default()
    };
    check("aldp", Backend::Ald(s), 56, &["hs039", "hs040"]);
}

/// HS009's Lagrangian Hessian is exactly zero at its start: the SQP's
/// first QP needs the identity shift (it ended in `numerical_error` at
/// iteration 0 before). At HS032's optimum `(0, 0, 1)` the bound `x₁ ≥ 0`
/// is active with a zero multiplier: every interior-point QP stopped
/// `x₁ ≈ 1e-6` short of it, and the point with `x₁` on the bound left
/// `x₁ + x₂ + x₃ = 1` by as much, so it ended at 1 000 iterations with
/// stationarity 7.5e-6; the snapped point is now restored onto the
/// constraints by the other variables. HS108, after a step to a very
/// infeasible point, has multipliers of 5e5 on bilinear rows, whose
/// curvature lies off the diagonal: no shift relative to the diagonal made
/// the Hessian positive definite, and the SQP ended in `numerical_error`
/// at primal infeasibility 0.25 (Gershgorin's bound now gives one).
#[test]
fn the_sqp_solves_the_classic_set_and_starts_where_the_hessian_vanishes() {
    check(
        "sqp",
        Backend::Sqp(Default::default()),
        47,
        &["hs009", "hs032"],
    );
}

/// The penalty method's bound multipliers come from the Lagrangian
/// gradient on the bound: with the distance to the box (zero at a
/// subproblem's minimizer, where the model is flat outside the box) it
/// solved none of HS003, HS004, HS016, HS021, where a bound is active.
#[test]
fn the_penalty_method_solves_with_active_bounds() {
    check(
        "penalty",
        Backend::Penalty(Default::default()),
        27,
        &["hs003", "hs004", "hs016", "hs021"],
    );
}

#[test]
fn ipopt_solves_the_classic_set_where_installed() {
    if trajbench_solvers::ipopt::available().is_err() {
        assert!(
            std::env::var_os("TRAJBENCH_REQUIRE_IPOPT").is_none(),
            "IPOPT is required here"
        );
        eprintln!("note: IPOPT's library is not installed; its part of the classic set is skipped");
        return;
    }
    check("ipopt", Backend::Ipopt(Default::default()), 58, &[]);
}
