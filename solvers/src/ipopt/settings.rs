//! Settings of the IPOPT backend (`[solver.ipopt]` in a problem file).
//!
//! Each field is the IPOPT option of the same name. Every field is
//! optional: a field left out is IPOPT's own default, except where the
//! comparison with the other backends needs otherwise:
//!
//! - the four termination tolerances (`tol`, `constr_viol_tol`,
//!   `dual_inf_tol`, `compl_inf_tol`) default to the problem's
//!   `[tolerances]`, which every other backend stops by and the common KKT
//!   evaluator judges by: with IPOPT's own (`tol = 1e-8`, the others
//!   between 1e-4 and 1) IPOPT would solve a different termination test
//!   than the backends it is compared with;
//! - `print_level` defaults to 0 instead of 5, because trajbench prints its
//!   own progress (`-v`) and IPOPT's would mix into its output and JSON;
//! - `bound_relax_factor` defaults to 0 instead of 1e-8: IPOPT's
//!   relaxation lets it stop on the wrong side of a bound, at an objective
//!   below the true optimum (on serial3r-line by 1.2e-8 relative), so its
//!   optimum would differ from the other backends' by more than the
//!   comparison's resolution.

use serde::{Deserialize, Serialize};

use crate::kkt::Tolerances;

/// IPOPT's `hessian_approximation`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum HessianApproximation {
    /// The exact Lagrangian Hessian where the problem provides one (every
    /// transcription does), else limited-memory BFGS. A record names what
    /// ran.
    #[default]
    Auto,
    /// The problem's exact Lagrangian Hessian (lower triangle).
    Exact,
    /// IPOPT's limited-memory quasi-Newton approximation.
    LimitedMemory,
}

impl HessianApproximation {
    fn option_value(self) -> Option<&'static str> {
        match self {
            HessianApproximation::Auto => None,
            HessianApproximation::Exact => Some("exact"),
            HessianApproximation::LimitedMemory => Some("limited-memory"),
        }
    }
}

/// IPOPT's `mu_strategy`: how the barrier parameter is updated.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MuStrategy {
    /// Fiacco–McCormick: the barrier problem is solved to a tolerance,
    /// then μ falls (IPOPT's default).
    Monotone,
    /// μ chosen at every iteration (Nocedal, Wächter and Waltz).
    Adaptive,
}

/// IPOPT's `linear_solver`. Which ones a library has depends on how it was
/// built: Debian's and Ubuntu's have MUMPS only; one a library lacks makes
/// the solve stop with `invalid option`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearSolver {
    Mumps,
    Ma27,
    Ma57,
    Ma77,
    Ma86,
    Ma97,
    Pardiso,
    Wsmp,
    Spral,
}

impl LinearSolver {
    fn option_value(self) -> &'static str {
        match self {
            LinearSolver::Mumps => "mumps",
            LinearSolver::Ma27 => "ma27",
            LinearSolver::Ma57 => "ma57",
            LinearSolver::Ma77 => "ma77",
            LinearSolver::Ma86 => "ma86",
            LinearSolver::Ma97 => "ma97",
            LinearSolver::Pardiso => "pardiso",
            LinearSolver::Wsmp => "wsmp",
            LinearSolver::Spral => "spral",
        }
    }
}

/// Settings of the IPOPT backend; see the module doc for the defaults.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IpoptSettings {
    /// Desired convergence tolerance of IPOPT's scaled overall NLP error
    /// (default: the smaller of the problem's primal and stationarity
    /// tolerances).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Absolute constraint violation at which IPOPT may stop (default: the
    /// problem's primal tolerance; the rows are already scaled).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub constr_viol_tol: Option<f64>,
    /// Absolute dual infeasibility at which IPOPT may stop (default: the
    /// problem's stationarity tolerance; unscaled, so at least as strict
    /// as the common evaluator's scaled stationarity).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dual_inf_tol: Option<f64>,
    /// Absolute complementarity at which IPOPT may stop (default: the
    /// problem's complementarity tolerance).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compl_inf_tol: Option<f64>,
    /// The "acceptable" tolerance (IPOPT's default 1e-6).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acceptable_tol: Option<f64>,
    /// Iterations at most (IPOPT's default 3000).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub max_iter: Option<u32>,
    /// Barrier update (IPOPT's default `monotone`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mu_strategy: Option<MuStrategy>,
    /// Exact Hessian or limited-memory BFGS (default `auto`).
    pub hessian_approximation: HessianApproximation,
    /// Relaxation of the bounds (default 0; IPOPT's own is 1e-8).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bound_relax_factor: Option<f64>,
    /// The sparse symmetric indefinite solver (IPOPT's default: MA27
    /// where built with it, else MUMPS).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub linear_solver: Option<LinearSolver>,
    /// IPOPT's own output to standard output, 0–12 (default 0: none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub print_level: Option<u8>,
}

/// The bound relaxation the backend uses where the settings give none.
const DEFAULT_BOUND_RELAX_FACTOR: f64 = 0.0;

/// One IPOPT option as it is handed to the library.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum OptionValue {
    Num(f64),
    Int(i32),
    Str(&'static str),
}

impl IpoptSettings {
    /// Checks every setting; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [
            ("tol", self.tol),
            ("constr_viol_tol", self.constr_viol_tol),
            ("dual_inf_tol", self.dual_inf_tol),
            ("compl_inf_tol", self.compl_inf_tol),
            ("acceptable_tol", self.acceptable_tol),
        ] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(format!("{name} must be finite and > 0, got {v}"));
                }
            }
        }
        if let Some(v) = self.bound_relax_factor {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "bound_relax_factor must be finite and ≥ 0, got {v}"
                ));
            }
        }
        if let Some(it) = self.max_iter {
            if it > i32::MAX as u32 {
                return Err(format!("max_iter must be at most {}, got {it}", i32::MAX));
            }
        }
        if let Some(p) = self.print_level {
            if p > 12 {
                return Err(format!("print_level must be between 0 and 12, got {p}"));
            }
        }
        Ok(())
    }

    /// Every option this backend sets, IPOPT's name and value, with the
    /// defaults of the module doc filled in from `tol` and `hessian` (the
    /// Hessian approximation once resolved: exact or limited memory).
    pub(crate) fn options(
        &self,
        tol: &Tolerances,
        exact_hessian: bool,
    ) -> Vec<(&'static str, OptionValue)> {
        use OptionValue::{Int, Num, Str};
        let mut o = vec![
            (
                "tol",
                Num(self.tol.unwrap_or(tol.primal.min(tol.stationarity))),
            ),
            (
                "constr_viol_tol",
                Num(self.constr_viol_tol.unwrap_or(tol.primal)),
            ),
            (
                "dual_inf_tol",
                Num(self.dual_inf_tol.unwrap_or(tol.stationarity)),
            ),
            (
                "compl_inf_tol",
                Num(self.compl_inf_tol.unwrap_or(tol.complementarity)),
            ),
            (
                "bound_relax_factor",
                Num(self
                    .bound_relax_factor
                    .unwrap_or(DEFAULT_BOUND_RELAX_FACTOR)),
            ),
            ("print_level", Int(i32::from(self.print_level.unwrap_or(0)))),
            // The banner is IPOPT's, printed whatever the print level.
            ("sb", Str("yes")),
            (
                "hessian_approximation",
                Str(if exact_hessian {
                    "exact"
                } else {
                    "limited-memory"
                }),
            ),
        ];
        if let Some(v) = self.acceptable_tol {
            o.push(("acceptable_tol", Num(v)));
        }
        if let Some(v) = self.max_iter {
            o.push(("max_iter", Int(v as i32)));
        }
        if let Some(v) = self.mu_strategy {
            o.push((
                "mu_strategy",
                Str(match v {
                    MuStrategy::Monotone => "monotone",
                    MuStrategy::Adaptive => "adaptive",
                }),
            ));
        }
        if let Some(v) = self.linear_solver {
            o.push(("linear_solver", Str(v.option_value())));
        }
        o
    }

    /// These settings with `auto` made for a problem that has (`true`) or
    /// lacks an exact Hessian; `Err` when `exact` is asked of a problem
    /// without one.
    pub fn resolved(&self, has_hessian: bool) -> Result<IpoptSettings, String> {
        let h = match (self.hessian_approximation, has_hessian) {
            (HessianApproximation::Exact, false) => {
                return Err("hessian_approximation = \"exact\" needs a Lagrangian Hessian, which this problem does not provide; use \"limited_memory\"".into())
            }
            (HessianApproximation::Auto, true) => HessianApproximation::Exact,
            (HessianApproximation::Auto, false) => HessianApproximation::LimitedMemory,
            (h, _) => h,
        };
        debug_assert!(h.option_value().is_some());
        Ok(IpoptSettings {
            hessian_approximation: h,
            ..self.clone()
        })
    }

    /// The maximum iterations IPOPT runs (its default where not set).
    pub fn iteration_limit(&self) -> u32 {
        self.max_iter.unwrap_or(3000)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_take_the_problem_tolerances_and_silence_ipopt() {
        let tol = Tolerances {
            primal: 1e-7,
            stationarity: 1e-5,
            complementarity: 1e-05,
            ..Default::default()
        };
        let o = IpoptSettings::default().options(&tol, true);
        let get = |k: &str| o.iter().find(|(n, _)| *n == k).map(|(_, v)| v.clone());
        assert_eq!(get("tol"), Some(OptionValue::Num(1e-7)));
        assert_eq!(get("constr_viol_tol"), Some(OptionValue::Num(1e-7)));
        assert_eq!(get("dual_inf_tol"), Some(OptionValue::Num(1e-5)));
        assert_eq!(get("print_level"), Some(OptionValue::Int(0)));
        assert_eq!(
            get("hessian_approximation"),
            Some(OptionValue::Str("exact"))
        );
        assert_eq!(get("max_iter"), None);
    }

    #[test]
    fn bad_settings_name_their_field() {
        for (s, field) in [
            (
                IpoptSettings {
                    tol: Some(0.0),
                    ..Default::default()
                },
                "tol",
            ),
            (
                IpoptSettings {
                    acceptable_tol: Some(f64::NAN),
                    ..Default::default()
                },
                "acceptable_tol",
            ),
            (
                IpoptSettings {
                    bound_relax_factor: Some(-1.0),
                    ..Default::default()
                },
                "bound_relax_factor",
            ),
            (
                IpoptSettings {
                    print_level: Some(13),
                    ..Default::default()
                },
                "print_level",
            ),
            (
                IpoptSettings {
                    max_iter: Some(u32::MAX),
                    ..Default::default()
                },
                "max_iter",
            ),
        ] {
            let e = s.validate().unwrap_err();
            assert!(e.starts_with(field), "{e}");
        }
    }

    #[test]
    fn auto_resolves_by_what_the_problem_offers() {
        let s = IpoptSettings::default();
        assert_eq!(
            s.resolved(true).unwrap().hessian_approximation,
            HessianApproximation::Exact
        );
        assert_eq!(
            s.resolved(false).unwrap().hessian_approximation,
            HessianApproximation::LimitedMemory
        );
        let exact = IpoptSettings {
            hessian_approximation: HessianApproximation::Exact,
            ..Default::default()
        };
        assert!(exact.resolved(false).is_err());
    }
}
