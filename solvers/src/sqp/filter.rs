//! A filter for the SQP's line search (Fletcher & Leyffer 2002; the
//! acceptance rules of Wächter & Biegler 2006, section 2.3, without the
//! restoration phase): a trial point is accepted when it is not dominated
//! by an earlier pair (infeasibility θ, objective f) and it decreases
//! either θ or f sufficiently; where the step promises enough decrease of
//! f (the switching condition) it must give it (Armijo on f), and such
//! f-type steps do not enter the filter.

/// Margins and exponents of Wächter & Biegler's Table 1 (their defaults).
const GAMMA_THETA: f64 = 1e-5;
const GAMMA_F: f64 = 1e-5;
const DELTA: f64 = 1.0;
const S_THETA: f64 = 1.1;
const S_F: f64 = 2.3;
const ETA_F: f64 = 1e-4;

/// How a trial point was accepted, or that it was not.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Acceptance {
    Rejected,
    /// Armijo decrease of `f` (the step is in the filter's f-regime).
    Objective,
    /// Sufficient decrease of θ or f against the current point; the current
    /// point enters the filter.
    Infeasibility,
}

/// The filter: the pairs `(θ_j, f_j)` a trial point must not be dominated
/// by (stored with their margins), and the largest infeasibility allowed.
#[derive(Debug, Clone)]
pub struct Filter {
    entries: Vec<(f64, f64)>,
    theta_max: f64,
}

impl Filter {
    /// The filter of a run starting at infeasibility `theta0`.
    pub fn new(theta0: f64) -> Self {
        Self {
            entries: Vec::new(),
            theta_max: 1e4 * theta0.max(1.0),
        }
    }

    fn dominated(&self, theta: f64, f: f64) -> bool {
        theta > self.theta_max || self.entries.iter().any(|&(tj, fj)| theta >= tj && f >= fj)
    }

    /// Judges the trial `(theta, f)` at step length `alpha` from the current
    /// `(theta_k, f_k)`, `slope` being `∇fᵀd`.
    pub fn judge(
        &self,
        theta_k: f64,
        f_k: f64,
        slope: f64,
        alpha: f64,
        theta: f64,
        f: f64,
    ) -> Acceptance {
        if !(theta.is_finite() && f.is_finite()) || self.dominated(theta, f) {
            return Acceptance::Rejected;
        }
        let switching = slope < 0.0 && alpha * (-slope).powf(S_F) > DELTA * theta_k.powf(S_THETA);
        if switching {
            if f <= f_k + ETA_F * alpha * slope {
                Acceptance::Objective
            } else {
                Acceptance::Rejected
            }
        } else if theta <= (1.0 - GAMMA_THETA) * theta_k || f <= f_k - GAMMA_F * theta_k {
            Acceptance::Infeasibility
        } else {
            Acceptance::Rejected
        }
    }

    /// Adds the current point `(theta_k, f_k)` (with its margins) after an
    /// [`Acceptance::Infeasibility`] step, dropping the entries it dominates.
    pub fn add(&mut self, theta_k: f64, f_k: f64) {
        let (t, f) = ((1.0 - GAMMA_THETA) * theta_k, f_k - GAMMA_F * theta_k);
        self.entries.retain(|&(tj, fj)| !(tj >= t && fj >= f));
        self.entries.push((t, f));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_filter_rejects_dominated_points_and_accepts_progress_in_either_measure() {
        let mut flt = Filter::new(1.0);
        // From (θ, f) = (1, 10) with no promised decrease of f (slope 0):
        // less infeasible is accepted, worse in both is not.
        assert_eq!(
            flt.judge(1.0, 10.0, 0.0, 1.0, 0.5, 10.5),
            Acceptance::Infeasibility
        );
        assert_eq!(
            flt.judge(1.0, 10.0, 0.0, 1.0, 1.5, 10.5),
            Acceptance::Rejected
        );
        // Lower f at higher θ: accepted (the case the ℓ1 merit rejects).
        assert_eq!(
            flt.judge(1.0, 10.0, 0.0, 1.0, 3.0, 9.0),
            Acceptance::Infeasibility
        );
        flt.add(1.0, 10.0);
        // Now (1, 10) is in the filter: a point worse in both is dominated.
        assert_eq!(
            flt.judge(0.5, 9.0, 0.0, 1.0, 1.2, 10.2),
            Acceptance::Rejected
        );
        // A promised decrease of f (switching condition) must be delivered.
        assert_eq!(
            flt.judge(1e-4, 9.0, -1.0, 1.0, 1e-4, 8.0),
            Acceptance::Objective
        );
        assert_eq!(
            flt.judge(1e-4, 9.0, -1.0, 1.0, 1e-5, 9.0),
            Acceptance::Rejected
        );
        // Above θ_max: rejected whatever f does.
        assert_eq!(
            flt.judge(1.0, 10.0, 0.0, 1.0, 2e4, 0.0),
            Acceptance::Rejected
        );
    }
}
