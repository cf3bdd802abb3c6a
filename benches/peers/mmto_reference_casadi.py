#!/usr/bin/env python3
"""Peer benchmark: the reference MMTO (README section 3) in CasADi SX + Ipopt.

Written from the specification (not from the reference's own code). Builds the
aware / agnostic NLP for scenarios A and B, checks the cold-guess values,
solves 20x cold and 20x warm (primal-dual, the perturbed states of
reference-solution.json) at tol 1e-8 and writes mmto_reference_casadi.json.

    python3 benches/peers/mmto_reference_casadi.py [--out DIR] [--repeats N]
"""
import argparse
import json
import os
import statistics
import time

import casadi as ca

HERE = os.path.dirname(os.path.abspath(__file__))
REF = os.path.join(HERE, "..", "..", "..", "shared", "reference", "mmto-reference",
                   "reference-solution.json")

N, FC, SOFT_END = 12, 4, 8
M, G, MU, MD, RW = 4.2, 9.81, 0.5, 2.0, 0.8
A_, B_, C_ = 0.55, 0.40, 0.42
INERTIA = [M * (B_**2 + C_**2) / 12, M * (A_**2 + C_**2) / 12, M * (A_**2 + B_**2) / 12]
WF, WV, WK, WA = 1e-3, 1.0, 1e-7, 1e-3
RPT = [[0.275, 0, 0], [-0.275, 0, 0]]
NU = [[-1, 0, 0], [1, 0, 0]]
WC = [[0.5, 0, 0.36], [-0.5, 0, 0.36]]
XE0 = [[0.42, 0.60, 0.55], [-0.42, 0.60, 0.55]]
S0 = {
    "A": [0, 0.709658, 0.611258, -0.1, 0, 0, 0, -0.879344, -0.076453, 0, 0, 0.5],
    "B": [0, 0.945556, 0.641212, -0.1, 0, 0, 0, -1.632767, -0.273670, 0, 0, 0.5],
}


def rot(th):
    psi, theta, phi = th[0], th[1], th[2]
    cz, sz, cy, sy, cx, sx = ca.cos(psi), ca.sin(psi), ca.cos(theta), ca.sin(theta), ca.cos(phi), ca.sin(phi)
    return ca.vertcat(
        ca.horzcat(cz * cy, cz * sy * sx - sz * cx, cz * sy * cx + sz * sx),
        ca.horzcat(sz * cy, sz * sy * sx + cz * cx, sz * sy * cx - cz * sx),
        ca.horzcat(-sy, cy * sx, cy * cx))


def f_rb(s, f, tau):
    th, w = s[3:6], s[9:12]
    a = w[1] * ca.sin(th[2]) + w[2] * ca.cos(th[2])
    euler = ca.vertcat(a / ca.cos(th[1]), w[1] * ca.cos(th[2]) - w[2] * ca.sin(th[2]),
                       w[0] + a * ca.tan(th[1]))
    iw = ca.vertcat(INERTIA[0] * w[0], INERTIA[1] * w[1], INERTIA[2] * w[2])
    wd = (tau - ca.cross(w, iw)) / ca.DM(INERTIA)
    return ca.vertcat(s[6:9], euler, ca.DM([0, 0, -G]) + f / M, wd)


def build(variant):
    aware = variant == "aware"
    first_f = FC + 1 if aware else FC
    xs, lbx, ubx, names = [], [], [], []

    def var(name, n, lo=-ca.inf, hi=ca.inf):
        v = ca.SX.sym(name, n)
        xs.append(v)
        lbx.extend([lo] * n)
        ubx.extend([hi] * n)
        names.extend(f"{name}[{i}]" for i in range(n))
        return v

    s0 = ca.SX.sym("s0", 12)
    dT = [var(f"dT_{n}", 1, *((0.05, 0.4) if n < FC else (0.01, 0.1))) for n in range(N)]
    s = [s0] + [var(f"s_{n}", 12) for n in range(1, N)]
    pose = var(f"pose_{N}", 6)
    s.append(ca.vertcat(pose, ca.DM.zeros(6)))
    xe = [[ca.DM(XE0[k])] for k in range(2)]
    ve = [[ca.DM.zeros(3)] for k in range(2)]
    for n in range(1, N + 1):
        for k in range(2):
            xe[k].append(var(f"xe{k}_{n}", 3))
            ve[k].append(var(f"ve{k}_{n}", 3))
    F = [[ca.DM.zeros(3)] * (N + 1) for _ in range(2)]
    Fd = [[ca.DM(0)] * (N + 1) for _ in range(2)]
    for n in range(first_f, N + 1):
        for k in range(2):
            F[k][n] = var(f"F{k}_{n}", 3)
            if aware:
                Fd[k][n] = var(f"Fd{k}_{n}", 1)
    alpha = [[None] * N for _ in range(2)]
    fbar = [[None, None] for _ in range(2)]
    if aware:
        for n in range(FC, N):
            for k in range(2):
                alpha[k][n] = var(f"alpha{k}_{n}", 1, 1.0, 50.0)
        for c, mode in enumerate(["soft", "stiff"]):
            for k in range(2):
                fbar[k][c] = var(f"Fbar{k}_{mode}", 1, 0.0, ca.inf)

    R = [rot(s[n][3:6]) for n in range(N + 1)]
    cp = lambda k, n: s[n][0:3] + R[n] @ ca.DM(RPT[k])
    nrm = lambda k, n: R[n] @ ca.DM(NU[k])
    fn = lambda k, n: ca.dot(nrm(k, n), F[k][n])

    def rhs(n, contact):
        if not contact:
            return f_rb(s[n], ca.DM.zeros(3), ca.DM.zeros(3))
        tau = sum((ca.cross(ca.DM(RPT[k]), R[n].T @ F[k][n]) for k in range(2)), ca.DM.zeros(3))
        return f_rb(s[n], F[0][n] + F[1][n], tau)

    g, lbg, ubg = [], [], []

    def add(expr, lo, hi):
        g.append(expr)
        lbg.extend([lo] * expr.numel())
        ubg.extend([hi] * expr.numel())

    same = (lambda n: n // 4 == (n + 1) // 4) if aware else (lambda n: (n >= FC) == (n + 1 >= FC))
    for n in range(N - 1):
        if same(n):
            add(dT[n + 1] - dT[n], 0, 0)
    for n in range(N):
        c = n >= FC
        add(s[n + 1] - s[n] - dT[n] / 2 * (rhs(n, c) + rhs(n + 1, c)), 0, 0)
    for k in range(2):
        for n in range(N):
            if n == FC - 1:
                add(xe[k][n + 1] - xe[k][n] - dT[n] * ve[k][n], 0, 0)
            else:
                add(xe[k][n + 1] - xe[k][n] - dT[n] / 2 * (ve[k][n] + ve[k][n + 1]), 0, 0)
        for n in range(1, N + 1):
            d = xe[k][n] - cp(k, n)
            if n >= FC:
                add(d, 0, 0)
            else:
                add(-ca.dot(nrm(k, n), d), 0, ca.inf)
            add(ca.sumsqr(xe[k][n] - ca.DM(WC[k])) - RW**2, -ca.inf, 0)
        for n in range(first_f, N + 1):
            add(fn(k, n), 0, ca.inf)
            add(ca.sumsqr(F[k][n]) - (1 + MU**2) * fn(k, n) ** 2, -ca.inf, 0)
        if aware:
            for n in range(FC, N):
                fb = fbar[k][0 if n < SOFT_END else 1]
                a, dt = alpha[k][n], dT[n]
                e = fn(k, n) - fb
                q = Fd[k][n] + a * e
                E = ca.exp(-a * dt)
                add(fn(k, n + 1) - (fb + (e + q * dt) * E), 0, 0)
                add(Fd[k][n + 1] - (Fd[k][n] - a * q * dt) * E, 0, 0)
            for n in range(FC, N - 1):
                if n + 1 != SOFT_END:
                    add(alpha[k][n + 1] - alpha[k][n], 0, 0)
            for c, knot in [(0, SOFT_END), (1, N)]:
                add(fn(k, knot) - 0.95 * fbar[k][c], 0, ca.inf)
                add(1.05 * fbar[k][c] - fn(k, knot), 0, ca.inf)

    ell = [sum(WV * ca.sumsqr(ve[k][n]) + WF * ca.sumsqr(F[k][n]) for k in range(2)) for n in range(N + 1)]
    J = 0
    for n in range(N):
        J += dT[n] / 2 * (ell[n] + ell[n + 1])
        if n != FC - 1:
            J += WA * sum(ca.sumsqr(ve[k][n + 1] - ve[k][n]) for k in range(2)) / dT[n]
        if aware and n >= FC:
            J += dT[n] * sum(WK * (MD * alpha[k][n] ** 2) ** 2 for k in range(2))
    nlp = {"x": ca.vertcat(*xs), "p": s0, "f": J, "g": ca.vertcat(*g)}
    return nlp, lbx, ubx, lbg, ubg, names, first_f


def cold_guess(variant, names, s0, first_f):
    Rm = rot(ca.DM(s0[3:6]))
    vals = {}
    for n in range(N):
        vals[f"dT_{n}"] = [0.1 if n < FC else 0.05]
    for n in range(1, N):
        vals[f"s_{n}"] = s0[:6] + [v * (1 - n / N) for v in s0[6:]]
    vals[f"pose_{N}"] = s0[:6]
    push = M * G / MU
    for k in range(2):
        c = [float(v) for v in (ca.DM(s0[0:3]) + Rm @ ca.DM(RPT[k])).full().ravel()]
        nk = [float(v) for v in (Rm @ ca.DM(NU[k])).full().ravel()]
        for n in range(1, N + 1):
            w = min(n / 4, 1)
            vals[f"xe{k}_{n}"] = [XE0[k][i] + w * (c[i] - XE0[k][i]) for i in range(3)]
            vals[f"ve{k}_{n}"] = [0, 0, 0]
        for n in range(first_f, N + 1):
            vals[f"F{k}_{n}"] = [push * nk[0], push * nk[1], push * nk[2] + M * G / 2]
            vals[f"Fd{k}_{n}"] = [0]
        for n in range(FC, N):
            vals[f"alpha{k}_{n}"] = [10]
        vals[f"Fbar{k}_soft"] = [push]
        vals[f"Fbar{k}_stiff"] = [push]
    out = []
    for nm in names:
        base, i = nm[:-1].split("[")
        out.append(float(vals[base][int(i)]))
    return out


def violation(x, gv, lbx, ubx, lbg, ubg):
    v = 0.0
    for val, lo, hi in list(zip(x, lbx, ubx)) + list(zip(gv, lbg, ubg)):
        v = max(v, lo - val, val - hi)
    return v


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--out", default="target/figures/mmto_reference")
    ap.add_argument("--repeats", type=int, default=20)
    args = ap.parse_args()
    ref = json.load(open(REF)) if os.path.exists(REF) else None
    results = {}
    for variant in ["aware", "agnostic"]:
        nlp, lbx, ubx, lbg, ubg, names, first_f = build(variant)
        base = {"print_time": False, "ipopt": {"print_level": 0, "tol": 1e-8}}
        cold = ca.nlpsol("cold", "ipopt", nlp, base)
        warm = ca.nlpsol("warm", "ipopt", nlp, {"print_time": False, "ipopt": {
            "print_level": 0, "tol": 1e-8, "warm_start_init_point": "yes", "mu_init": 1e-3,
            "warm_start_bound_push": 1e-6, "warm_start_slack_bound_push": 1e-6,
            "warm_start_mult_bound_push": 1e-6}})
        gfun = ca.Function("g", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]])
        for sc in ["A", "B"]:
            case = f"{variant}_{sc}"
            s0 = S0[sc]
            x0 = cold_guess(variant, names, s0, first_f)
            f0, g0 = gfun(x0, s0)
            v0 = violation(x0, g0.full().ravel(), lbx, ubx, lbg, ubg)
            times, sol = [], None
            for _ in range(args.repeats):
                t = time.perf_counter()
                sol = cold(x0=x0, p=s0, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                times.append((time.perf_counter() - t) * 1e3)
            it = cold.stats()["iter_count"]
            xopt = sol["x"].full().ravel()
            fo, go = gfun(xopt, s0)
            vo = violation(xopt, go.full().ravel(), lbx, ubx, lbg, ubg)
            wtimes, witers = [], []
            states = ref["cases"][case]["warm_perturbed_initial_states"] if ref else []
            for sp in states:
                t = time.perf_counter()
                warm(x0=sol["x"], lam_x0=sol["lam_x"], lam_g0=sol["lam_g"], p=sp,
                     lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
                wtimes.append((time.perf_counter() - t) * 1e3)
                witers.append(warm.stats()["iter_count"])
            results[case] = {
                "objective_at_guess": float(f0), "violation_at_guess": v0,
                "objective": float(fo), "violation": vo, "iterations": it,
                "solve_ms_cold": statistics.median(times),
                "solve_ms_warm": statistics.median(wtimes) if wtimes else None,
                "warm_iterations_median": statistics.median(witers) if witers else None,
            }
            print(case, json.dumps(results[case]))
    os.makedirs(args.out, exist_ok=True)
    path = os.path.join(args.out, "mmto_reference_casadi.json")
    json.dump({"cases": results}, open(path, "w"), indent=2)
    print("wrote", path)


if __name__ == "__main__":
    main()
