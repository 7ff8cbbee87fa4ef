//! A small accumulator of validation issues, each with its field path.

/// What a number must satisfy besides being finite.
#[derive(Debug, Clone, Copy)]
pub(super) enum Rule {
    Finite,
    Positive,
    NonNegative,
    /// A physical size of the robot (a length, mass or inertia in SI
    /// units): > 0 (or ≥ 0 with `zero`) and at most [`MAX_PHYSICAL`].
    Physical {
        zero: bool,
    },
}

/// The largest length, mass or inertia a robot may have: far above any
/// robot, and small enough that its dynamics stay finite (masses of 1e308
/// made the rollout overflow).
pub(super) const MAX_PHYSICAL: f64 = 1e9;

impl Rule {
    fn reason(self, x: f64) -> Option<String> {
        if !x.is_finite() {
            return Some(format!("must be a finite number, got {x}"));
        }
        match self {
            Rule::Finite => None,
            Rule::Positive if x <= 0.0 => Some(format!("must be > 0, got {x}")),
            Rule::NonNegative if x < 0.0 => Some(format!("must be ≥ 0, got {x}")),
            Rule::Physical { zero: false } if x <= 0.0 => Some(format!("must be > 0, got {x}")),
            Rule::Physical { zero: true } if x < 0.0 => Some(format!("must be ≥ 0, got {x}")),
            Rule::Physical { .. } if x > MAX_PHYSICAL => Some(format!(
                "must be at most {MAX_PHYSICAL:e} (SI units: m, kg, kg m²), got {x:e}"
            )),
            _ => None,
        }
    }
}

/// Collects `(field, reason)` pairs.
#[derive(Debug, Default)]
pub(super) struct Checker {
    pub issues: Vec<(String, String)>,
}

impl Checker {
    pub fn fail(&mut self, field: impl Into<String>, reason: impl Into<String>) {
        self.issues.push((field.into(), reason.into()));
    }

    pub fn is_clean(&self) -> bool {
        self.issues.is_empty()
    }

    /// Checks one number; returns whether it passed.
    pub fn scalar(&mut self, field: &str, x: f64, rule: Rule) -> bool {
        match rule.reason(x) {
            Some(r) => {
                self.fail(field, r);
                false
            }
            None => true,
        }
    }

    /// Checks a vector's length (`n`, one per `what`) and every entry.
    pub fn vector(&mut self, field: &str, v: &[f64], n: usize, what: &str, rule: Rule) -> bool {
        if v.len() != n {
            self.fail(
                field,
                format!(
                    "has {} entr{}, expected {n} (one per {what})",
                    v.len(),
                    if v.len() == 1 { "y" } else { "ies" }
                ),
            );
            return false;
        }
        let mut ok = true;
        for (i, &x) in v.iter().enumerate() {
            ok &= self.scalar(&format!("{field}[{i}]"), x, rule);
        }
        ok
    }

    /// Checks an optional vector; `Some(v)` only if present and valid.
    pub fn opt_vector(
        &mut self,
        field: &str,
        v: &Option<Vec<f64>>,
        n: usize,
        what: &str,
        rule: Rule,
    ) -> Option<Vec<f64>> {
        let v = v.as_ref()?;
        self.vector(field, v, n, what, rule).then(|| v.clone())
    }
}
