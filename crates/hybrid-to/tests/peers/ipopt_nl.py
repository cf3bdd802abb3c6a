"""Ipopt (through CasADi, which reads .nl files) on an .nl file: the peer of
`hybrid-to-nl` on the same file.

Usage: python ipopt_nl.py FILE.nl [REPEATS]
Prints one JSON line: wall times (import + set-up, best solve), iterations,
objective and status. Needs `pip install casadi`.
"""

import json
import sys
import time

import casadi


def main():
    path = sys.argv[1]
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    t0 = time.perf_counter()
    nl = casadi.NlpBuilder()
    nl.import_nl(path)
    nlp = {"x": casadi.vertcat(*nl.x), "f": nl.f, "g": casadi.vertcat(*nl.g)}
    opts = {"ipopt.tol": 1e-8, "ipopt.print_level": 0, "print_time": False}
    solver = casadi.nlpsol("solver", "ipopt", nlp, opts)
    setup = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        sol = solver(x0=nl.x_init, lbx=nl.x_lb, ubx=nl.x_ub, lbg=nl.g_lb, ubg=nl.g_ub)
        best = min(best, time.perf_counter() - t)
    stats = solver.stats()
    print(json.dumps({
        "file": path,
        "setup_s": setup,
        "solve_s": best,
        "iterations": stats["iter_count"],
        "objective": float(sol["f"]),
        "status": stats["return_status"],
    }))


if __name__ == "__main__":
    main()
