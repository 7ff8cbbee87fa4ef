//! The set's larger problems: 8 to 16 variables, up to 29 rows (HS106,
//! HS110, HS116, HS118, HS119), written as the rest of the set is. HS106
//! and HS116 are badly scaled (variables from 1e-4 to 1e4; multipliers
//! of 1e3 and more).

use num_dual::DualNum;

use super::super::auto::Functions;
use super::{shape, spec, Classic};

functions!(Hs106, |x, c, g| {
    g[0] = (x[3] + x[5]) * 0.0025 - 1.0;
    g[1] = (x[4] + x[6] - x[3]) * 0.0025 - 1.0;
    g[2] = (x[7] - x[4]) * 0.01 - 1.0;
    g[3] = -(x[0] * x[5] - x[3] * 833.332_52 - x[0] * 100.0 + 83_333.333);
    g[4] = -(x[1] * x[6] - x[4] * 1250.0 - x[1] * x[3] + x[3] * 1250.0);
    g[5] = -(x[2] * x[7] - 1_250_000.0 - x[2] * x[4] + x[4] * 2500.0);
    x[0] + x[1] + x[2]
});

functions!(Hs116, |x, c, g| {
    let (a, b, cc, d, e, f) = (0.002, 1.262_626, 1.231_059, 0.034_75, 0.975, 0.009_75);
    g[0] = x[1] - x[2];
    g[1] = x[0] - x[1];
    g[2] = -(-x[6] * a + x[7] * a + 1.0);
    g[3] = -(x[10] + x[11] + x[12]) + 50.0;
    g[4] = -(x[12] - x[9] * b + x[2] * x[9] * cc);
    g[5] = -(x[4] - x[1] * d - x[1] * x[4] * e + x[1] * x[1] * f);
    g[6] = -(x[5] - x[2] * d - x[2] * x[5] * e + x[2] * x[2] * f);
    g[7] = -(x[3] - x[0] * d - x[0] * x[3] * e + x[0] * x[0] * f);
    g[8] = -(x[11] - x[8] * b + x[1] * x[8] * cc);
    g[9] = -(x[10] - x[7] * b + x[0] * x[7] * cc);
    g[10] = -(x[4] * x[6] - x[0] * x[7] - x[3] * x[6] + x[3] * x[7]);
    g[11] = -(-(x[1] * x[8] + x[4] * x[7] - x[0] * x[7] - x[5] * x[8]) * a - x[4] - x[5] + 1.0);
    g[12] = -(x[1] * x[8] - x[2] * x[9] - x[5] * x[8] - x[1] * 500.0 + x[5] * 500.0 + x[1] * x[9]);
    g[13] = -(x[1] - 0.9 - (x[1] * x[9] - x[2] * x[9]) * a);
    g[14] = x[10] + x[11] + x[12] - 250.0;
    x[10] + x[11] + x[12]
});

functions!(Hs110, |x, c, g| {
    let mut sum = x[0] * 0.0;
    let mut product = x[0] * 0.0 + 1.0;
    for &xi in x {
        sum += (xi - 2.0).ln().powi(2) + (-xi + 10.0).ln().powi(2);
        product *= xi;
    }
    sum - product.powf(0.2)
});

// HS118's two-sided rows `0 ≤ x_{3j+k} − x_{3j+k−3} + 7 ≤ u_k` (`j` =
// 1…4, `u` = 13, 14, 13) as pairs of rows, then its five demands.
functions!(Hs118, |x, c, g| {
    let mut row = 0;
    for j in 1..5 {
        for (k, upper) in [13.0, 14.0, 13.0].into_iter().enumerate() {
            let step = x[3 * j + k] - x[3 * j + k - 3] + 7.0;
            g[row] = -step;
            g[row + 1] = step - upper;
            row += 2;
        }
    }
    for (k, demand) in [60.0, 50.0, 70.0, 85.0, 100.0].into_iter().enumerate() {
        g[row + k] = -(x[3 * k] + x[3 * k + 1] + x[3 * k + 2]) + demand;
    }
    let mut f = x[0] * 0.0;
    for k in 0..5 {
        let (a, b, d) = (x[3 * k], x[3 * k + 1], x[3 * k + 2]);
        f += a * 2.3 + a * a * 1e-4 + b * 1.7 + b * b * 1e-4 + d * 2.2 + d * d * 1.5e-4;
    }
    f
});

/// HS119's pairs `(i, j)` with `a_ij = 1` (upper triangle, 1-based).
const HS119_A: [(usize, usize); 40] = [
    (1, 1),
    (1, 4),
    (1, 7),
    (1, 8),
    (1, 16),
    (2, 2),
    (2, 3),
    (2, 7),
    (2, 10),
    (3, 3),
    (3, 7),
    (3, 9),
    (3, 10),
    (3, 14),
    (4, 4),
    (4, 7),
    (4, 11),
    (4, 15),
    (5, 5),
    (5, 6),
    (5, 10),
    (5, 12),
    (5, 16),
    (6, 6),
    (6, 8),
    (6, 15),
    (7, 7),
    (7, 11),
    (7, 13),
    (8, 8),
    (8, 10),
    (8, 15),
    (9, 9),
    (9, 12),
    (9, 16),
    (10, 10),
    (10, 14),
    (11, 11),
    (11, 13),
    (12, 12),
];
/// The rest of HS119's pairs.
const HS119_A_REST: [(usize, usize); 6] =
    [(12, 14), (13, 13), (13, 14), (14, 14), (15, 15), (16, 16)];

/// HS119's equality rows `Σ_j b_ij x_j = c_i` as `(j, b_ij)` (1-based
/// columns; the slack-like unit columns 9…16 included), and `c`.
const HS119_B: [&[(usize, f64)]; 8] = [
    &[
        (1, 0.22),
        (2, 0.20),
        (3, 0.19),
        (4, 0.25),
        (5, 0.15),
        (6, 0.11),
        (7, 0.12),
        (8, 0.13),
        (9, 1.0),
    ],
    &[
        (1, -1.46),
        (3, -1.30),
        (4, 1.82),
        (5, -1.15),
        (7, 0.80),
        (10, 1.0),
    ],
    &[
        (1, 1.29),
        (2, -0.89),
        (5, -1.16),
        (6, -0.96),
        (8, -0.49),
        (11, 1.0),
    ],
    &[
        (1, -1.10),
        (2, -1.06),
        (3, 0.95),
        (4, -0.54),
        (6, -1.78),
        (7, -0.41),
        (12, 1.0),
    ],
    &[
        (4, -1.43),
        (5, 1.51),
        (6, 0.59),
        (7, -0.33),
        (8, -0.43),
        (13, 1.0),
    ],
    &[
        (2, -1.72),
        (3, -0.33),
        (5, 1.62),
        (6, 1.24),
        (7, 0.21),
        (8, -0.26),
        (14, 1.0),
    ],
    &[(1, 1.12), (4, 0.31), (7, 1.12), (9, -0.36), (15, 1.0)],
    &[
        (2, 0.45),
        (3, 0.26),
        (4, -1.10),
        (5, 0.58),
        (7, -1.03),
        (8, 0.10),
        (16, 1.0),
    ],
];
const HS119_C: [f64; 8] = [2.5, 1.1, -3.1, -3.5, 1.3, 2.1, 2.3, -1.5];

functions!(Hs119, |x, c, g| {
    for (i, row) in HS119_B.iter().enumerate() {
        let mut s = x[0] * 0.0 - HS119_C[i];
        for &(j, b) in row.iter() {
            s += x[j - 1] * b;
        }
        c[i] = s;
    }
    let mut f = x[0] * 0.0;
    for &(i, j) in HS119_A.iter().chain(HS119_A_REST.iter()) {
        let (a, b) = (x[i - 1], x[j - 1]);
        f += (a * a + a + 1.0) * (b * b + b + 1.0);
    }
    f
});

/// The larger problems.
pub(super) fn larger() -> Vec<Classic> {
    let hs118_lo = [
        8.0, 43.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0,
    ];
    let hs118_hi = [
        21.0, 57.0, 16.0, 90.0, 120.0, 60.0, 90.0, 120.0, 60.0, 90.0, 120.0, 60.0, 90.0, 120.0,
        60.0,
    ];
    let hs118_x0 = [
        20.0, 55.0, 15.0, 20.0, 60.0, 20.0, 20.0, 60.0, 20.0, 20.0, 60.0, 20.0, 20.0, 60.0, 20.0,
    ];
    vec![
        spec(
            "hs106",
            "6 inequalities and bounds, badly scaled (8 variables)",
            Hs106,
            shape(
                0,
                6,
                &[100.0, 1000.0, 1000.0, 10.0, 10.0, 10.0, 10.0, 10.0],
                &[
                    10_000.0, 10_000.0, 10_000.0, 1000.0, 1000.0, 1000.0, 1000.0, 1000.0,
                ],
                &[5000.0, 5000.0, 5000.0, 200.0, 350.0, 150.0, 225.0, 425.0],
            ),
            7_049.248_02,
            None,
        ),
        spec(
            "hs116",
            "15 inequalities and bounds, badly scaled (13 variables)",
            Hs116,
            shape(
                0,
                15,
                &[
                    0.1, 0.1, 0.1, 1e-4, 0.1, 0.1, 0.1, 0.1, 500.0, 0.1, 1.0, 1e-4, 1e-4,
                ],
                &[
                    1.0, 1.0, 1.0, 0.1, 0.9, 0.9, 1000.0, 1000.0, 1000.0, 500.0, 150.0, 150.0,
                    150.0,
                ],
                &[
                    0.5, 0.8, 0.9, 0.1, 0.14, 0.5, 489.0, 80.0, 650.0, 450.0, 150.0, 150.0, 150.0,
                ],
            ),
            // The collection lists 97.588409 at its x*; from a feasible
            // start IPOPT and this set's backends converge at 97.587511
            // (feasible to 1e-9), which the table takes.
            97.587_511,
            None,
        ),
        spec(
            "hs110",
            "bounds, logarithms (10 variables)",
            Hs110,
            shape(0, 0, &[2.001; 10], &[9.999; 10], &[9.0; 10]),
            -45.778_469_71,
            None,
        ),
        spec(
            "hs118",
            "29 linear inequalities and bounds, nearly linear objective (15 variables)",
            Hs118,
            shape(0, 29, &hs118_lo, &hs118_hi, &hs118_x0),
            664.820_450,
            None,
        ),
        spec(
            "hs119",
            "8 linear equalities and bounds, quartic (16 variables)",
            Hs119,
            shape(8, 0, &[0.0; 16], &[5.0; 16], &[10.0; 16]),
            244.899_698,
            None,
        ),
    ]
}
