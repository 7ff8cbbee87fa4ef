//! The simple bounds `lo ≤ w ≤ hi` in one place: when a variable is on a
//! bound, and the bound multipliers a point's Lagrangian gradient gives
//! (docs/formulation.md §2.5). Every backend that reads multipliers off a
//! gradient (the ALD and its polish, the SQP, the penalty method) uses
//! these.

use crate::result::Multipliers;

/// Whether `w` is on the finite bound `b`, to within 1e-12 relative (a
/// variable projected onto its bound is exactly on it).
pub fn on_bound(w: f64, b: f64) -> bool {
    b.is_finite() && (w - b).abs() <= 1e-12 * b.abs().max(1.0)
}

/// Bound multipliers read off the gradient `r` of the Lagrangian: a
/// variable on a bound (to within 1e-12 relative) that `r` pushes against
/// it gets the multiplier `|r_j|` (docs/formulation.md §2.5 signs); anywhere else
/// `r_j` stays in the stationarity residual.
pub fn bound_multipliers(w: &[f64], r: &[f64], lo: &[f64], hi: &[f64], m: &mut Multipliers) {
    for j in 0..w.len() {
        m.z_lo[j] = 0.0;
        m.z_hi[j] = 0.0;
        if r[j] > 0.0 && on_bound(w[j], lo[j]) {
            m.z_lo[j] = r[j];
        } else if r[j] < 0.0 && on_bound(w[j], hi[j]) {
            m.z_hi[j] = -r[j];
        }
    }
}

/// The variables not held at a bound: all but those on a bound (to within
/// 1e-12 relative) that the Lagrangian's gradient `r` pushes against it —
/// the ones that [`bound_multipliers`] gives a multiplier.
pub fn free_variables(w: &[f64], r: &[f64], lo: &[f64], hi: &[f64]) -> Vec<usize> {
    (0..w.len())
        .filter(|&j| !(on_bound(w[j], lo[j]) && r[j] > 0.0 || on_bound(w[j], hi[j]) && r[j] < 0.0))
        .collect()
}
