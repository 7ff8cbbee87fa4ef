//! Classic small NLPs with known optima, from the Hock–Schittkowski
//! collection (W. Hock and K. Schittkowski, *Test Examples for Nonlinear
//! Programming Codes*, 1981): unconstrained, bounded, equality- and
//! inequality-constrained, convex and not, from the collection's own
//! starting points (HS016's, HS021's and HS119's lie outside their boxes; backends
//! project them). Each is written once, in this crate's form (`c = 0`,
//! `g ≤ 0`: the collection's `g ≥ 0` rows negated), and differentiated by
//! [`super::auto::AutoNlp`].
//!
//! Every backend is run on every problem in `tests/classic_nlps.rs`, and
//! `examples/classic.rs` writes the table of `reports/classic/`.

use num_dual::DualNum;

use super::auto::{AutoNlp, Functions};
use crate::nlp::{Nlp, NlpDims};

/// One problem of the set with what is known of its optimum.
pub struct Classic {
    pub name: &'static str,
    pub nlp: Box<dyn Nlp + Sync>,
    /// The optimal objective (every local minimizer a backend could reach
    /// from the start has it: HS008's objective is constant, HS009's
    /// minima all have f = −0.5).
    pub f_star: f64,
    /// A minimizer, where it is unique.
    pub x_star: Option<Vec<f64>>,
    /// What the problem exercises, for the report.
    pub kind: &'static str,
}

const INF: f64 = f64::INFINITY;

macro_rules! functions {
    ($name:ident, |$x:ident, $c:ident, $g:ident| $body:block) => {
        struct $name;
        impl Functions for $name {
            #[allow(unused_variables)]
            fn eval<T: DualNum<Primitive = f64> + Copy>(
                &self,
                $x: &[T],
                $c: &mut [T],
                $g: &mut [T],
            ) -> T {
                $body
            }
        }
    };
}

mod larger;

/// Arguments of [`spec`]: a problem's sizes, box and start.
struct Shape<'a> {
    n_eq: usize,
    n_ineq: usize,
    lo: &'a [f64],
    hi: &'a [f64],
    x0: &'a [f64],
}

fn spec<P: Functions + Sync + 'static>(
    name: &'static str,
    kind: &'static str,
    functions: P,
    s: Shape<'_>,
    f_star: f64,
    x_star: Option<&[f64]>,
) -> Classic {
    Classic {
        name,
        kind,
        nlp: Box::new(AutoNlp {
            functions,
            dims: NlpDims {
                n_vars: s.x0.len(),
                n_eq: s.n_eq,
                n_ineq: s.n_ineq,
            },
            lo: s.lo.to_vec(),
            hi: s.hi.to_vec(),
            x0: s.x0.to_vec(),
        }),
        f_star,
        x_star: x_star.map(<[f64]>::to_vec),
    }
}

fn rosenbrock<T: DualNum<Primitive = f64> + Copy>(x: &[T]) -> T {
    (x[1] - x[0] * x[0]).powi(2) * 100.0 + (-x[0] + 1.0).powi(2)
}

functions!(Hs001, |x, c, g| { rosenbrock(x) });
functions!(Hs003, |x, c, g| { x[1] + (x[1] - x[0]).powi(2) * 1e-5 });
functions!(Hs004, |x, c, g| { (x[0] + 1.0).powi(3) / 3.0 + x[1] });
functions!(Hs005, |x, c, g| {
    (x[0] + x[1]).sin() + (x[0] - x[1]).powi(2) - x[0] * 1.5 + x[1] * 2.5 + 1.0
});
functions!(Hs006, |x, c, g| {
    c[0] = (x[1] - x[0] * x[0]) * 10.0;
    (-x[0] + 1.0).powi(2)
});
functions!(Hs007, |x, c, g| {
    c[0] = (x[0] * x[0] + 1.0).powi(2) + x[1] * x[1] - 4.0;
    (x[0] * x[0] + 1.0).ln() - x[1]
});
functions!(Hs008, |x, c, g| {
    c[0] = x[0] * x[0] + x[1] * x[1] - 25.0;
    c[1] = x[0] * x[1] - 9.0;
    x[0] * 0.0 - 1.0
});
functions!(Hs009, |x, c, g| {
    let pi = std::f64::consts::PI;
    c[0] = x[0] * 4.0 - x[1] * 3.0;
    (x[0] * (pi / 12.0)).sin() * (x[1] * (pi / 16.0)).cos()
});
functions!(Hs010, |x, c, g| {
    g[0] = -(-(x[0] * x[0]) * 3.0 + x[0] * x[1] * 2.0 - x[1] * x[1] + 1.0);
    x[0] - x[1]
});
functions!(Hs011, |x, c, g| {
    g[0] = x[0] * x[0] - x[1];
    (x[0] - 5.0).powi(2) + x[1] * x[1] - 25.0
});
functions!(Hs012, |x, c, g| {
    g[0] = x[0] * x[0] * 4.0 + x[1] * x[1] - 25.0;
    x[0] * x[0] * 0.5 + x[1] * x[1] - x[0] * x[1] - x[0] * 7.0 - x[1] * 7.0
});
functions!(Hs014, |x, c, g| {
    c[0] = x[0] - x[1] * 2.0 + 1.0;
    g[0] = x[0] * x[0] / 4.0 + x[1] * x[1] - 1.0;
    (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
});
functions!(Hs015, |x, c, g| {
    g[0] = -(x[0] * x[1] - 1.0);
    g[1] = -(x[0] + x[1] * x[1]);
    rosenbrock(x)
});
functions!(Hs016, |x, c, g| {
    g[0] = -(x[0] + x[1] * x[1]);
    g[1] = -(x[0] * x[0] + x[1]);
    rosenbrock(x)
});
functions!(Hs018, |x, c, g| {
    g[0] = -(x[0] * x[1] - 25.0);
    g[1] = -(x[0] * x[0] + x[1] * x[1] - 25.0);
    x[0] * x[0] * 0.01 + x[1] * x[1]
});
functions!(Hs021, |x, c, g| {
    g[0] = -(x[0] * 10.0 - x[1] - 10.0);
    x[0] * x[0] * 0.01 + x[1] * x[1] - 100.0
});
functions!(Hs022, |x, c, g| {
    g[0] = x[0] + x[1] - 2.0;
    g[1] = x[0] * x[0] - x[1];
    (x[0] - 2.0).powi(2) + (x[1] - 1.0).powi(2)
});
functions!(Hs028, |x, c, g| {
    c[0] = x[0] + x[1] * 2.0 + x[2] * 3.0 - 1.0;
    (x[0] + x[1]).powi(2) + (x[1] + x[2]).powi(2)
});
functions!(Hs035, |x, c, g| {
    g[0] = x[0] + x[1] + x[2] * 2.0 - 3.0;
    -x[0] * 8.0 - x[1] * 6.0 - x[2] * 4.0
        + x[0] * x[0] * 2.0
        + x[1] * x[1] * 2.0
        + x[2] * x[2]
        + x[0] * x[1] * 2.0
        + x[0] * x[2] * 2.0
        + 9.0
});
functions!(Hs038, |x, c, g| {
    (x[1] - x[0] * x[0]).powi(2) * 100.0
        + (-x[0] + 1.0).powi(2)
        + (x[3] - x[2] * x[2]).powi(2) * 90.0
        + (-x[2] + 1.0).powi(2)
        + ((x[1] - 1.0).powi(2) + (x[3] - 1.0).powi(2)) * 10.1
        + (x[1] - 1.0) * (x[3] - 1.0) * 19.8
});
functions!(Hs039, |x, c, g| {
    c[0] = x[1] - x[0].powi(3) - x[2] * x[2];
    c[1] = x[0] * x[0] - x[1] - x[3] * x[3];
    -x[0]
});
functions!(Hs040, |x, c, g| {
    c[0] = x[0].powi(3) + x[1] * x[1] - 1.0;
    c[1] = x[0] * x[0] * x[3] - x[2];
    c[2] = x[3] * x[3] - x[1];
    -(x[0] * x[1] * x[2] * x[3])
});
functions!(Hs043, |x, c, g| {
    let sq = |v: T| v * v;
    g[0] = sq(x[0]) + sq(x[1]) + sq(x[2]) + sq(x[3]) + x[0] - x[1] + x[2] - x[3] - 8.0;
    g[1] = sq(x[0]) + sq(x[1]) * 2.0 + sq(x[2]) + sq(x[3]) * 2.0 - x[0] - x[3] - 10.0;
    g[2] = sq(x[0]) * 2.0 + sq(x[1]) + sq(x[2]) + x[0] * 2.0 - x[1] - x[3] - 5.0;
    sq(x[0]) + sq(x[1]) + sq(x[2]) * 2.0 + sq(x[3]) - x[0] * 5.0 - x[1] * 5.0 - x[2] * 21.0
        + x[3] * 7.0
});
functions!(Hs048, |x, c, g| {
    c[0] = x[0] + x[1] + x[2] + x[3] + x[4] - 5.0;
    c[1] = x[2] - (x[3] + x[4]) * 2.0 + 3.0;
    (x[0] - 1.0).powi(2) + (x[1] - x[2]).powi(2) + (x[3] - x[4]).powi(2)
});
functions!(Hs051, |x, c, g| {
    c[0] = x[0] + x[1] * 3.0 - 4.0;
    c[1] = x[2] + x[3] - x[4] * 2.0;
    c[2] = x[1] - x[4];
    (x[0] - x[1]).powi(2)
        + (x[1] + x[2] - 2.0).powi(2)
        + (x[3] - 1.0).powi(2)
        + (x[4] - 1.0).powi(2)
});
functions!(Hs065, |x, c, g| {
    g[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 48.0;
    (x[0] - x[1]).powi(2) + (x[0] + x[1] - 10.0).powi(2) / 9.0 + (x[2] - 5.0).powi(2)
});
functions!(Hs076, |x, c, g| {
    g[0] = x[0] + x[1] * 2.0 + x[2] + x[3] - 5.0;
    g[1] = x[0] * 3.0 + x[1] + x[2] * 2.0 - x[3] - 4.0;
    g[2] = -(x[1] + x[2] * 4.0 - 1.5);
    x[0] * x[0] + x[1] * x[1] * 0.5 + x[2] * x[2] + x[3] * x[3] * 0.5 - x[0] * x[2] + x[2] * x[3]
        - x[0]
        - x[1] * 3.0
        + x[2]
        - x[3]
});
functions!(Hs078, |x, c, g| {
    c[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] - 10.0;
    c[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
    c[2] = x[0].powi(3) + x[1].powi(3) + 1.0;
    x[0] * x[1] * x[2] * x[3] * x[4]
});
functions!(Hs079, |x, c, g| {
    let s2 = std::f64::consts::SQRT_2;
    c[0] = x[0] + x[1] * x[1] + x[2].powi(3) - (2.0 + 3.0 * s2);
    c[1] = x[1] - x[2] * x[2] + x[3] + (2.0 - 2.0 * s2);
    c[2] = x[0] * x[4] - 2.0;
    (x[0] - 1.0).powi(2)
        + (x[0] - x[1]).powi(2)
        + (x[1] - x[2]).powi(2)
        + (x[2] - x[3]).powi(4)
        + (x[3] - x[4]).powi(4)
});

functions!(Hs013, |x, c, g| {
    g[0] = -((-x[0] + 1.0).powi(3) - x[1]);
    (x[0] - 2.0).powi(2) + x[1] * x[1]
});
functions!(Hs017, |x, c, g| {
    g[0] = -(x[1] * x[1] - x[0]);
    g[1] = -(x[0] * x[0] - x[1]);
    rosenbrock(x)
});
functions!(Hs019, |x, c, g| {
    g[0] = -((x[0] - 5.0).powi(2) + (x[1] - 5.0).powi(2) - 100.0);
    g[1] = (x[1] - 5.0).powi(2) + (x[0] - 6.0).powi(2) - 82.81;
    (x[0] - 10.0).powi(3) + (x[1] - 20.0).powi(3)
});
functions!(Hs020, |x, c, g| {
    g[0] = -(x[0] + x[1] * x[1]);
    g[1] = -(x[0] * x[0] + x[1]);
    g[2] = -(x[0] * x[0] + x[1] * x[1] - 1.0);
    rosenbrock(x)
});
functions!(Hs023, |x, c, g| {
    g[0] = -(x[0] + x[1] - 1.0);
    g[1] = -(x[0] * x[0] + x[1] * x[1] - 1.0);
    g[2] = -(x[0] * x[0] * 9.0 + x[1] * x[1] - 9.0);
    g[3] = -(x[0] * x[0] - x[1]);
    g[4] = -(x[1] * x[1] - x[0]);
    x[0] * x[0] + x[1] * x[1]
});
functions!(Hs024, |x, c, g| {
    let s3 = 3f64.sqrt();
    g[0] = -(x[0] / s3 - x[1]);
    g[1] = -(x[0] + x[1] * s3);
    g[2] = x[0] + x[1] * s3 - 6.0;
    ((x[0] - 3.0).powi(2) - 9.0) * x[1].powi(3) / (27.0 * s3)
});
functions!(Hs026, |x, c, g| {
    c[0] = (x[1] * x[1] + 1.0) * x[0] + x[2].powi(4) - 3.0;
    (x[0] - x[1]).powi(2) + (x[1] - x[2]).powi(4)
});
functions!(Hs027, |x, c, g| {
    c[0] = x[0] + x[2] * x[2] + 1.0;
    (x[0] - 1.0).powi(2) * 0.01 + (x[1] - x[0] * x[0]).powi(2)
});
functions!(Hs029, |x, c, g| {
    g[0] = x[0] * x[0] + x[1] * x[1] * 2.0 + x[2] * x[2] * 4.0 - 48.0;
    -(x[0] * x[1] * x[2])
});
functions!(Hs030, |x, c, g| {
    g[0] = -(x[0] * x[0] + x[1] * x[1] - 1.0);
    x[0] * x[0] + x[1] * x[1] + x[2] * x[2]
});
functions!(Hs032, |x, c, g| {
    c[0] = -x[0] - x[1] - x[2] + 1.0;
    g[0] = -(x[1] * 6.0 + x[2] * 4.0 - x[0].powi(3) - 3.0);
    (x[0] + x[1] * 3.0 + x[2]).powi(2) + (x[0] - x[1]).powi(2) * 4.0
});
functions!(Hs033, |x, c, g| {
    g[0] = x[0] * x[0] + x[1] * x[1] - x[2] * x[2];
    g[1] = -(x[0] * x[0] + x[1] * x[1] + x[2] * x[2] - 4.0);
    (x[0] - 1.0) * (x[0] - 2.0) * (x[0] - 3.0) + x[2]
});
functions!(Hs034, |x, c, g| {
    g[0] = x[0].exp() - x[1];
    g[1] = x[1].exp() - x[2];
    -x[0]
});
functions!(Hs036, |x, c, g| {
    g[0] = x[0] + x[1] * 2.0 + x[2] * 2.0 - 72.0;
    -(x[0] * x[1] * x[2])
});
functions!(Hs037, |x, c, g| {
    g[0] = x[0] + x[1] * 2.0 + x[2] * 2.0 - 72.0;
    g[1] = -(x[0] + x[1] * 2.0 + x[2] * 2.0);
    -(x[0] * x[1] * x[2])
});
functions!(Hs041, |x, c, g| {
    c[0] = x[0] + x[1] * 2.0 + x[2] * 2.0 - x[3];
    -(x[0] * x[1] * x[2]) + 2.0
});
functions!(Hs042, |x, c, g| {
    c[0] = x[0] - 2.0;
    c[1] = x[2] * x[2] + x[3] * x[3] - 2.0;
    (x[0] - 1.0).powi(2) + (x[1] - 2.0).powi(2) + (x[2] - 3.0).powi(2) + (x[3] - 4.0).powi(2)
});
functions!(Hs046, |x, c, g| {
    c[0] = x[0] * x[0] * x[3] + (x[3] - x[4]).sin() - 1.0;
    c[1] = x[1] + x[2].powi(4) * x[3] * x[3] - 2.0;
    (x[0] - x[1]).powi(2) + (x[2] - 1.0).powi(2) + (x[3] - 1.0).powi(4) + (x[4] - 1.0).powi(6)
});
functions!(Hs060, |x, c, g| {
    c[0] = x[0] * (x[1] * x[1] + 1.0) + x[2].powi(4) - 4.0 - 3.0 * std::f64::consts::SQRT_2;
    (x[0] - 1.0).powi(2) + (x[0] - x[1]).powi(2) + (x[1] - x[2]).powi(4)
});
functions!(Hs077, |x, c, g| {
    let s2 = std::f64::consts::SQRT_2;
    c[0] = x[0] * x[0] * x[3] + (x[3] - x[4]).sin() - 2.0 * s2;
    c[1] = x[1] + x[2].powi(4) * x[3] * x[3] - 8.0 - s2;
    (x[0] - 1.0).powi(2)
        + (x[0] - x[1]).powi(2)
        + (x[2] - 1.0).powi(2)
        + (x[3] - 1.0).powi(4)
        + (x[4] - 1.0).powi(6)
});
functions!(Hs080, |x, c, g| {
    c[0] = x[0] * x[0] + x[1] * x[1] + x[2] * x[2] + x[3] * x[3] + x[4] * x[4] - 10.0;
    c[1] = x[1] * x[2] - x[3] * x[4] * 5.0;
    c[2] = x[0].powi(3) + x[1].powi(3) + 1.0;
    (x[0] * x[1] * x[2] * x[3] * x[4]).exp()
});

/// The problem of the set named `name` (`"hs116"`), if there is one.
pub fn named(name: &str) -> Option<Classic> {
    all().into_iter().find(|p| p.name == name)
}

/// Every problem of the set, in the collection's order.
pub fn all() -> Vec<Classic> {
    let mut set: Vec<Classic> = [first(), second(), third(), fourth(), larger::larger()]
        .into_iter()
        .flatten()
        .collect();
    set.sort_by_key(|p| p.name);
    set
}

const FREE2: [f64; 2] = [-INF, -INF];
const UP2: [f64; 2] = [INF, INF];

/// A problem's sizes, box and start.
fn shape<'a>(n_eq: usize, n_ineq: usize, lo: &'a [f64], hi: &'a [f64], x0: &'a [f64]) -> Shape<'a> {
    Shape {
        n_eq,
        n_ineq,
        lo,
        hi,
        x0,
    }
}

/// The set's first part (the list is long; [`all`] joins the parts).
fn first() -> Vec<Classic> {
    vec![
        spec(
            "hs001",
            "bounds",
            Hs001,
            shape(0, 0, &[-INF, -1.5], &UP2, &[-2.0, 1.0]),
            0.0,
            Some(&[1.0, 1.0]),
        ),
        spec(
            "hs002",
            "active bound",
            Hs001,
            shape(0, 0, &[-INF, 1.5], &UP2, &[-2.0, 1.0]),
            0.050_426_187_9,
            Some(&[1.224_370_748_7, 1.5]),
        ),
        spec(
            "hs003",
            "bounds, degenerate",
            Hs003,
            shape(0, 0, &[-INF, 0.0], &UP2, &[10.0, 1.0]),
            0.0,
            Some(&[0.0, 0.0]),
        ),
        spec(
            "hs004",
            "active bounds",
            Hs004,
            shape(0, 0, &[1.0, 0.0], &UP2, &[1.125, 0.125]),
            8.0 / 3.0,
            Some(&[1.0, 0.0]),
        ),
        spec(
            "hs005",
            "bounds, trigonometric",
            Hs005,
            shape(0, 0, &[-1.5, -3.0], &[4.0, 3.0], &[0.0, 0.0]),
            -0.5 * 3f64.sqrt() - std::f64::consts::FRAC_PI_3,
            Some(&[
                0.5 - std::f64::consts::FRAC_PI_3,
                -0.5 - std::f64::consts::FRAC_PI_3,
            ]),
        ),
        spec(
            "hs006",
            "equality",
            Hs006,
            shape(1, 0, &FREE2, &UP2, &[-1.2, 1.0]),
            0.0,
            Some(&[1.0, 1.0]),
        ),
        spec(
            "hs007",
            "equality",
            Hs007,
            shape(1, 0, &FREE2, &UP2, &[2.0, 2.0]),
            -(3f64.sqrt()),
            Some(&[0.0, 3f64.sqrt()]),
        ),
        spec(
            "hs008",
            "constant objective, two equalities",
            Hs008,
            shape(2, 0, &FREE2, &UP2, &[2.0, 1.0]),
            -1.0,
            None,
        ),
        spec(
            "hs009",
            "equality, zero Hessian at the start",
            Hs009,
            shape(1, 0, &FREE2, &UP2, &[0.0, 0.0]),
            -0.5,
            None,
        ),
        spec(
            "hs010",
            "inequality",
            Hs010,
            shape(0, 1, &FREE2, &UP2, &[-10.0, 10.0]),
            -1.0,
            Some(&[0.0, 1.0]),
        ),
        spec(
            "hs011",
            "inequality",
            Hs011,
            shape(0, 1, &FREE2, &UP2, &[4.9, 0.1]),
            -8.498_464_223_154_677,
            Some(&[1.234_772_825_053_297, 1.524_663_929_490_1]),
        ),
        spec(
            "hs012",
            "inequality",
            Hs012,
            shape(0, 1, &FREE2, &UP2, &[0.0, 0.0]),
            -30.0,
            Some(&[2.0, 3.0]),
        ),
        spec(
            "hs014",
            "equality and inequality",
            Hs014,
            shape(1, 1, &FREE2, &UP2, &[2.0, 2.0]),
            9.0 - 2.875 * 7f64.sqrt(),
            Some(&[0.5 * (7f64.sqrt() - 1.0), 0.25 * (7f64.sqrt() + 1.0)]),
        ),
    ]
}

/// The set's second part (the list is long; [`all`] joins the parts).
fn second() -> Vec<Classic> {
    vec![
        spec(
            "hs015",
            "inequalities and a bound",
            Hs015,
            shape(0, 2, &[-INF, -INF], &[0.5, INF], &[-2.0, 1.0]),
            306.5,
            Some(&[0.5, 2.0]),
        ),
        spec(
            "hs016",
            "inequalities, start outside the box",
            Hs016,
            shape(0, 2, &[-0.5, -INF], &[0.5, 1.0], &[-2.0, 1.0]),
            0.25,
            Some(&[0.5, 0.25]),
        ),
        spec(
            "hs018",
            "inequalities and bounds",
            Hs018,
            shape(0, 2, &[2.0, 0.0], &[50.0, 50.0], &[2.0, 2.0]),
            5.0,
            Some(&[250f64.sqrt(), 2.5f64.sqrt()]),
        ),
        spec(
            "hs021",
            "inequality, start outside the box",
            Hs021,
            shape(0, 1, &[2.0, -50.0], &[50.0, 50.0], &[-1.0, -1.0]),
            -99.96,
            Some(&[2.0, 0.0]),
        ),
        spec(
            "hs022",
            "inequalities",
            Hs022,
            shape(0, 2, &FREE2, &UP2, &[2.0, 2.0]),
            1.0,
            Some(&[1.0, 1.0]),
        ),
        spec(
            "hs028",
            "linear equality",
            Hs028,
            shape(1, 0, &[-INF; 3], &[INF; 3], &[-4.0, 1.0, 1.0]),
            0.0,
            Some(&[0.5, -0.5, 0.5]),
        ),
        spec(
            "hs035",
            "convex QP, bounds",
            Hs035,
            shape(0, 1, &[0.0; 3], &[INF; 3], &[0.5, 0.5, 0.5]),
            1.0 / 9.0,
            Some(&[4.0 / 3.0, 7.0 / 9.0, 4.0 / 9.0]),
        ),
        spec(
            "hs038",
            "bounds, Colville's",
            Hs038,
            shape(0, 0, &[-10.0; 4], &[10.0; 4], &[-3.0, -1.0, -3.0, -1.0]),
            0.0,
            Some(&[1.0; 4]),
        ),
        spec(
            "hs039",
            "equalities",
            Hs039,
            shape(2, 0, &[-INF; 4], &[INF; 4], &[2.0; 4]),
            -1.0,
            Some(&[1.0, 1.0, 0.0, 0.0]),
        ),
        spec(
            "hs040",
            "equalities",
            Hs040,
            shape(3, 0, &[-INF; 4], &[INF; 4], &[0.8; 4]),
            -0.25,
            Some(&[
                2f64.powf(-1.0 / 3.0),
                2f64.powf(-0.5),
                2f64.powf(-11.0 / 12.0),
                2f64.powf(-0.25),
            ]),
        ),
        spec(
            "hs043",
            "inequalities (Rosen–Suzuki)",
            Hs043,
            shape(0, 3, &[-INF; 4], &[INF; 4], &[0.0; 4]),
            -44.0,
            Some(&[0.0, 1.0, 2.0, -1.0]),
        ),
        spec(
            "hs048",
            "linear equalities",
            Hs048,
            shape(2, 0, &[-INF; 5], &[INF; 5], &[3.0, 5.0, -3.0, 2.0, -2.0]),
            0.0,
            Some(&[1.0; 5]),
        ),
        spec(
            "hs051",
            "linear equalities",
            Hs051,
            shape(3, 0, &[-INF; 5], &[INF; 5], &[2.5, 0.5, 2.0, -1.0, 0.5]),
            0.0,
            Some(&[1.0; 5]),
        ),
    ]
}

/// The set's third part (the list is long; [`all`] joins the parts).
fn third() -> Vec<Classic> {
    vec![
        spec(
            "hs065",
            "inequality and bounds",
            Hs065,
            shape(
                0,
                1,
                &[-4.5, -4.5, -5.0],
                &[4.5, 4.5, 5.0],
                &[-5.0, 5.0, 0.0],
            ),
            0.953_528_856_7,
            Some(&[3.650_461_821, 3.650_461_821, 4.620_417_051]),
        ),
        spec(
            "hs076",
            "convex QP, inequalities and bounds",
            Hs076,
            shape(0, 3, &[0.0; 4], &[INF; 4], &[0.5; 4]),
            -4.681_818_181_8,
            Some(&[3.0 / 11.0, 23.0 / 11.0, 0.0, 6.0 / 11.0]),
        ),
        spec(
            "hs078",
            "equalities",
            Hs078,
            shape(3, 0, &[-INF; 5], &[INF; 5], &[-2.0, 1.5, 2.0, -1.0, -1.0]),
            -2.919_700_0,
            None,
        ),
        spec(
            "hs079",
            "equalities",
            Hs079,
            shape(3, 0, &[-INF; 5], &[INF; 5], &[2.0; 5]),
            0.078_776_821_1,
            None,
        ),
        spec(
            "hs013",
            "inequality, no constraint qualification at the optimum",
            Hs013,
            shape(0, 1, &[0.0, 0.0], &UP2, &[-2.0, -2.0]),
            1.0,
            Some(&[1.0, 0.0]),
        ),
        spec(
            "hs017",
            "inequalities and bounds, Rosenbrock",
            Hs017,
            shape(0, 2, &[-0.5, -INF], &[0.5, 1.0], &[-2.0, 1.0]),
            1.0,
            Some(&[0.0, 0.0]),
        ),
        spec(
            "hs019",
            "inequalities and bounds, cubic",
            Hs019,
            shape(0, 2, &[13.0, 0.0], &[100.0, 100.0], &[20.1, 5.84]),
            -6_961.813_875_580,
            Some(&[14.095, 0.842_960_789]),
        ),
        spec(
            "hs020",
            "inequalities and a bound, Rosenbrock",
            Hs020,
            shape(0, 3, &[-0.5, -INF], &[0.5, INF], &[-2.0, 1.0]),
            81.5 - 25.0 * 3f64.sqrt(),
            Some(&[0.5, 0.5 * 3f64.sqrt()]),
        ),
        spec(
            "hs023",
            "five inequalities and bounds",
            Hs023,
            shape(0, 5, &[-50.0; 2], &[50.0; 2], &[3.0, 1.0]),
            2.0,
            Some(&[1.0, 1.0]),
        ),
        spec(
            "hs024",
            "linear inequalities, cubic objective",
            Hs024,
            shape(0, 3, &[0.0, 0.0], &UP2, &[1.0, 0.5]),
            -1.0,
            Some(&[3.0, 3f64.sqrt()]),
        ),
        spec(
            "hs026",
            "equality, singular Hessian at the optimum",
            Hs026,
            shape(1, 0, &[-INF; 3], &[INF; 3], &[-2.6, 2.0, 2.0]),
            0.0,
            Some(&[1.0, 1.0, 1.0]),
        ),
        spec(
            "hs027",
            "equality",
            Hs027,
            shape(1, 0, &[-INF; 3], &[INF; 3], &[2.0, 2.0, 2.0]),
            0.04,
            Some(&[-1.0, 1.0, 0.0]),
        ),
        spec(
            "hs029",
            "inequality, ellipsoid",
            Hs029,
            shape(0, 1, &[-INF; 3], &[INF; 3], &[1.0, 1.0, 1.0]),
            -16.0 * std::f64::consts::SQRT_2,
            None,
        ),
    ]
}

/// The set's fourth part (the list is long; [`all`] joins the parts).
fn fourth() -> Vec<Classic> {
    vec![
        spec(
            "hs030",
            "inequality and bounds",
            Hs030,
            shape(0, 1, &[1.0, -10.0, -10.0], &[10.0; 3], &[1.0, 1.0, 1.0]),
            1.0,
            Some(&[1.0, 0.0, 0.0]),
        ),
        spec(
            "hs032",
            "equality, inequality and bounds",
            Hs032,
            shape(1, 1, &[0.0; 3], &[INF; 3], &[0.1, 0.7, 0.2]),
            1.0,
            Some(&[0.0, 0.0, 1.0]),
        ),
        spec(
            "hs033",
            "inequalities and bounds, cubic",
            Hs033,
            shape(0, 2, &[0.0; 3], &[INF, INF, 5.0], &[0.0, 0.0, 3.0]),
            std::f64::consts::SQRT_2 - 6.0,
            None,
        ),
        spec(
            "hs034",
            "exponential inequalities and bounds",
            Hs034,
            shape(0, 2, &[0.0; 3], &[100.0, 100.0, 10.0], &[0.0, 1.05, 2.9]),
            -(10f64.ln().ln()),
            Some(&[10f64.ln().ln(), 10f64.ln(), 10.0]),
        ),
        spec(
            "hs036",
            "linear inequality and bounds",
            Hs036,
            shape(0, 1, &[0.0; 3], &[20.0, 11.0, 42.0], &[10.0; 3]),
            -3300.0,
            Some(&[20.0, 11.0, 15.0]),
        ),
        spec(
            "hs037",
            "linear inequalities and bounds",
            Hs037,
            shape(0, 2, &[0.0; 3], &[42.0; 3], &[10.0; 3]),
            -3456.0,
            Some(&[24.0, 12.0, 12.0]),
        ),
        spec(
            "hs041",
            "linear equality and bounds, start outside the box",
            Hs041,
            shape(1, 0, &[0.0; 4], &[1.0, 1.0, 1.0, 2.0], &[2.0; 4]),
            52.0 / 27.0,
            Some(&[2.0 / 3.0, 1.0 / 3.0, 1.0 / 3.0, 2.0]),
        ),
        spec(
            "hs042",
            "equalities",
            Hs042,
            shape(2, 0, &[-INF; 4], &[INF; 4], &[1.0; 4]),
            28.0 - 10.0 * std::f64::consts::SQRT_2,
            Some(&[
                2.0,
                2.0,
                0.6 * std::f64::consts::SQRT_2,
                0.8 * std::f64::consts::SQRT_2,
            ]),
        ),
        spec(
            "hs046",
            "equalities, singular Hessian at the optimum",
            Hs046,
            shape(
                2,
                0,
                &[-INF; 5],
                &[INF; 5],
                &[0.5 * std::f64::consts::SQRT_2, 1.75, 0.5, 2.0, 2.0],
            ),
            0.0,
            Some(&[1.0; 5]),
        ),
        spec(
            "hs060",
            "equality and bounds",
            Hs060,
            shape(1, 0, &[-10.0; 3], &[10.0; 3], &[2.0; 3]),
            0.032_568_200_25,
            None,
        ),
        spec(
            "hs077",
            "equalities, trigonometric",
            Hs077,
            shape(2, 0, &[-INF; 5], &[INF; 5], &[2.0; 5]),
            0.241_505_128_8,
            None,
        ),
        spec(
            "hs080",
            "equalities and bounds, exponential",
            Hs080,
            shape(
                3,
                0,
                &[-2.3, -2.3, -3.2, -3.2, -3.2],
                &[2.3, 2.3, 3.2, 3.2, 3.2],
                &[-2.0, 2.0, 2.0, -1.0, -1.0],
            ),
            0.053_949_847_8,
            None,
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::derivative_check::{check_first_derivatives, check_hessian};

    /// The dual-number derivatives against differences, at the start and
    /// at the known minimizer (or a point beside the start).
    #[test]
    fn classic_derivatives_agree_with_finite_differences() {
        for p in all() {
            let x0 = p.nlp.initial_point();
            let x1 = p
                .x_star
                .clone()
                .unwrap_or_else(|| x0.iter().map(|v| v + 0.3).collect());
            for w in [x0, x1] {
                let r = check_first_derivatives(p.nlp.as_ref(), &w, 1e-6).unwrap();
                assert!(r.max_rel_error() < 1e-5, "{}: {r:?}", p.name);
                let d = p.nlp.dims();
                let (lam, mu) = (vec![0.7; d.n_eq], vec![0.4; d.n_ineq]);
                let (e, at) = check_hessian(p.nlp.as_ref(), &w, 1.3, &lam, &mu, 1e-6).unwrap();
                assert!(e < 1e-5, "{}: {e:.2e} at {at:?}", p.name);
            }
        }
    }

    /// The stated minimizers are feasible and have the stated objective.
    #[test]
    fn the_stated_optima_are_feasible_with_their_objective() {
        for p in all() {
            let Some(x) = &p.x_star else { continue };
            let d = p.nlp.dims();
            let f = p.nlp.objective(x).unwrap();
            assert!(
                (f - p.f_star).abs() < 1e-6 * p.f_star.abs().max(1.0),
                "{}: f = {f}, stated {}",
                p.name,
                p.f_star
            );
            let (mut c, mut g) = (vec![0.0; d.n_eq], vec![0.0; d.n_ineq]);
            p.nlp.constraints(x, &mut c, &mut g).unwrap();
            assert!(c.iter().all(|v| v.abs() < 1e-6), "{}: c = {c:?}", p.name);
            assert!(g.iter().all(|&v| v < 1e-6), "{}: g = {g:?}", p.name);
            let (lo, hi) = (p.nlp.lower_bounds(), p.nlp.upper_bounds());
            assert!(
                x.iter()
                    .zip(lo.iter().zip(hi))
                    .all(|(v, (l, h))| *v >= *l && *v <= *h),
                "{}",
                p.name
            );
        }
    }
}

/// How one backend did on one problem of the set.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub status: crate::Status,
    pub objective: f64,
    /// `|f − f*| / max(1, |f*|)`.
    pub error: f64,
    pub iterations: usize,
    pub wall_time_s: f64,
    pub message: String,
}

/// The agreement with `f*` that counts as reaching the known optimum.
pub const AGREEMENT: f64 = 1e-5;

impl Outcome {
    /// Converged, at the known optimal objective.
    pub fn solved(&self) -> bool {
        self.status == crate::Status::Converged && self.error <= AGREEMENT
    }
}

/// Solves `p` with `backend` from its start, judged by the common KKT
/// evaluator at `options`' tolerances (the status is `converged` exactly
/// when all four residuals are within them).
pub fn solve(p: &Classic, backend: &crate::Backend, options: &crate::SolveOptions) -> Outcome {
    let nlp = p.nlp.as_ref();
    let t0 = std::time::Instant::now();
    let result = backend.solve(
        nlp,
        &nlp.initial_point(),
        options,
        &mut crate::observer::Silent,
    );
    let wall_time_s = t0.elapsed().as_secs_f64();
    match result {
        Err(e) => Outcome {
            status: crate::Status::EvaluationError,
            objective: f64::NAN,
            error: f64::INFINITY,
            iterations: 0,
            wall_time_s,
            message: e,
        },
        Ok(r) => {
            let judged = crate::kkt::evaluate(nlp, &r.w, &r.multipliers);
            let (status, objective) = match &judged {
                Ok(k) if k.is_converged(&options.tolerances) => {
                    (crate::Status::Converged, k.objective)
                }
                Ok(k) if r.status == crate::Status::Converged => {
                    (crate::Status::InsufficientProgress, k.objective)
                }
                Ok(k) => (r.status, k.objective),
                Err(_) => (crate::Status::EvaluationError, f64::NAN),
            };
            let error = (objective - p.f_star).abs() / p.f_star.abs().max(1.0);
            Outcome {
                status,
                objective,
                error: if error.is_nan() { f64::INFINITY } else { error },
                iterations: r.iterations.inner,
                wall_time_s,
                message: r.message,
            }
        }
    }
}
