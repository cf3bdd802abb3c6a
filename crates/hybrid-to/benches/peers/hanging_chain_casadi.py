"""Peer for benches/ipm_chain.rs: the COPS hanging chain (N = 800) in CasADi + Ipopt.

Same formulation as hybrid_to::problems::hanging_chain: states x1 (height),
x2 (energy), x3 (arc length), control u, trapezoidal defects, boundary
conditions x1(0)=1, x1(1)=3, x2(0)=0, x3(0)=0, x3(1)=4, minimise x2(1);
the COPS start. Ipopt with tol = 1e-8, MUMPS, exact Hessian.
Prints the median wall time of several solves and the iteration count.

    pip install casadi
    python3 crates/hybrid-to/benches/peers/hanging_chain_casadi.py [N] [repeats]
"""
import sys
import time

import casadi as ca


def build(n):
    a, b, length = 1.0, 3.0, 4.0
    h = 1.0 / n
    u = ca.SX.sym("u", n + 1)
    x1 = ca.SX.sym("x1", n + 1)
    x2 = ca.SX.sym("x2", n + 1)
    x3 = ca.SX.sym("x3", n + 1)
    g = []
    for j in range(n):
        s0 = ca.sqrt(1 + u[j] ** 2)
        s1 = ca.sqrt(1 + u[j + 1] ** 2)
        g.append(x1[j + 1] - x1[j] - 0.5 * h * (u[j] + u[j + 1]))
        g.append(x2[j + 1] - x2[j] - 0.5 * h * (x1[j] * s0 + x1[j + 1] * s1))
        g.append(x3[j + 1] - x3[j] - 0.5 * h * (s0 + s1))
    g += [x1[0] - a, x1[n] - b, x2[0], x3[0], x3[n] - length]
    x = ca.vertcat(u, x1, x2, x3)
    tmin = 0.25
    t = [k / n for k in range(n + 1)]
    u0 = [4 * abs(b - a) * (tk - tmin) for tk in t]
    x10 = [4 * abs(b - a) * tk * (0.5 * tk - tmin) + a for tk in t]
    x20 = [x10[k] * u0[k] for k in range(n + 1)]
    x30 = list(u0)
    nlp = {"x": x, "f": x2[n], "g": ca.vertcat(*g)}
    opts = {"ipopt.tol": 1e-8, "ipopt.print_level": 0, "print_time": False}
    solver = ca.nlpsol("chain", "ipopt", nlp, opts)
    return solver, u0 + x10 + x20 + x30, len(g)


def main():
    n = int(sys.argv[1]) if len(sys.argv) > 1 else 800
    repeats = int(sys.argv[2]) if len(sys.argv) > 2 else 7
    solver, x0, m = build(n)
    times, iters, f = [], None, None
    for _ in range(repeats):
        t = time.perf_counter()
        sol = solver(x0=x0, lbg=0, ubg=0)
        times.append(time.perf_counter() - t)
        stats = solver.stats()
        iters, f = stats["iter_count"], float(sol["f"])
    times.sort()
    print(f"casadi+ipopt hanging chain N={n}: median {1e3 * times[len(times) // 2]:.2f} ms "
          f"over {repeats} solves, {iters} iterations, f = {f:.10f}, status {stats['return_status']}")


if __name__ == "__main__":
    main()
