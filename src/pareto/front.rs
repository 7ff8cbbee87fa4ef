//! The geometry of a two-objective front, both objectives minimized: which
//! points no other dominates, which a weighted sum can reach (the lower
//! convex hull), the knee and the hypervolume.
//!
//! Every function takes the points as `(T, E)` pairs in the caller's order
//! and answers per point in that order, so that a report can mark each
//! solve.

/// The margin, relative to the front's span in each figure, by which a
/// point must be better to dominate another. Solves within a 1e-6
/// tolerance do not fix the figures much closer: at the energy-only end the
/// energy is stationary in T, so T is fixed only to about the square root
/// of the tolerance (two converged solves of that end differ by 5e-5 of
/// the span in T and agree in energy to 1e-7).
pub const DOMINANCE_MARGIN: f64 = 1e-4;

/// The tolerance, relative to the front's span in each figure, within
/// which a point counts as on the lower convex hull: the same resolution
/// as dominance (points of the manipulator's front at its `T ≤ T_max`
/// end differ in energy by 2e-6 of the span, where no weight separates
/// them).
pub const HULL_MARGIN: f64 = DOMINANCE_MARGIN;

/// Whether `a` dominates `b`, the front spanning `span` in each figure: no
/// worse in either figure, and better by more than [`DOMINANCE_MARGIN`] of
/// the span in one.
pub fn dominates(a: (f64, f64), b: (f64, f64), span: (f64, f64)) -> bool {
    let m = (DOMINANCE_MARGIN * span.0, DOMINANCE_MARGIN * span.1);
    let no_worse = a.0 <= b.0 + m.0 && a.1 <= b.1 + m.1;
    no_worse && (a.0 < b.0 - m.0 || a.1 < b.1 - m.1)
}

/// For each point, whether no other point of `points` dominates it.
/// Points with a non-finite figure (runs that did not converge) take no
/// part and are `false`.
pub fn non_dominated(points: &[(f64, f64)]) -> Vec<bool> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    let (t0, t1) = span(&finite, |p| p.0);
    let (e0, e1) = span(&finite, |p| p.1);
    let range = (t1 - t0, e1 - e0);
    points
        .iter()
        .map(|&p| {
            p.0.is_finite() && p.1.is_finite() && !finite.iter().any(|&q| dominates(q, p, range))
        })
        .collect()
}

/// The points marked in `among`.
fn marked(points: &[(f64, f64)], among: &[bool]) -> Vec<(f64, f64)> {
    points
        .iter()
        .zip(among)
        .filter(|(_, &a)| a)
        .map(|(&p, _)| p)
        .collect()
}

/// The range `(min, max)` of one figure over `points` (`(0, 0)` for none).
fn span(points: &[(f64, f64)], f: impl Fn(&(f64, f64)) -> f64) -> (f64, f64) {
    let lo = points.iter().map(&f).fold(f64::INFINITY, f64::min);
    let hi = points.iter().map(&f).fold(f64::NEG_INFINITY, f64::max);
    if lo.is_finite() {
        (lo, hi)
    } else {
        (0.0, 0.0)
    }
}

/// For each point, whether it lies on the lower convex hull of the points
/// marked in `among` (within [`HULL_MARGIN`] of the span), that is, whether
/// some non-negative weight `ι` makes it a minimizer of `ι T + E` over
/// them. A point off the hull is one no weighted sum of the two figures
/// can reach; points not in `among` are `false`.
pub fn supported(points: &[(f64, f64)], among: &[bool]) -> Vec<bool> {
    let mut idx: Vec<usize> = (0..points.len()).filter(|&i| among[i]).collect();
    idx.sort_by(|&a, &b| points[a].0.total_cmp(&points[b].0));
    let chosen: Vec<(f64, f64)> = idx.iter().map(|&i| points[i]).collect();
    let (t0, t1) = span(&chosen, |p| p.0);
    let (e0, e1) = span(&chosen, |p| p.1);
    let (st, se) = (
        (t1 - t0).max(f64::MIN_POSITIVE),
        (e1 - e0).max(f64::MIN_POSITIVE),
    );
    // The hull in figures scaled to the span, so that the margin means the
    // same in both directions.
    let scaled = |p: (f64, f64)| ((p.0 - t0) / st, (p.1 - e0) / se);
    let mut hull: Vec<(f64, f64)> = Vec::new();
    for &p in &chosen {
        let p = scaled(p);
        while hull.len() >= 2 {
            let (a, b) = (hull[hull.len() - 2], hull[hull.len() - 1]);
            let cross = (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0);
            if cross <= 0.0 {
                hull.pop();
            } else {
                break;
            }
        }
        hull.push(p);
    }
    // The hull's part a non-negative weight reaches: from its lowest-T
    // point to its lowest-E point.
    let lowest = hull
        .iter()
        .enumerate()
        .min_by(|a, b| a.1 .1.total_cmp(&b.1 .1))
        .map_or(0, |(i, _)| i);
    hull.truncate(lowest + 1);
    points
        .iter()
        .zip(among)
        .map(|(&p, &a)| a && distance_above(&hull, scaled(p)) <= HULL_MARGIN)
        .collect()
}

/// How far `p` lies above the piecewise-linear `hull` (sorted by its first
/// figure); infinite beyond its ends.
fn distance_above(hull: &[(f64, f64)], p: (f64, f64)) -> f64 {
    let margin = HULL_MARGIN;
    match hull {
        [] => f64::INFINITY,
        [only] => {
            if (p.0 - only.0).abs() <= margin {
                p.1 - only.1
            } else {
                f64::INFINITY
            }
        }
        _ => hull
            .windows(2)
            .filter(|w| p.0 >= w[0].0 - margin && p.0 <= w[1].0 + margin)
            .map(|w| {
                let dx = w[1].0 - w[0].0;
                let s = if dx > 0.0 {
                    ((p.0 - w[0].0) / dx).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                p.1 - (w[0].1 + s * (w[1].1 - w[0].1))
            })
            .fold(f64::INFINITY, f64::min),
    }
}

/// The knee of the points marked in `among`: the one farthest below the
/// chord between the front's two ends, in figures scaled to the front's
/// span (the point where trading one figure for the other stops paying
/// most). `None` for fewer than three points.
pub fn knee(points: &[(f64, f64)], among: &[bool]) -> Option<usize> {
    let chosen = marked(points, among);
    if chosen.len() < 3 {
        return None;
    }
    let (t0, t1) = span(&chosen, |p| p.0);
    let (e0, e1) = span(&chosen, |p| p.1);
    if t1 <= t0 || e1 <= e0 {
        return None;
    }
    // The chord from (0, 1) to (1, 0) in scaled figures: t + e = 1; a
    // point below it has t + e < 1.
    (0..points.len())
        .filter(|&i| among[i])
        .map(|i| {
            let (t, e) = (
                (points[i].0 - t0) / (t1 - t0),
                (points[i].1 - e0) / (e1 - e0),
            );
            (i, 1.0 - t - e)
        })
        .filter(|&(_, below)| below > 0.0)
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// The reference point of the hypervolume: the front's worst value in
/// each figure, moved out by a tenth of the front's span (the usual
/// choice, so that the ends count too).
pub fn reference_point(points: &[(f64, f64)], among: &[bool]) -> (f64, f64) {
    let chosen = marked(points, among);
    let (t0, t1) = span(&chosen, |p| p.0);
    let (e0, e1) = span(&chosen, |p| p.1);
    (t1 + 0.1 * (t1 - t0), e1 + 0.1 * (e1 - e0))
}

/// The area dominated by the points marked in `among` and bounded by
/// `reference` (both figures minimized): the union of the rectangles
/// between each point and the reference point.
pub fn hypervolume(points: &[(f64, f64)], among: &[bool], reference: (f64, f64)) -> f64 {
    let mut chosen: Vec<(f64, f64)> = points
        .iter()
        .zip(among)
        .filter(|(p, &a)| a && p.0 < reference.0 && p.1 < reference.1)
        .map(|(&p, _)| p)
        .collect();
    chosen.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut area = 0.0;
    let mut best_e = reference.1;
    for (i, p) in chosen.iter().enumerate() {
        if p.1 >= best_e {
            continue;
        }
        // The strip from this point's T to the next better point's T (or
        // the reference) is dominated down to this point's E.
        let next_t = chosen[i + 1..]
            .iter()
            .find(|q| q.1 < p.1)
            .map_or(reference.0, |q| q.0);
        area += (next_t - p.0) * (reference.1 - p.1);
        best_e = p.1;
    }
    area
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dominance_needs_a_margin_and_no_loss() {
        let span = (2.0, 2.0);
        assert!(dominates((1.0, 1.0), (2.0, 1.0), span));
        assert!(!dominates((1.0, 1.0), (1.0, 1.0), span));
        assert!(!dominates((1.0, 2.0), (2.0, 1.0), span));
        // Ahead by less than the margin, or ahead in one and behind by
        // less than the margin in the other.
        assert!(!dominates((1.0, 1.0), (1.0 + 1e-5, 1.0), span));
        assert!(dominates((1.0, 1.0 + 1e-5), (1.5, 1.0), span));
        let flags = non_dominated(&[(1.0, 3.0), (2.0, 2.0), (3.0, 1.0), (2.5, 2.5)]);
        assert_eq!(flags, [true, true, true, false]);
        let flags = non_dominated(&[(1.0, 3.0), (f64::INFINITY, f64::INFINITY), (0.5, 0.5)]);
        assert_eq!(flags, [false, false, true]);
    }

    #[test]
    fn a_point_above_the_hull_is_not_supported() {
        // (2, 2.5) lies above the chord from (1, 3) to (3, 1): only an
        // ε-constraint reaches it; (2, 1.5) lies below it and is on the hull.
        let all = [true; 3];
        assert_eq!(
            supported(&[(1.0, 3.0), (2.0, 2.5), (3.0, 1.0)], &all),
            [true, false, true]
        );
        assert_eq!(
            supported(&[(1.0, 3.0), (2.0, 1.5), (3.0, 1.0)], &all),
            [true, true, true]
        );
        // A point beyond the lowest-E one is reached by no non-negative weight.
        let flags = supported(&[(1.0, 3.0), (3.0, 1.0), (4.0, 1.0 + 1e-3)], &all);
        assert_eq!(flags, [true, true, false]);
    }

    #[test]
    fn the_knee_is_the_point_farthest_below_the_chord() {
        let pts = [(0.0, 10.0), (1.0, 2.0), (5.0, 1.0), (10.0, 0.0)];
        assert_eq!(knee(&pts, &[true; 4]), Some(1));
        // A straight front has no knee.
        let line = [(0.0, 2.0), (1.0, 1.0), (2.0, 0.0)];
        assert_eq!(knee(&line, &[true; 3]), None);
    }

    #[test]
    fn hypervolume_of_a_staircase() {
        let pts = [(1.0, 3.0), (2.0, 2.0), (3.0, 1.0)];
        // Reference (4, 4): strips 1×1 + 1×2 + 1×3.
        assert!((hypervolume(&pts, &[true; 3], (4.0, 4.0)) - 6.0).abs() < 1e-12);
        // A dominated point adds nothing.
        let more = [(1.0, 3.0), (2.0, 2.0), (3.0, 1.0), (2.5, 2.5)];
        assert!((hypervolume(&more, &[true; 4], (4.0, 4.0)) - 6.0).abs() < 1e-12);
        assert_eq!(reference_point(&pts, &[true; 3]), (3.2, 3.2));
    }
}
