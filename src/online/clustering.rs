//! Subtractive clustering (Chiu 1994; thesis section 6.4.2, docs/formulation.md §5).
//!
//! On points `z_i` in the unit hypercube: potentials
//! `P_i = Σ_j exp(−α‖z_i − z_j‖²)`, `α = 4/r_a²`. The highest potential
//! `P_1*` makes the first centre; after each centre `z*` of potential `P*`
//! the potentials are revised, `P_i ← P_i − P* exp(−β‖z_i − z*‖²)`,
//! `β = 4/r_b²`, `r_b = η r_a`. The next candidate (highest potential `P`) is
//! accepted above `ε̄ P_1*`, ends the search below `ε P_1*`, and in between
//! is accepted when `d_min/r_a + P/P_1* ≥ 1` (`d_min` its distance to the
//! nearest centre); a rejected candidate's potential is set to 0 and the
//! next highest is tried.

use serde::{Deserialize, Serialize};

/// The four settings of subtractive clustering.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ClusteringSettings {
    /// Neighbourhood radius `r_a` (in the unit hypercube).
    pub radius: f64,
    /// Squash factor `η`: `r_b = η r_a`.
    pub squash: f64,
    /// Accept ratio `ε̄`.
    pub accept: f64,
    /// Reject ratio `ε`.
    pub reject: f64,
}

impl Default for ClusteringSettings {
    /// Chiu's usual values (0.5, 1.25, 0.5, 0.15); the thesis's run used
    /// (0.9, 0.5, 1.0, 0.8), see [`ClusteringSettings::thesis`].
    fn default() -> Self {
        Self {
            radius: 0.5,
            squash: 1.25,
            accept: 0.5,
            reject: 0.15,
        }
    }
}

impl ClusteringSettings {
    /// The thesis's values (docs/formulation.md §5).
    pub fn thesis() -> Self {
        Self {
            radius: 0.9,
            squash: 0.5,
            accept: 1.0,
            reject: 0.8,
        }
    }

    /// Checks the settings; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        for (name, v) in [("radius", self.radius), ("squash", self.squash)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(format!("{name} must be finite and > 0, got {v}"));
            }
        }
        if !(0.0 <= self.reject && self.reject <= self.accept && self.accept <= 1.0) {
            return Err(format!(
                "need 0 ≤ reject ≤ accept ≤ 1, got reject = {}, accept = {}",
                self.reject, self.accept
            ));
        }
        Ok(())
    }
}

fn dist2(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// The indices of the points chosen as centres, in the order found.
pub fn subtractive(points: &[Vec<f64>], s: &ClusteringSettings) -> Result<Vec<usize>, String> {
    s.validate()?;
    if points.is_empty() {
        return Err("no points to cluster".into());
    }
    let alpha = 4.0 / (s.radius * s.radius);
    let rb = s.squash * s.radius;
    let beta = 4.0 / (rb * rb);
    let mut p: Vec<f64> = points
        .iter()
        .map(|zi| points.iter().map(|zj| (-alpha * dist2(zi, zj)).exp()).sum())
        .collect();
    let argmax = |p: &[f64]| {
        p.iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .map(|(i, v)| (i, *v))
            .expect("non-empty")
    };
    let (first, p1) = argmax(&p);
    let mut centres = vec![first];
    let revise = |p: &mut [f64], c: usize, pc: f64| {
        for (i, zi) in points.iter().enumerate() {
            p[i] -= pc * (-beta * dist2(zi, &points[c])).exp();
        }
    };
    revise(&mut p, first, p1);
    while centres.len() < points.len() {
        let (k, pk) = argmax(&p);
        if pk > s.accept * p1 {
            centres.push(k);
            revise(&mut p, k, pk);
            continue;
        }
        if pk < s.reject * p1 || pk <= 0.0 {
            break;
        }
        let d_min = centres
            .iter()
            .map(|&c| dist2(&points[k], &points[c]).sqrt())
            .fold(f64::INFINITY, f64::min);
        if d_min / s.radius + pk / p1 >= 1.0 {
            centres.push(k);
            revise(&mut p, k, pk);
        } else {
            p[k] = 0.0;
        }
    }
    Ok(centres)
}

/// Per-column minima and maxima, and the points mapped to the unit
/// hypercube (a constant column maps to 0).
pub fn normalize(points: &[Vec<f64>]) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
    let d = points.first().map_or(0, Vec::len);
    let mut lo = vec![f64::INFINITY; d];
    let mut hi = vec![f64::NEG_INFINITY; d];
    for z in points {
        for l in 0..d {
            lo[l] = lo[l].min(z[l]);
            hi[l] = hi[l].max(z[l]);
        }
    }
    let scaled = points
        .iter()
        .map(|z| {
            (0..d)
                .map(|l| {
                    let span = hi[l] - lo[l];
                    if span > 0.0 {
                        (z[l] - lo[l]) / span
                    } else {
                        0.0
                    }
                })
                .collect()
        })
        .collect();
    (scaled, lo, hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::online::rng::SplitMix64;

    /// Blobs of `count` points around `centres`, spread `sigma` (Box–Muller).
    fn blobs(centres: &[[f64; 2]], count: usize, sigma: f64, seed: u64) -> Vec<Vec<f64>> {
        let mut r = SplitMix64::new(seed);
        let mut out = Vec::new();
        for c in centres {
            for _ in 0..count {
                let (u1, u2) = (r.uniform().max(1e-300), r.uniform());
                let rad = (-2.0 * u1.ln()).sqrt() * sigma;
                let th = 2.0 * std::f64::consts::PI * u2;
                out.push(vec![c[0] + rad * th.cos(), c[1] + rad * th.sin()]);
            }
        }
        out
    }

    #[test]
    fn recovers_the_centres_of_well_separated_blobs() {
        let truth = [[0.15, 0.2], [0.8, 0.25], [0.5, 0.85]];
        let pts = blobs(&truth, 60, 0.03, 11);
        let found = subtractive(&pts, &ClusteringSettings::default()).unwrap();
        assert_eq!(found.len(), 3, "{found:?}");
        for t in &truth {
            let nearest = found
                .iter()
                .map(|&i| dist2(&pts[i], t).sqrt())
                .fold(f64::INFINITY, f64::min);
            assert!(nearest < 0.05, "centre {t:?}: nearest found {nearest}");
        }
    }

    #[test]
    fn a_smaller_radius_finds_more_rules_and_bad_settings_are_refused() {
        let pts = blobs(&[[0.3, 0.3], [0.7, 0.7]], 40, 0.08, 5);
        let wide = subtractive(&pts, &ClusteringSettings::default())
            .unwrap()
            .len();
        let narrow = subtractive(
            &pts,
            &ClusteringSettings {
                radius: 0.15,
                ..Default::default()
            },
        )
        .unwrap()
        .len();
        assert_eq!(wide, 2);
        assert!(narrow > wide, "{narrow} ≤ {wide}");
        assert!(subtractive(
            &pts,
            &ClusteringSettings {
                radius: 0.0,
                ..Default::default()
            }
        )
        .is_err());
        assert!(subtractive(
            &pts,
            &ClusteringSettings {
                reject: 0.9,
                ..Default::default()
            }
        )
        .is_err());
        assert!(subtractive(&[], &ClusteringSettings::default()).is_err());
    }

    #[test]
    fn normalization_maps_to_the_unit_box() {
        let (z, lo, hi) = normalize(&[vec![1.0, 5.0], vec![3.0, 5.0], vec![2.0, 5.0]]);
        assert_eq!(lo, vec![1.0, 5.0]);
        assert_eq!(hi, vec![3.0, 5.0]);
        assert_eq!(z, vec![vec![0.0, 0.0], vec![1.0, 0.0], vec![0.5, 0.0]]);
    }
}
