#!/usr/bin/env python3
"""serial3r-line (problems/serial3r-line.toml) transcribed again, apart from
trajbench, in CasADi, and solved by IPOPT: a cross-check of trajbench's
model and a yardstick for how many Newton-type iterations the problem needs.

Not part of the suite or of CI (it needs `pip install casadi`). The numbers
of problems/serial3r-line.toml are written out below; docs/formulation.md §1.1
gives the robot, §2.1–§2.4 the NLP (transcription.py). The script first
evaluates its own objective at the point of a trajbench record and stops
if the two differ by more than 1e-12 relative, so the IPOPT figures are of
the same problem. serial3r-line-uniform differs from it in its grid and its
guess only, so its records serve too (the check is made when the grid is
the record's).

    trajbench solve problems/serial3r-line.toml --max-time 1e-9 --out start.json
    python3 docs/ipopt/serial3r_line.py start.json [--grid uniform|variable] [--transcription multiple-shooting]

`--max-time 1e-9` stops trajbench before its first iteration, so start.json
holds the problem's initial guess (the cycloid); a converged record can be
given instead.
"""
import casadi as ca

from transcription import Model, main

# problems/serial3r-line.toml
L = [1.0, 0.8, 0.45]
MASS = [10.0, 8.0, 4.0]
INERTIA = [9.23, 7.5, 5.21]
FV = [0.7, 0.6, 0.5]
FC = [0.3, 0.5, 0.6]
EPS_C = 0.01
GRAVITY = 9.81
GEAR = [7.0, 7.0, 7.0]  # no rotor inertia or damping (docs/formulation.md §1.1: zero unless the file sets them)
N = 3


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def motor_torque(q, qd, qdd):
    """Newton–Euler for the planar chain, friction, then τ/n (docs/formulation.md §1.1)."""
    om = al = th = 0
    o, a_o = [0, 0], [0, GRAVITY]
    m_pre, f_pre, partial, origins = 0, [0, 0], [], []
    for i in range(N):
        om, al, th = om + qd[i], al + qdd[i], th + q[i]
        e, nrm = [ca.cos(th), ca.sin(th)], [-ca.sin(th), ca.cos(th)]
        acc = [al * nrm[j] - om * om * e[j] for j in range(2)]
        a_c = [a_o[j] + acc[j] * 0.5 * L[i] for j in range(2)]
        p_c = [o[j] + e[j] * 0.5 * L[i] for j in range(2)]
        force = [a_c[0] * MASS[i], a_c[1] * MASS[i]]
        origins.append(o)
        partial.append(m_pre - cross(o, f_pre))
        m_pre += al * INERTIA[i] + cross(p_c, force)
        f_pre = [f_pre[0] + force[0], f_pre[1] + force[1]]
        a_o = [a_o[j] + acc[j] * L[i] for j in range(2)]
        o = [o[j] + e[j] * L[i] for j in range(2)]
    tau = []
    for i in range(N):
        t = m_pre - cross(origins[i], f_pre) - partial[i]
        t += qd[i] * FV[i] + ca.tanh(qd[i] / EPS_C) * FC[i]
        tau.append(t / GEAR[i])
    return tau


def end_effector(q):
    th, x, y = 0, 0, 0
    for i in range(N):
        th += q[i]
        x, y = x + L[i] * ca.cos(th), y + L[i] * ca.sin(th)
    return [x, y]


def det_jjt(q):
    p, o, th = end_effector(q), [0, 0], 0
    sxx = syy = sxy = 0
    for i in range(N):
        jx, jy = -(p[1] - o[1]), p[0] - o[0]
        sxx, syy, sxy = sxx + jx * jx, syy + jy * jy, sxy + jx * jy
        th += q[i]
        o = [o[0] + ca.cos(th) * L[i], o[1] + ca.sin(th) * L[i]]
    return sxx * syy - sxy * sxy


MODEL = Model(
    name="serial3r-line",
    uniform_name="serial3r-line-uniform",
    n=N,
    steps=30,
    start=[0.0, 0.5235987755982988, 0.5235987755982988],
    target=[1.35, 1.3],
    efforts=motor_torque,
    rates=lambda q, qd: list(qd),
    end_effector=end_effector,
    det_jjt=det_jjt,
    effort_max=[40.0, 25.0, 20.0],
    rate_max=[2.0, 2.0, 2.0],
    acceleration_max=[3.0, 3.0, 3.0],
    step_min=0.001,
    step_max=0.1,
    total_time_max=3.0,
    effort_weights=[0.000625, 0.0016, 0.0025],
    rate_weights=[0.25, 0.25, 0.25],
    time_weight=1.0,
    singularity_weight=0.001,
    position_scale=[sum(L), sum(L)],  # no workspace box: the reach
    velocity_scale=[2.0, 2.0, 2.0],  # the rate limits
)

if __name__ == "__main__":
    main(MODEL, __doc__)
