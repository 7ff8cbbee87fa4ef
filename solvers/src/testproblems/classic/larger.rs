//! The set's larger problems: 7 to 16 variables, up to 29 rows (HS100,
//! HS104, HS106, HS108, HS110, HS111, HS113, HS114, HS116, HS118, HS119),
//! written as the rest of the set is. HS106, HS114 and HS116 are badly
//! scaled (variables from 1e-5 to 1e4; multipliers of 1e3 and more).

use num_dual::DualNum;

use super::super::auto::Functions;
use super::{shape, spec, Classic, INF};

functions!(Hs100, |x, c, g| {
    g[0] =
        -(-x[0] * x[0] * 2.0 - x[1].powi(4) * 3.0 - x[2] - x[3] * x[3] * 4.0 - x[4] * 5.0 + 127.0);
    g[1] = -(-x[0] * 7.0 - x[1] * 3.0 - x[2] * x[2] * 10.0 - x[3] + x[4] + 282.0);
    g[2] = -(-x[0] * 23.0 - x[1] * x[1] - x[5] * x[5] * 6.0 + x[6] * 8.0 + 196.0);
    g[3] = -(-x[0] * x[0] * 4.0 - x[1] * x[1] + x[0] * x[1] * 3.0 - x[2] * x[2] * 2.0 - x[5] * 5.0
        + x[6] * 11.0);
    (x[0] - 10.0).powi(2)
        + (x[1] - 12.0).powi(2) * 5.0
        + x[2].powi(4)
        + (x[3] - 11.0).powi(2) * 3.0
        + x[4].powi(6) * 10.0
        + x[5] * x[5] * 7.0
        + x[6].powi(4)
        - x[5] * x[6] * 4.0
        - x[5] * 10.0
        - x[6] * 8.0
});

// HS104's objective `f` is also bounded, `1 ≤ f ≤ 4.2` (two rows).
functions!(Hs104, |x, c, g| {
    let f = (x[0] / x[6]).powf(0.67) * 0.4 + (x[1] / x[7]).powf(0.67) * 0.4 - x[0] - x[1] + 10.0;
    g[0] = -(-x[4] * x[6] * 0.0588 - x[0] * 0.1 + 1.0);
    g[1] = -(-x[5] * x[7] * 0.0588 - x[0] * 0.1 - x[1] * 0.1 + 1.0);
    g[2] = -(-x[2] * 4.0 / x[4] - x[2].powf(-0.71) * 2.0 / x[4] - x[2].powf(-1.3) * x[6] * 0.0588
        + 1.0);
    g[3] = -(-x[3] * 4.0 / x[5] - x[3].powf(-0.71) * 2.0 / x[5] - x[3].powf(-1.3) * x[7] * 0.0588
        + 1.0);
    g[4] = -f + 1.0;
    g[5] = f - 4.2;
    f
});

functions!(Hs108, |x, c, g| {
    g[0] = x[2] * x[2] + x[3] * x[3] - 1.0;
    g[1] = x[4] * x[4] + x[5] * x[5] - 1.0;
    g[2] = (x[0] - x[4]).powi(2) + (x[1] - x[5]).powi(2) - 1.0;
    g[3] = (x[0] - x[6]).powi(2) + (x[1] - x[7]).powi(2) - 1.0;
    g[4] = (x[2] - x[4]).powi(2) + (x[3] - x[5]).powi(2) - 1.0;
    g[5] = (x[2] - x[6]).powi(2) + (x[3] - x[7]).powi(2) - 1.0;
    g[6] = -(x[2] * x[8]);
    g[7] = -(x[4] * x[7] - x[5] * x[6]);
    g[8] = x[8] * x[8] - 1.0;
    g[9] = x[0] * x[0] + (x[1] - x[8]).powi(2) - 1.0;
    g[10] = -(x[0] * x[3] - x[1] * x[2]);
    g[11] = x[4] * x[8];
    g[12] = x[6] * x[6] + (x[7] - x[8]).powi(2) - 1.0;
    -(x[0] * x[3] - x[1] * x[2] + x[2] * x[8] - x[4] * x[8] + x[4] * x[7] - x[5] * x[6]) * 0.5
});

const HS111_C: [f64; 10] = [
    -6.089, -17.164, -34.054, -5.914, -24.721, -14.986, -24.100, -10.708, -26.662, -22.179,
];

functions!(Hs111, |x, c, g| {
    let e: Vec<_> = x.iter().map(|&v| v.exp()).collect();
    c[0] = e[0] + e[1] * 2.0 + e[2] * 2.0 + e[5] + e[9] - 2.0;
    c[1] = e[3] + e[4] * 2.0 + e[5] + e[6] - 1.0;
    c[2] = e[2] + e[6] + e[7] + e[8] * 2.0 + e[9] - 1.0;
    let total = e.iter().fold(T::zero(), |a, &v| a + v).ln();
    let mut f = T::zero();
    for j in 0..10 {
        f += e[j] * (x[j] + HS111_C[j] - total);
    }
    f
});

functions!(Hs113, |x, c, g| {
    g[0] = -(-x[0] * 4.0 - x[1] * 5.0 + x[6] * 3.0 - x[7] * 9.0 + 105.0);
    g[1] = -(-x[0] * 10.0 + x[1] * 8.0 + x[6] * 17.0 - x[7] * 2.0);
    g[2] = -(x[0] * 8.0 - x[1] * 2.0 - x[8] * 5.0 + x[9] * 2.0 + 12.0);
    g[3] = -(-(x[0] - 2.0).powi(2) * 3.0 - (x[1] - 3.0).powi(2) * 4.0 - x[2] * x[2] * 2.0
        + x[3] * 7.0
        + 120.0);
    g[4] = -(-x[0] * x[0] * 5.0 - x[1] * 8.0 - (x[2] - 6.0).powi(2) + x[3] * 2.0 + 40.0);
    g[5] = -(-(x[0] - 8.0).powi(2) * 0.5 - (x[1] - 4.0).powi(2) * 2.0 - x[4] * x[4] * 3.0
        + x[5]
        + 30.0);
    g[6] =
        -(-x[0] * x[0] - (x[1] - 2.0).powi(2) * 2.0 + x[0] * x[1] * 2.0 - x[4] * 14.0 + x[5] * 6.0);
    g[7] = -(x[0] * 3.0 - x[1] * 6.0 - (x[8] - 8.0).powi(2) * 12.0 + x[9] * 7.0);
    x[0] * x[0] + x[1] * x[1] + x[0] * x[1] - x[0] * 14.0 - x[1] * 16.0
        + (x[2] - 10.0).powi(2)
        + (x[3] - 5.0).powi(2) * 4.0
        + (x[4] - 3.0).powi(2)
        + (x[5] - 1.0).powi(2) * 2.0
        + x[6] * x[6] * 5.0
        + (x[7] - 11.0).powi(2) * 7.0
        + (x[8] - 10.0).powi(2) * 2.0
        + (x[9] - 7.0).powi(2)
        + 45.0
});

functions!(Hs114, |x, c, g| {
    let (a, b) = (0.99, 0.9);
    let g1 = -x[9] * 0.222 - x[8] * b + 35.82;
    let g2 = x[6] * 3.0 - x[9] * a - 133.0;
    let g5 = x[0] * 1.12 + x[0] * x[7] * 0.131_67 - x[0] * x[7] * x[7] * 0.006_67 - x[3] * a;
    let g6 = x[7] * 1.098 - x[7] * x[7] * 0.038 + x[5] * 0.325 - x[6] * a + 57.425;
    g[0] = -g1;
    g[1] = -g2;
    g[2] = -(-g1 + x[8] * (1.0 / b - b));
    g[3] = -(-g2 + x[9] * (1.0 / a - a));
    g[4] = -g5;
    g[5] = -g6;
    g[6] = -(-g5 + x[3] * (1.0 / a - a));
    g[7] = -(-g6 + x[6] * (1.0 / a - a));
    c[0] = x[3] * 1.22 - x[0] - x[4];
    c[1] = x[2] * 98_000.0 / (x[3] * x[8] + x[2] * 1000.0) - x[5];
    c[2] = (x[1] + x[4]) / x[0] - x[7];
    x[0] * 5.04 + x[1] * 0.035 + x[2] * 10.0 + x[4] * 3.36 - x[3] * x[6] * 0.063
});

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
    let mut sum = T::zero();
    let mut product = T::one();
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
    let mut f = T::zero();
    for k in 0..5 {
        let (a, b, d) = (x[3 * k], x[3 * k + 1], x[3 * k + 2]);
        f += a * 2.3 + a * a * 1e-4 + b * 1.7 + b * b * 1e-4 + d * 2.2 + d * d * 1.5e-4;
    }
    f
});

/// HS119's matrix `a` (upper triangle): row `i` lists the `j` with
/// `a_ij = 1` (1-based).
const HS119_A: [&[usize]; 16] = [
    &[1, 4, 7, 8, 16],
    &[2, 3, 7, 10],
    &[3, 7, 9, 10, 14],
    &[4, 7, 11, 15],
    &[5, 6, 10, 12, 16],
    &[6, 8, 15],
    &[7, 11, 13],
    &[8, 10, 15],
    &[9, 12, 16],
    &[10, 14],
    &[11, 13],
    &[12, 14],
    &[13, 14],
    &[14],
    &[15],
    &[16],
];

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
        let mut s = T::from(-HS119_C[i]);
        for &(j, b) in row.iter() {
            s += x[j - 1] * b;
        }
        c[i] = s;
    }
    let mut f = T::zero();
    for (i, row) in HS119_A.iter().enumerate() {
        for &j in row.iter() {
            let (a, b) = (x[i], x[j - 1]);
            f += (a * a + a + 1.0) * (b * b + b + 1.0);
        }
    }
    f
});

/// The larger problems, HS100 to HS108 ([`larger`] joins the parts).
fn larger_first() -> Vec<Classic> {
    let mut hs108_lo = [-INF; 9];
    hs108_lo[8] = 0.0;
    vec![
        spec(
            "hs100",
            "4 inequalities, polynomial (7 variables)",
            Hs100,
            shape(
                0,
                4,
                &[-INF; 7],
                &[INF; 7],
                &[1.0, 2.0, 0.0, 4.0, 0.0, 1.0, 1.0],
            ),
            680.630_057_3,
            None,
        ),
        spec(
            "hs104",
            "6 inequalities and bounds, fractional powers (8 variables)",
            Hs104,
            shape(
                0,
                6,
                &[0.1; 8],
                &[10.0; 8],
                &[6.0, 3.0, 0.4, 0.2, 6.0, 6.0, 1.0, 0.5],
            ),
            3.951_163_439_6,
            None,
        ),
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
            "hs111",
            "3 equalities of exponentials and bounds (10 variables)",
            Hs111,
            shape(3, 0, &[-100.0; 10], &[100.0; 10], &[-2.3; 10]),
            -47.761_090_26,
            None,
        ),
        spec(
            "hs113",
            "8 inequalities, quadratic (10 variables)",
            Hs113,
            shape(
                0,
                8,
                &[-INF; 10],
                &[INF; 10],
                &[2.0, 3.0, 5.0, 5.0, 1.0, 2.0, 7.0, 3.0, 6.0, 10.0],
            ),
            24.306_209_1,
            None,
        ),
        spec(
            "hs114",
            "3 equalities, 8 inequalities and bounds, badly scaled (10 variables)",
            Hs114,
            shape(
                3,
                8,
                &[1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 85.0, 90.0, 3.0, 1.2, 145.0],
                &[
                    2000.0, 16_000.0, 120.0, 5000.0, 2000.0, 93.0, 95.0, 12.0, 4.0, 162.0,
                ],
                &[
                    1745.0, 12_000.0, 110.0, 3048.0, 1974.0, 89.2, 92.8, 8.0, 3.6, 145.0,
                ],
            ),
            -1_768.806_96,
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
            "hs108",
            "13 quadratic inequalities and a bound (9 variables)",
            Hs108,
            shape(0, 13, &hs108_lo, &[INF; 9], &[1.0; 9]),
            -0.866_025_403_8,
            None,
        ),
    ]
}

/// The larger problems, HS110 to HS119.
fn larger_second() -> Vec<Classic> {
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

/// The larger problems.
pub(super) fn larger() -> Vec<Classic> {
    [larger_first(), larger_second()]
        .into_iter()
        .flatten()
        .collect()
}
