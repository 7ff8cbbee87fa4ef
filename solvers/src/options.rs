//! Options common to every backend.

use std::time::{Duration, Instant};

use crate::kkt::Tolerances;

/// What every backend honours, whatever its own settings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolveOptions {
    /// Convergence tolerances of the common KKT evaluator.
    pub tolerances: Tolerances,
    /// Wall-time limit; `None` for none.
    pub max_time: Option<Duration>,
}

/// A wall-clock deadline (the default: none).
#[derive(Debug, Clone, Copy, Default)]
pub struct Deadline(Option<Instant>);

impl Deadline {
    pub fn new(max_time: Option<Duration>) -> Self {
        // A limit past what the clock can hold is no limit.
        Self(max_time.and_then(|d| Instant::now().checked_add(d)))
    }
    pub fn passed(&self) -> bool {
        self.0.is_some_and(|t| Instant::now() >= t)
    }
    /// The time left, if there is a limit.
    pub fn remaining(&self) -> Option<Duration> {
        self.0.map(|t| t.saturating_duration_since(Instant::now()))
    }
    /// Whether work expected to take `expected` (what the same work took
    /// last time) still ends before the deadline; always without a limit,
    /// and always for work not timed yet (`expected` zero: callers test
    /// [`Deadline::passed`] for that). Work that cannot be interrupted (a
    /// Hessian assembly, a dense factorization: seconds each at thousands
    /// of variables) is started only if it does, so that a solve ends near
    /// its limit rather than one such piece of work after it.
    pub fn allows(&self, expected: Duration) -> bool {
        self.remaining().is_none_or(|left| left >= expected)
    }
}

/// Checks what every backend checks before it starts: the tolerances and
/// the length of the starting point.
pub(crate) fn check_start(
    nlp: &dyn crate::nlp::Nlp,
    w0: &[f64],
    options: &SolveOptions,
) -> Result<(), String> {
    options.tolerances.validate()?;
    let n = nlp.dims().n_vars;
    if w0.len() != n {
        return Err(format!(
            "the starting point has {} entries, the problem {n} variables",
            w0.len()
        ));
    }
    Ok(())
}

/// Checks warm-start multipliers: the problem's sizes, finite values.
pub(crate) fn check_warm(
    nlp: &dyn crate::nlp::Nlp,
    warm: Option<&crate::result::Multipliers>,
) -> Result<(), String> {
    let Some(m) = warm else { return Ok(()) };
    let d = nlp.dims();
    for (what, len, want) in [
        ("λ", m.lambda.len(), d.n_eq),
        ("μ", m.mu.len(), d.n_ineq),
        ("z_lo", m.z_lo.len(), d.n_vars),
        ("z_hi", m.z_hi.len(), d.n_vars),
    ] {
        if len != want {
            return Err(format!(
                "the warm-start multipliers {what} have {len} entries, the problem needs {want}"
            ));
        }
    }
    let all = m.lambda.iter().chain(&m.mu).chain(&m.z_lo).chain(&m.z_hi);
    if all.into_iter().any(|v| !v.is_finite()) {
        return Err("the warm-start multipliers are not all finite".into());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_deadline_allows_only_work_that_ends_before_it() {
        let none = Deadline::new(None);
        assert!(!none.passed() && none.allows(Duration::from_secs(1_000_000)));
        let hour = Deadline::new(Some(Duration::from_secs(3600)));
        assert!(hour.allows(Duration::from_secs(60)));
        assert!(!hour.allows(Duration::from_secs(7200)));
        let past = Deadline::new(Some(Duration::ZERO));
        assert!(past.passed());
        assert!(!past.allows(Duration::from_nanos(1)));
    }
}
