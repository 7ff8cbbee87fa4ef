"""The NLP of docs/formulation.md §2.1–§2.4 in CasADi, for one robot model, and the
command line shared by `serial3r_line.py` and `pkm_line.py` (see
README.md). Written from docs/formulation.md, not from trajbench's code: the
point is a second transcription to compare trajbench's with."""
import argparse
import json
import sys
import time
from dataclasses import dataclass
from typing import Callable, Optional

import casadi as ca


@dataclass
class Model:
    """One bundled problem: its robot as functions of CasADi symbols, and
    the numbers of its problem file."""

    name: str  # the variable-grid problem; `uniform_name` the same on a uniform grid
    uniform_name: str
    n: int
    steps: int
    start: list
    target: list  # a Cartesian end-effector target
    efforts: Callable  # (q, q̇, q̈) -> the limited and costed efforts τ
    rates: Callable  # (q, q̇) -> actuator rates J_a q̇
    end_effector: Callable  # q -> p(q)
    det_jjt: Callable  # q -> det(J Jᵀ), for ϖ = 1/det(J Jᵀ)
    effort_max: list
    rate_max: list
    acceleration_max: list
    step_min: float
    step_max: float
    total_time_max: float
    effort_weights: list
    rate_weights: list
    time_weight: float
    singularity_weight: float
    position_scale: list  # §2.4: the box size per axis, or the reach
    velocity_scale: list  # §2.4: the terminal-velocity rows' scales
    workspace: Optional[tuple] = None  # (p_min, p_max)
    margins: Optional[tuple] = None  # (ε_1, ε_2, q -> (leg margin, det J))


def transcribe(m, uniform, multiple_shooting):
    """Variables in trajbench's order (v_k, h_k per step; a uniform grid's
    one h last; the states x_1..x_{N-1} after each step in multiple
    shooting); the rows for IPOPT as intervals, and again in trajbench's
    one-sided form (`c = 0`, `g ≤ 0`) as a function of w."""
    n = m.n
    w, lbw, ubw, g, lbg, ubg = [], [], [], [], [], []
    eq, ineq = [], []

    # IPOPT gets each row scaled as trajbench scales it (§2.4), a limit as
    # one interval row.
    def interval(value, lo, hi, scale):
        g.append(value / scale)
        lbg.append(lo / scale)
        ubg.append(hi / scale)
        ineq.extend([(value - hi) / scale, (lo - value) / scale])

    def at_least(value, lo, scale):
        g.append(value / scale)
        lbg.append(lo / scale)
        ubg.append(ca.inf)
        ineq.append((lo - value) / scale)

    def equal(value, target, scale):
        g.append((value - target) / scale)
        lbg.append(0)
        ubg.append(0)
        eq.append((value - target) / scale)

    def stage_cost(q, qd, tau):
        effort = sum(0.5 * m.effort_weights[i] * tau[i] ** 2 + 0.5 * m.rate_weights[i] * qd[i] ** 2 for i in range(n))
        return effort + m.time_weight + m.singularity_weight / m.det_jjt(q)

    h_uniform = ca.SX.sym("h")
    q, qd, cost, total_time = list(m.start), [0.0] * n, 0, 0
    for k in range(m.steps):
        v = ca.SX.sym(f"v{k}", n)
        w.append(v)
        lbw += [-a for a in m.acceleration_max]
        ubw += list(m.acceleration_max)
        if uniform:
            h = h_uniform
        else:
            h = ca.SX.sym(f"h{k}")
            w.append(h)
            lbw.append(m.step_min)
            ubw.append(m.step_max)
        total_time += h
        vv = [v[i] for i in range(n)]
        q1 = [q[i] + h * qd[i] + 0.5 * h * h * vv[i] for i in range(n)]
        qd1 = [qd[i] + h * vv[i] for i in range(n)]
        tau0, tau1 = m.efforts(q, qd, vv), m.efforts(q1, qd1, vv)
        cost += h / 2 * (stage_cost(q, qd, tau0) + stage_cost(q1, qd1, tau1))
        rates = m.rates(q1, qd1)
        for i in range(n):
            for tau in (tau0, tau1):
                interval(tau[i], -m.effort_max[i], m.effort_max[i], m.effort_max[i])
            interval(rates[i], -m.rate_max[i], m.rate_max[i], m.rate_max[i])
        if m.workspace is not None:
            lo, hi = m.workspace
            for a, p in enumerate(m.end_effector(q1)):
                interval(p, lo[a], hi[a], hi[a] - lo[a])
        if m.margins is not None:
            eps1, eps2, margins = m.margins
            leg, det = margins(q1)
            at_least(leg, eps1, eps1)
            at_least(det * det, eps2, eps2)
        if multiple_shooting and k < m.steps - 1:
            x = ca.SX.sym(f"x{k + 1}", 2 * n)
            w.append(x)
            lbw += [-ca.inf] * 2 * n
            ubw += [ca.inf] * 2 * n
            for i in range(n):
                equal(x[i] - q1[i], 0, 1.0)
            for i in range(n):
                equal(x[n + i] - qd1[i], 0, m.velocity_scale[i])
            q, qd = [x[i] for i in range(n)], [x[n + i] for i in range(n)]
        else:
            q, qd = q1, qd1
    if uniform:
        w.append(h_uniform)
        lbw.append(m.step_min)
        ubw.append(m.step_max)
    for a, p in enumerate(m.end_effector(q)):
        equal(p, m.target[a], m.position_scale[a])
    for i in range(n):
        equal(qd[i], 0, m.velocity_scale[i])
    g.append(total_time / m.total_time_max)
    lbg.append(-ca.inf)
    ubg.append(1)
    ineq.append((total_time - m.total_time_max) / m.total_time_max)
    w = ca.vertcat(*w)
    rows = ca.Function("rows", [w], [ca.vertcat(*eq), ca.vertcat(*ineq)])
    return w, lbw, ubw, cost, ca.vertcat(*g), lbg, ubg, rows


def start_point(m, record, uniform, multiple_shooting):
    t = record["trajectory"]
    x0 = []
    for k in range(m.steps):
        x0 += list(t["v"][k])
        if not uniform:
            x0.append(t["h"][k])
        if multiple_shooting and k < m.steps - 1:
            x0 += list(t["q"][k + 1]) + list(t["qd"][k + 1])
    if uniform:
        x0.append(t["h"][0])
    return x0


def main(m, doc):
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("record", help=f"a trajbench record (solve --out / --json) of {m.name} or {m.uniform_name}")
    ap.add_argument("--grid", choices=["variable", "uniform"], help="default: the record's problem's")
    ap.add_argument("--transcription", choices=["single-shooting", "multiple-shooting"], default="single-shooting")
    ap.add_argument("--tol", type=float, default=1e-10, help="IPOPT's tol (its scaled NLP error)")
    ap.add_argument("--print-level", type=int, default=0, help="IPOPT's print_level (5: its iteration table)")
    ap.add_argument(
        "--write-vector",
        metavar="FILE",
        help="write IPOPT's solution (single shooting only) with this script's objective and rows at it, "
        "as tests/data/reference/ipopt_*.json are",
    )
    args = ap.parse_args()
    record = json.load(open(args.record))
    grids = {m.name: "variable", m.uniform_name: "uniform"}
    if record["problem"] not in grids:
        sys.exit(f"{args.record} is a record of {record['problem']}, not of {m.name} or {m.uniform_name}")
    grid = args.grid or grids[record["problem"]]
    uniform, ms = grid == "uniform", args.transcription == "multiple-shooting"
    w, lbw, ubw, cost, g, lbg, ubg, rows = transcribe(m, uniform, ms)
    x0 = start_point(m, record, uniform, ms)
    mine = float(ca.Function("f", [w], [cost])(x0))
    print(f"objective at the record's point: {mine!r} (trajbench: {record['objective']!r})")
    if grids[record["problem"]] == grid and abs(mine - record["objective"]) > 1e-12 * abs(record["objective"]):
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
            "source": f"docs/ipopt/{m.name.replace('-', '_')}.py --grid {grid}, from a record of {record['problem']} "
            f"(status {record['status']}, objective {record['objective']!r}): CasADi {ca.__version__}, "
            f"IPOPT (tol {args.tol:g}) {st['return_status']} after {st['iter_count']} iterations",
            "problem": m.uniform_name if uniform else m.name,
            "w": x,
            "objective": float(ca.Function("f", [w], [cost])(x)),
            "eq": [float(v) for v in c],
            "ineq": [float(v) for v in gi],
        }
        with open(args.write_vector, "w") as out:
            json.dump(vector, out, indent=1)
            out.write("\n")
        print(f"wrote {args.write_vector}")
