#!/usr/bin/env python3
"""serial3r-line (problems/serial3r-line.toml) transcribed again, independently
of trajbench, in CasADi, and solved by IPOPT: a cross-check of trajbench's
model and a yardstick for how many Newton-type iterations the problem needs.

Not part of the suite or of CI (it needs `pip install casadi`). The
numbers of problems/serial3r-line.toml are written out below; FORMULATION.md
§1.1, §2.1–§2.4 give the model. The script first evaluates its own objective
at the point of a trajbench record and stops if the two differ by more than
1e-12 relative, so the IPOPT figures are of the same problem.
serial3r-line-uniform differs from it in its grid and its guess only, so
its records serve too (the check is made when the grid is the record's).

    trajbench solve problems/serial3r-line.toml --max-time 1e-9 --out start.json
    python3 docs/ipopt/serial3r_line.py start.json [--grid uniform|variable] [--transcription multiple-shooting]

`--max-time 1e-9` stops trajbench before its first iteration, so start.json
holds the problem's initial guess (the cycloid); a converged record can be
given instead.
"""
import argparse
import json
import sys
import time

import casadi as ca

# problems/serial3r-line.toml
L = [1.0, 0.8, 0.45]
MASS = [10.0, 8.0, 4.0]
INERTIA = [9.23, 7.5, 5.21]
FV = [0.7, 0.6, 0.5]
FC = [0.3, 0.5, 0.6]
EPS_C = 0.01
GRAVITY = 9.81
GEAR = [7.0, 7.0, 7.0]
TAU_MAX = [40.0, 25.0, 20.0]
RATE_MAX = 2.0
ACC_MAX = 3.0
H_MIN, H_MAX, T_MAX = 0.001, 0.1, 3.0
U = [0.000625, 0.0016, 0.0025]
Q = [0.25, 0.25, 0.25]
TIME_WEIGHT = 1.0
SINGULARITY_WEIGHT = 0.001
START = [0.0, 0.5235987755982988, 0.5235987755982988]
TARGET = [1.35, 1.3]
STEPS = 30
N = 3
REACH = sum(L)


def cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def motor_torque(q, qd, qdd):
    """Newton–Euler for the planar chain, friction, then τ/n (FORMULATION §1.1)."""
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


def stage_cost(q, qd, tau):
    effort = sum(0.5 * U[i] * tau[i] ** 2 + 0.5 * Q[i] * qd[i] ** 2 for i in range(N))
    return effort + TIME_WEIGHT + SINGULARITY_WEIGHT / det_jjt(q)


def transcribe(uniform, multiple_shooting):
    """The NLP of FORMULATION §2.1–§2.4 with its scaled rows; variables in
    trajbench's order (v_k, h_k per step; a uniform grid's one h last; the
    states x_1..x_{N-1} after each step in multiple shooting), and the rows
    again in trajbench's one-sided form, as a function of w."""
    w, lbw, ubw, g, lbg, ubg = [], [], [], [], [], []
    # The same rows in trajbench's form (FORMULATION §2.4, src/transcription/rows.rs):
    # equalities `c = 0`, each limit a one-sided row `g ≤ 0`.
    eq, ineq = [], []

    def upper_and_lower(scaled):
        ineq.extend([scaled - 1, -scaled - 1])

    h_uniform = ca.SX.sym("h")
    q, qd, cost, total_time = list(START), [0.0] * N, 0, 0
    for k in range(STEPS):
        v = ca.SX.sym(f"v{k}", N)
        w.append(v)
        lbw += [-ACC_MAX] * N
        ubw += [ACC_MAX] * N
        if uniform:
            h = h_uniform
        else:
            h = ca.SX.sym(f"h{k}")
            w.append(h)
            lbw.append(H_MIN)
            ubw.append(H_MAX)
        total_time += h
        vv = [v[i] for i in range(N)]
        q1 = [q[i] + h * qd[i] + 0.5 * h * h * vv[i] for i in range(N)]
        qd1 = [qd[i] + h * vv[i] for i in range(N)]
        tau0, tau1 = motor_torque(q, qd, vv), motor_torque(q1, qd1, vv)
        cost += h / 2 * (stage_cost(q, qd, tau0) + stage_cost(q1, qd1, tau1))
        for i in range(N):
            g += [tau0[i] / TAU_MAX[i], tau1[i] / TAU_MAX[i], qd1[i] / RATE_MAX]
            lbg += [-1, -1, -1]
            ubg += [1, 1, 1]
            for scaled in g[-3:]:
                upper_and_lower(scaled)
        if multiple_shooting and k < STEPS - 1:
            x = ca.SX.sym(f"x{k + 1}", 2 * N)
            w.append(x)
            lbw += [-ca.inf] * 2 * N
            ubw += [ca.inf] * 2 * N
            g += [x[i] - q1[i] for i in range(N)]
            g += [(x[N + i] - qd1[i]) / RATE_MAX for i in range(N)]
            eq += g[-2 * N:]
            lbg += [0] * 2 * N
            ubg += [0] * 2 * N
            q, qd = [x[i] for i in range(N)], [x[N + i] for i in range(N)]
        else:
            q, qd = q1, qd1
    if uniform:
        w.append(h_uniform)
        lbw.append(H_MIN)
        ubw.append(H_MAX)
    p = end_effector(q)
    g += [(p[0] - TARGET[0]) / REACH, (p[1] - TARGET[1]) / REACH]
    g += [qd[i] / RATE_MAX for i in range(N)]
    lbg += [0] * (N + 2)
    ubg += [0] * (N + 2)
    eq += g[-(N + 2):]
    g.append(total_time / T_MAX)
    lbg.append(-ca.inf)
    ubg.append(1)
    ineq.append(total_time / T_MAX - 1)
    w = ca.vertcat(*w)
    rows = ca.Function("rows", [w], [ca.vertcat(*eq), ca.vertcat(*ineq)])
    return w, lbw, ubw, cost, ca.vertcat(*g), lbg, ubg, rows


def start_point(record, uniform, multiple_shooting):
    t = record["trajectory"]
    x0 = []
    for k in range(STEPS):
        x0 += list(t["v"][k])
        if not uniform:
            x0.append(t["h"][k])
        if multiple_shooting and k < STEPS - 1:
            x0 += list(t["q"][k + 1]) + list(t["qd"][k + 1])
    if uniform:
        x0.append(t["h"][0])
    return x0


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("record", help="a trajbench record (solve --out / --json) of serial3r-line")
    ap.add_argument("--grid", choices=["variable", "uniform"], help="default: the record's problem's")
    ap.add_argument("--transcription", choices=["single-shooting", "multiple-shooting"], default="single-shooting")
    ap.add_argument("--tol", type=float, default=1e-10, help="IPOPT's tol (its scaled NLP error)")
    ap.add_argument("--print-level", type=int, default=0, help="IPOPT's print_level (5: its iteration table)")
    ap.add_argument(
        "--write-vector",
        metavar="FILE",
        help="write IPOPT's solution (single shooting only) with this script's objective and rows at it, "
        "as tests/data/reference/ipopt_serial3r_line*.json are",
    )
    args = ap.parse_args()
    record = json.load(open(args.record))
    grids = {"serial3r-line": "variable", "serial3r-line-uniform": "uniform"}
    if record["problem"] not in grids:
        sys.exit(f"{args.record} is a record of {record['problem']}, not of serial3r-line(-uniform)")
    grid = args.grid or grids[record["problem"]]
    uniform, ms = grid == "uniform", args.transcription == "multiple-shooting"
    w, lbw, ubw, cost, g, lbg, ubg, rows = transcribe(uniform, ms)
    x0 = start_point(record, uniform, ms)
    mine = float(ca.Function("f", [w], [cost])(x0))
    same_problem = grids[record["problem"]] == grid
    print(f"objective at the record's point: {mine!r} (trajbench: {record['objective']!r})")
    if same_problem and abs(mine - record["objective"]) > 1e-12 * abs(record["objective"]):
        sys.exit("the objectives differ: this script does not transcribe the same problem")
    # IPOPT relaxes every bound by 1e-8 (relative) unless told otherwise,
    # which lets its solution beat the exact problem's optimum by as much.
    opts = {
        "ipopt.tol": args.tol,
        "ipopt.bound_relax_factor": 0.0,
        "ipopt.print_level": args.print_level,
        "print_time": False,
    }
    solver = ca.nlpsol("ipopt", "ipopt", {"x": w, "f": cost, "g": g}, opts)
    t0 = time.perf_counter()
    r = solver(x0=x0, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
    wall = time.perf_counter() - t0
    st = solver.stats()
    print(
        f"IPOPT ({grid} grid, {args.transcription}): {st['return_status']}, "
        f"{st['iter_count']} iterations, objective {float(r['f']):.10f}, wall {wall:.2f} s "
        f"(CasADi's expression graphs, not compiled)"
    )
    if args.write_vector:
        if ms:
            sys.exit("--write-vector: single shooting only (trajbench's test evaluates that transcription)")
        x = [float(v) for v in ca.DM(r["x"]).full().ravel()]
        c, gi = (list(ca.DM(v).full().ravel()) for v in rows(x))
        vector = {
            "source": f"docs/ipopt/serial3r_line.py --grid {grid}, from a record of {record['problem']} "
            f"(status {record['status']}, objective {record['objective']!r}): CasADi {ca.__version__}, "
            f"IPOPT (tol {args.tol:g}) {st['return_status']} after {st['iter_count']} iterations",
            "problem": "serial3r-line-uniform" if uniform else "serial3r-line",
            "w": x,
            "objective": float(ca.Function("f", [w], [cost])(x)),
            "eq": [float(v) for v in c],
            "ineq": [float(v) for v in gi],
        }
        with open(args.write_vector, "w") as out:
            json.dump(vector, out, indent=1)
            out.write("\n")
        print(f"wrote {args.write_vector}")


if __name__ == "__main__":
    main()
