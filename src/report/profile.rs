//! Dolan–Moré performance profiles (Dolan & Moré 2002): with `t_{p,s}` the
//! cost of backend `s` on problem `p` (here the median wall time; a failure
//! costs `∞`), the ratio `r_{p,s} = t_{p,s} / min_s t_{p,s}` and the profile
//! `ρ_s(τ) = |{p : r_{p,s} ≤ τ}| / n_p`, the fraction of problems that `s`
//! solves within a factor `τ` of the best.

/// The performance ratios of a set of backends on a set of problems.
#[derive(Debug, Clone, PartialEq)]
pub struct Profile {
    /// `ratios[p][s]`; `f64::INFINITY` where `s` failed on `p` (or every
    /// backend did).
    pub ratios: Vec<Vec<f64>>,
}

impl Profile {
    /// `costs[p][s]`: `Some(t)` with `t > 0` when `s` solved `p`.
    pub fn new(costs: &[Vec<Option<f64>>]) -> Self {
        let ratios = costs
            .iter()
            .map(|row| {
                let best = row
                    .iter()
                    .flatten()
                    .copied()
                    .filter(|t| *t > 0.0 && t.is_finite())
                    .fold(f64::INFINITY, f64::min);
                row.iter()
                    .map(|c| match c {
                        Some(t) if best.is_finite() && *t > 0.0 && t.is_finite() => t / best,
                        _ => f64::INFINITY,
                    })
                    .collect()
            })
            .collect();
        Self { ratios }
    }

    pub fn n_problems(&self) -> usize {
        self.ratios.len()
    }

    /// `ρ_s(τ)`.
    pub fn fraction(&self, s: usize, tau: f64) -> f64 {
        if self.ratios.is_empty() {
            return 0.0;
        }
        let within = self.ratios.iter().filter(|r| r[s] <= tau).count();
        within as f64 / self.ratios.len() as f64
    }

    /// The finite ratios of backend `s`, sorted: where its profile steps up.
    pub fn steps(&self, s: usize) -> Vec<f64> {
        let mut v: Vec<f64> = self
            .ratios
            .iter()
            .map(|r| r[s])
            .filter(|r| r.is_finite())
            .collect();
        v.sort_by(f64::total_cmp);
        v
    }

    /// The largest finite ratio (1 when there is none).
    pub fn max_finite_ratio(&self) -> f64 {
        self.ratios
            .iter()
            .flatten()
            .copied()
            .filter(|r| r.is_finite())
            .fold(1.0, f64::max)
    }
}

#[cfg(test)]
mod tests {
    use super::Profile;

    #[test]
    fn ratios_and_fractions_of_a_small_table() {
        // Problem 0: both solve, s1 twice slower. Problem 1: only s1 solves.
        // Problem 2: nobody solves.
        let p = Profile::new(&[
            vec![Some(1.0), Some(2.0)],
            vec![None, Some(3.0)],
            vec![None, None],
        ]);
        assert_eq!(p.ratios[0], vec![1.0, 2.0]);
        assert_eq!(p.ratios[1], vec![f64::INFINITY, 1.0]);
        assert!(p.ratios[2].iter().all(|r| r.is_infinite()));
        assert_eq!(p.fraction(0, 1.0), 1.0 / 3.0);
        assert_eq!(p.fraction(0, 100.0), 1.0 / 3.0);
        assert_eq!(p.fraction(1, 1.0), 1.0 / 3.0);
        assert_eq!(p.fraction(1, 2.0), 2.0 / 3.0);
        assert_eq!(p.steps(1), vec![1.0, 2.0]);
        assert_eq!(p.max_finite_ratio(), 2.0);
    }
}
