//! A saved run checked against what it claims to be, before a report
//! prints it: a record of the problem copy it is filed under, by the
//! backend its name says, in the transcription that backend entry solves in
//! (the copy's, or `ipopt-ms`'s multiple shooting), whose stored
//! residuals and status are those the common KKT evaluator computes again
//! at its saved point and multipliers.

use trajbench_solvers::kkt::{self, KktResiduals};
use trajbench_solvers::{Backend, Nlp, Status};

use super::SolverName;
use crate::ocp::Problem;
use crate::solve::SolveReport;
use crate::transcription::Transcription;

/// The relative agreement demanded of a stored residual and its
/// recomputation: the same code on the same point gives the same bits;
/// this leaves room for another build's rounding only, or another exact
/// derivative code's (the arm's adjoint step gradients moved a stored
/// stationarity of 1e-8 by 1.2e-16).
const AGREEMENT: f64 = 1e-9;

/// The scale below which the agreement is absolute (`AGREEMENT ·
/// AGREEMENT_FLOOR`): a small residual is the difference of terms of the
/// order of the evaluator's scaled gradients, and rounding moves it by a
/// few ulps of those terms, not of itself.
const AGREEMENT_FLOOR: f64 = 1e-3;

/// Checks `record`, filed as a run of `solver` on `problem` (whose NLP is
/// `nlp`); `Err` says what disagrees.
pub fn check_record(
    record: &SolveReport,
    problem: &Problem,
    nlp: &dyn Transcription,
    solver: SolverName,
) -> Result<(), String> {
    check_sizes(record, nlp)?;
    if record.problem != problem.name {
        return Err(format!(
            "a record of problem \"{}\", filed under \"{}\"",
            record.problem, problem.name
        ));
    }
    let expected = solver.backend(problem);
    let same_backend = match (&expected, &record.settings) {
        (Backend::Ald(a), Backend::Ald(b)) => a.variant == b.variant,
        (a, b) => std::mem::discriminant(a) == std::mem::discriminant(b),
    };
    if !same_backend || record.solver != expected.name() {
        return Err(format!(
            "a record of backend \"{}\", filed under {solver}",
            record.solver
        ));
    }
    if record.transcription != nlp.kind() {
        return Err(format!(
            "a record of the {} transcription; {solver} solves the problem copy in {}",
            record.transcription.label(),
            nlp.kind().label()
        ));
    }
    let tol = record.tolerances.unwrap_or(problem.tolerances);
    if tol != problem.tolerances {
        return Err("judged by other tolerances than the problem copy's".into());
    }
    let k = kkt::evaluate(nlp, &record.w, &record.multipliers)
        .map_err(|e| format!("its point cannot be evaluated on the problem copy: {e}"))?;
    compare(&record.kkt, &k)?;
    let converged = k.is_converged(&tol);
    if (record.status == Status::Converged) != converged {
        let unmet: Vec<&str> = k.unmet(&tol).iter().map(|r| r.as_str()).collect();
        return Err(format!(
            "its status is {}, but the common evaluator finds it {}",
            record.status,
            if converged {
                "converged".to_string()
            } else {
                format!("not converged ({})", unmet.join(", "))
            }
        ));
    }
    Ok(())
}

/// The stored residuals against the recomputed ones.
fn compare(stored: &KktResiduals, computed: &KktResiduals) -> Result<(), String> {
    for (name, a, b) in [
        ("objective", stored.objective, computed.objective),
        ("stationarity", stored.stationarity, computed.stationarity),
        (
            "primal infeasibility",
            stored.primal_infeasibility,
            computed.primal_infeasibility,
        ),
        (
            "complementarity",
            stored.complementarity,
            computed.complementarity,
        ),
        (
            "dual infeasibility",
            stored.dual_infeasibility,
            computed.dual_infeasibility,
        ),
    ] {
        let scale = a.abs().max(b.abs()).max(AGREEMENT_FLOOR);
        if !((a - b).abs() <= AGREEMENT * scale) {
            return Err(format!(
                "its {name} is stored as {a:e}, the common evaluator computes {b:e} at its point"
            ));
        }
    }
    Ok(())
}

/// The sizes of `record`'s point and multipliers against `nlp`'s, so that
/// a record of another problem is refused before anything indexes it.
fn check_sizes(record: &SolveReport, nlp: &dyn Nlp) -> Result<(), String> {
    let d = nlp.dims();
    let m = &record.multipliers;
    for (what, got, want) in [
        ("point", record.w.len(), d.n_vars),
        ("λ", m.lambda.len(), d.n_eq),
        ("μ", m.mu.len(), d.n_ineq),
        ("z_lo", m.z_lo.len(), d.n_vars),
        ("z_hi", m.z_hi.len(), d.n_vars),
    ] {
        if got != want {
            return Err(format!(
                "its {what} has {got} entries, the problem copy's NLP {want}"
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn residuals(stationarity: f64) -> KktResiduals {
        KktResiduals {
            objective: 1.3,
            stationarity,
            primal_infeasibility: 2e-7,
            ..Default::default()
        }
    }

    /// A small residual recomputed with another rounding of its order-one
    /// terms agrees; one that differs by more than rounding does not, small
    /// or large.
    #[test]
    fn residuals_agree_to_rounding_of_their_terms_only() {
        let stored = residuals(9.977276282935321e-9);
        assert!(compare(&stored, &residuals(9.977276400896518e-9)).is_ok());
        assert!(compare(&stored, &residuals(1.0e-8 + 1e-11)).is_err());
        assert!(compare(&residuals(0.5), &residuals(0.5 * (1.0 + 1e-8))).is_err());
        assert!(compare(&residuals(0.5), &residuals(0.5 * (1.0 + 1e-12))).is_ok());
    }
}
