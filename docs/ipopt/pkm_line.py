#!/usr/bin/env python3
"""pkm-line (problems/pkm-line.toml) transcribed again, apart from
trajbench, in CasADi, and solved by IPOPT: the parallel manipulator's
counterpart of serial3r_line.py (see its docstring and README.md).
docs/formulation.md §1.2 gives the robot; the numbers of problems/pkm-line.toml
are written out below. pkm-line-uniform differs from it in its grid only.

    trajbench solve problems/pkm-line.toml --max-time 1e-9 --out start.json
    python3 docs/ipopt/pkm_line.py start.json [--grid uniform|variable] [--transcription multiple-shooting]
"""
import casadi as ca

from transcription import Model, main

# problems/pkm-line.toml
R_PLATFORM = 0.75
R_BASE = 1.2030
LEG = 1.9725
M_P, M_S, M_L = 200.0, 100.0, 57.05
GRAVITY = 0.0


def legs(q):
    """`s_i = sqrt(L² − u_i²)` and `J_i1 = −u_i/s_i` (docs/formulation.md §1.2)."""
    u = [q[0] + R_PLATFORM - R_BASE, q[0] - R_PLATFORM + R_BASE]
    s = [ca.sqrt(LEG**2 - ui**2) for ui in u]
    return s, [-u[0] / s[0], -u[1] / s[1]]


def slider_forces(q, qd, qdd):
    """`F = M p̈ + C ṗ + G = Jᵀτ`, solved for the slider forces τ."""
    s, (j1, j2) = legs(q)
    b, c = M_S + M_L / 3, M_S + M_L / 2
    m_xx = M_P + 2 / 3 * M_L + b * (j1**2 + j2**2)
    m_xy = c * (j1 + j2)
    m_yy = M_P + 2 * M_S + 2 * M_L
    w = -(LEG**2) * qd[0] ** 2
    f_x = m_xx * qdd[0] + m_xy * qdd[1] + w * b * (j1 / s[0] ** 3 + j2 / s[1] ** 3) + GRAVITY * m_xy
    f_y = m_xy * qdd[0] + m_yy * qdd[1] + w * c * (1 / s[0] ** 3 + 1 / s[1] ** 3) + GRAVITY * m_yy
    det = j1 - j2
    return [(f_x - j2 * f_y) / det, (j1 * f_y - f_x) / det]


def slider_rates(q, qd):
    _, (j1, j2) = legs(q)
    return [j1 * qd[0] + qd[1], j2 * qd[0] + qd[1]]


def margins(q):
    """`(y − y_1)(y − y_2) = s_1 s_2` and `det J = J_11 − J_21`."""
    s, (j1, j2) = legs(q)
    return s[0] * s[1], j1 - j2


BOX = ([-0.8, -1.72], [0.8, -0.72])

MODEL = Model(
    name="pkm-line",
    uniform_name="pkm-line-uniform",
    n=2,
    steps=30,
    start=[-0.7, -1.0],
    target=[0.7, -1.6],
    efforts=slider_forces,
    rates=slider_rates,
    end_effector=lambda q: list(q),
    det_jjt=lambda q: margins(q)[1] ** 2,
    effort_max=[550.0, 700.0],
    rate_max=[0.2, 0.2],
    acceleration_max=[2.0, 2.0],
    step_min=0.005,
    step_max=0.7,
    total_time_max=10.0,
    effort_weights=[3.305785123966942e-06, 2.0408163265306123e-06],
    rate_weights=[25.0, 25.0],
    time_weight=1.0,
    singularity_weight=0.001,
    position_scale=[BOX[1][0] - BOX[0][0], BOX[1][1] - BOX[0][1]],  # the box size
    velocity_scale=[0.2, 0.2],  # the smallest rate limit
    workspace=BOX,
    margins=(0.1, 0.01, margins),
)

if __name__ == "__main__":
    main(MODEL, __doc__)
