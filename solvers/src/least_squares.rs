//! Least-squares multipliers: at a point, the multipliers of the
//! equalities and of a working set of inequalities that best make the
//! Lagrangian stationary over the variables not held at a bound,
//! `min ‖∇f + A_Fᵀ y‖`, then `μ` clipped at 0 and the bound multipliers
//! read off the gradient. The ALD's polish judges its trial points so,
//! and the penalty method, which has no multipliers of its own, estimates
//! its final ones so.

use crate::bounds::{bound_multipliers, free_variables};
use crate::kkt::{self, KktResiduals};
use crate::nlp::Nlp;
use crate::result::Multipliers;
use crate::symmetric::Symmetric;

/// The least-squares system of [`trial`] for one working set and set of
/// free variables, kept between calls while they stay the same.
pub struct Lsq {
    active: Vec<bool>,
    free: Vec<usize>,
    aat: Symmetric,
    /// Where each product of the assembly lands in `aat.values` (sparse).
    positions: Vec<usize>,
}

/// The KKT residuals at a trial point with least-squares multipliers of
/// the working set: `min ‖∇f + A_Fᵀ y‖` over the free variables, then
/// `μ` clipped at 0 and bound multipliers read off the gradient. `None` if
/// the point cannot be evaluated or the working set is degenerate.
#[allow(clippy::too_many_arguments)]
pub fn trial(
    nlp: &dyn Nlp,
    w: &[f64],
    active: &[bool],
    free: &[usize],
    js: &crate::nlp::JacobianStructure,
    jc: &mut [f64],
    jg: &mut [f64],
    r: &mut [f64],
    sparse: bool,
    cache: &mut Option<Lsq>,
) -> Option<(KktResiduals, Multipliers)> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let (ne, ni) = (d.n_eq, d.n_ineq);
    let mut m = Multipliers::zeros(d.n_vars, ne, ni);
    nlp.gradient(w, r).ok()?;
    nlp.jacobian_values(w, jc, jg).ok()?;
    // The working-set rows over the free variables, gathered by column.
    let mut is_free = vec![false; d.n_vars];
    for &j in free {
        is_free[j] = true;
    }
    let rows: Vec<usize> = (0..ni).filter(|&i| active[i]).collect();
    let na = ne + rows.len();
    let mut row_of = vec![usize::MAX; ni];
    for (k, &i) in rows.iter().enumerate() {
        row_of[i] = ne + k;
    }
    let mut by_col: Vec<Vec<(usize, f64)>> = vec![Vec::new(); d.n_vars];
    for ((&i, &j), &v) in js.eq.rows.iter().zip(&js.eq.cols).zip(jc.iter()) {
        if is_free[j] {
            by_col[j].push((i, v));
        }
    }
    for ((&i, &j), &v) in js.ineq.rows.iter().zip(&js.ineq.cols).zip(jg.iter()) {
        if row_of[i] != usize::MAX && is_free[j] {
            by_col[j].push((row_of[i], v));
        }
    }
    // (A Aᵀ + εI) y = −A ∇f, A Aᵀ sparse (rows that share a column); its
    // pattern, symbolic analysis and product positions are kept while the
    // working set and the free variables stay the same.
    let fresh = !cache
        .as_ref()
        .is_some_and(|c| c.active == active && c.free == free);
    if fresh {
        let pairs = by_col.iter().flat_map(|col| {
            col.iter()
                .flat_map(move |&(p, _)| col.iter().map(move |&(q, _)| (p, q)))
        });
        let aat = if sparse {
            Symmetric::sparse(na, pairs.filter(|(p, q)| p > q)).ok()?
        } else {
            Symmetric::dense(na)
        };
        let mut positions = Vec::new();
        if sparse {
            for col in &by_col {
                for &(p, _) in col {
                    for &(q, _) in col {
                        if p >= q {
                            positions.push(aat.position(p, q)?);
                        }
                    }
                }
            }
        }
        *cache = Some(Lsq {
            active: active.to_vec(),
            free: free.to_vec(),
            aat,
            positions,
        });
    }
    let Lsq { aat, positions, .. } = cache.as_mut()?;
    aat.fill_zero();
    let mut rhs = vec![0.0; na];
    let mut k = 0;
    for (j, col) in by_col.iter().enumerate() {
        for &(p, vp) in col {
            rhs[p] -= vp * r[j];
            for &(q, vq) in col {
                if p >= q {
                    if sparse {
                        aat.values[positions[k]] += vp * vq;
                        k += 1;
                    } else {
                        aat.add(p, q, vp * vq).ok()?;
                    }
                }
            }
        }
    }
    let scale = aat.max_diagonal(|_| true, 1e-300);
    aat.shift(1e-12 * scale);
    if !aat.factor() || !aat.solve(&mut rhs) {
        return None;
    }
    m.lambda.copy_from_slice(&rhs[..ne]);
    for (k, &i) in rows.iter().enumerate() {
        m.mu[i] = rhs[ne + k].max(0.0);
    }
    nlp.lagrangian_gradient(w, 1.0, &m.lambda, &m.mu, r).ok()?;
    bound_multipliers(w, r, lo, hi, &mut m);
    let k = kkt::evaluate(nlp, w, &m).ok()?;
    Some((k, m))
}

/// The least-squares multipliers at `w` on the working set of the
/// equalities and the inequalities within `tol_primal` of their limit, the
/// variables on a bound that `r` (a gradient of the Lagrangian at some
/// multipliers, or the objective's) pushes against held ([`trial`]);
/// `None` where `w` cannot be evaluated or the working set is degenerate.
/// `r` is overwritten.
pub fn at(
    nlp: &dyn Nlp,
    w: &[f64],
    r: &mut [f64],
    tol_primal: f64,
) -> Option<(KktResiduals, Multipliers)> {
    let d = nlp.dims();
    let (lo, hi) = (nlp.lower_bounds(), nlp.upper_bounds());
    let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
    nlp.constraints(w, &mut c, &mut g).ok()?;
    let active: Vec<bool> = g.iter().map(|&v| v > -tol_primal).collect();
    let free = free_variables(w, r, lo, hi);
    let js = nlp.jacobian_structure();
    let (mut jc, mut jg) = (vec![0.0; js.eq.nnz()], vec![0.0; js.ineq.nnz()]);
    let sparse = crate::symmetric::is_sparse(js.eq.nnz() + js.ineq.nnz(), d.n_vars);
    trial(
        nlp, w, &active, &free, &js, &mut jc, &mut jg, r, sparse, &mut None,
    )
}
