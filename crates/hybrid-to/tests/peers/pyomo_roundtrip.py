"""Round trip through Pyomo: models written in Pyomo, solved by `hybrid-to-nl`.

Pyomo writes each model as an .nl file, runs `hybrid-to-nl STUB -AMPL` through
`SolverFactory('asl:hybrid-to-nl')` and reads the .sol file back with its own
reader. Checked: the termination condition, the objective against the
published optimum f* (Hock-Schittkowski problems from
shared/reference/hock-schittkowski.md), and for a few models the duals.

Usage: python pyomo_roundtrip.py   (hybrid-to-nl must be on PATH)
Exit status 0 when every check passes.
"""

import math
import sys

import pyomo.environ as pe
from pyomo.opt import TerminationCondition

sqrt, sin, cos, exp, log = pe.sqrt, pe.sin, pe.cos, pe.exp, pe.log


def model(n, x0, bounds=None):
    """A model with variables x[1..n] (1-based, as in the book)."""
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(1, n)
    lo = {i: None for i in m.I}
    hi = {i: None for i in m.I}
    for i, (lb, ub) in (bounds or {}).items():
        lo[i], hi[i] = lb, ub
    m.x = pe.Var(m.I, initialize={i: x0[i - 1] for i in m.I}, bounds=lambda m, i: (lo[i], hi[i]))
    m.c = pe.ConstraintList()
    return m


def minimize(m, expr):
    m.obj = pe.Objective(expr=expr, sense=pe.minimize)
    return m


def hs1():
    m = model(2, [-2, 1], {2: (-1.5, None)})
    x = m.x
    return minimize(m, 100 * (x[2] - x[1] ** 2) ** 2 + (1 - x[1]) ** 2), 0.0


def hs3():
    m = model(2, [10, 1], {2: (0, None)})
    x = m.x
    return minimize(m, x[2] + 1e-5 * (x[2] - x[1]) ** 2), 0.0


def hs5():
    m = model(2, [0, 0], {1: (-1.5, 4), 2: (-3, 3)})
    x = m.x
    return minimize(m, sin(x[1] + x[2]) + (x[1] - x[2]) ** 2 - 1.5 * x[1] + 2.5 * x[2] + 1), -1.9132229549810362


def hs6():
    m = model(2, [-1.2, 1])
    x = m.x
    m.c.add(10 * (x[2] - x[1] ** 2) == 0)
    return minimize(m, (1 - x[1]) ** 2), 0.0


def hs7():
    m = model(2, [2, 2])
    x = m.x
    m.c.add((1 + x[1] ** 2) ** 2 + x[2] ** 2 - 4 == 0)
    return minimize(m, log(1 + x[1] ** 2) - x[2]), -1.7320508075688772


def hs9():
    m = model(2, [0, 0])
    x = m.x
    m.c.add(4 * x[1] - 3 * x[2] == 0)
    return minimize(m, sin(math.pi * x[1] / 12) * cos(math.pi * x[2] / 16)), -0.5


def hs10():
    m = model(2, [-10, 10])
    x = m.x
    m.c.add(-3 * x[1] ** 2 + 2 * x[1] * x[2] - x[2] ** 2 + 1 >= 0)
    return minimize(m, x[1] - x[2]), -1.0


def hs11():
    m = model(2, [4.9, 0.1])
    x = m.x
    m.c.add(-x[1] ** 2 + x[2] >= 0)
    return minimize(m, (x[1] - 5) ** 2 + x[2] ** 2 - 25), -8.498464223


def hs14():
    m = model(2, [2, 2])
    x = m.x
    m.c.add(x[1] - 2 * x[2] + 1 == 0)
    m.c.add(1 - x[1] ** 2 / 4 - x[2] ** 2 >= 0)
    return minimize(m, (x[1] - 2) ** 2 + (x[2] - 1) ** 2), 1.393464980689302


def hs15():
    m = model(2, [-2, 1], {1: (None, 0.5)})
    x = m.x
    m.c.add(x[1] * x[2] - 1 >= 0)
    m.c.add(x[1] + x[2] ** 2 >= 0)
    return minimize(m, 100 * (x[2] - x[1] ** 2) ** 2 + (1 - x[1]) ** 2), 306.5


def hs18():
    m = model(2, [2, 2], {1: (2, 50), 2: (0, 50)})
    x = m.x
    m.c.add(x[1] * x[2] - 25 >= 0)
    m.c.add(x[1] ** 2 + x[2] ** 2 - 25 >= 0)
    return minimize(m, 0.01 * x[1] ** 2 + x[2] ** 2), 5.0


def hs21():
    m = model(2, [-1, -1], {1: (2, 50), 2: (-50, 50)})
    x = m.x
    m.c.add(10 * x[1] - x[2] - 10 >= 0)
    return minimize(m, 0.01 * x[1] ** 2 + x[2] ** 2 - 100), -99.96


def hs22():
    m = model(2, [2, 2])
    x = m.x
    m.c.add(2 - x[1] - x[2] >= 0)
    m.c.add(x[2] - x[1] ** 2 >= 0)
    return minimize(m, (x[1] - 2) ** 2 + (x[2] - 1) ** 2), 1.0


def hs26():
    m = model(3, [-2.6, 2, 2])
    x = m.x
    m.c.add((1 + x[2] ** 2) * x[1] + x[3] ** 4 - 3 == 0)
    return minimize(m, (x[1] - x[2]) ** 2 + (x[2] - x[3]) ** 4), 0.0


def hs28():
    m = model(3, [-4, 1, 1])
    x = m.x
    m.c.add(x[1] + 2 * x[2] + 3 * x[3] - 1 == 0)
    return minimize(m, (x[1] + x[2]) ** 2 + (x[2] + x[3]) ** 2), 0.0


def hs29():
    m = model(3, [1, 1, 1])
    x = m.x
    m.c.add(48 - x[1] ** 2 - 2 * x[2] ** 2 - 4 * x[3] ** 2 >= 0)
    return minimize(m, -x[1] * x[2] * x[3]), -22.627416997969522


def hs35():
    m = model(3, [0.5, 0.5, 0.5], {k: (0, None) for k in range(1, 4)})
    x = m.x
    m.c.add(3 - x[1] - x[2] - 2 * x[3] >= 0)
    f = 9 - 8 * x[1] - 6 * x[2] - 4 * x[3] + 2 * x[1] ** 2 + 2 * x[2] ** 2 + x[3] ** 2
    return minimize(m, f + 2 * x[1] * x[2] + 2 * x[1] * x[3]), 0.1111111111111111


def hs39():
    m = model(4, [2, 2, 2, 2])
    x = m.x
    m.c.add(x[2] - x[1] ** 3 - x[3] ** 2 == 0)
    m.c.add(x[1] ** 2 - x[2] - x[4] ** 2 == 0)
    return minimize(m, -x[1]), -1.0


def hs42():
    m = model(4, [1, 1, 1, 1])
    x = m.x
    m.c.add(x[1] - 2 == 0)
    m.c.add(x[3] ** 2 + x[4] ** 2 - 2 == 0)
    return minimize(m, (x[1] - 1) ** 2 + (x[2] - 2) ** 2 + (x[3] - 3) ** 2 + (x[4] - 4) ** 2), 13.857864376269049


def hs43():
    m = model(4, [0, 0, 0, 0])
    x = m.x
    m.c.add(8 - x[1] ** 2 - x[2] ** 2 - x[3] ** 2 - x[4] ** 2 - x[1] + x[2] - x[3] + x[4] >= 0)
    m.c.add(10 - x[1] ** 2 - 2 * x[2] ** 2 - x[3] ** 2 - 2 * x[4] ** 2 + x[1] + x[4] >= 0)
    m.c.add(5 - 2 * x[1] ** 2 - x[2] ** 2 - x[3] ** 2 - 2 * x[1] + x[2] + x[4] >= 0)
    f = x[1] ** 2 + x[2] ** 2 + 2 * x[3] ** 2 + x[4] ** 2 - 5 * x[1] - 5 * x[2] - 21 * x[3] + 7 * x[4]
    return minimize(m, f), -44.0


def hs48():
    m = model(5, [3, 5, -3, 2, -2])
    x = m.x
    m.c.add(x[1] + x[2] + x[3] + x[4] + x[5] - 5 == 0)
    m.c.add(x[3] - 2 * (x[4] + x[5]) + 3 == 0)
    return minimize(m, (x[1] - 1) ** 2 + (x[2] - x[3]) ** 2 + (x[4] - x[5]) ** 2), 0.0


def hs51():
    m = model(5, [2.5, 0.5, 2, -1, 0.5])
    x = m.x
    m.c.add(x[1] + 3 * x[2] - 4 == 0)
    m.c.add(x[3] + x[4] - 2 * x[5] == 0)
    m.c.add(x[2] - x[5] == 0)
    return minimize(m, (x[1] - x[2]) ** 2 + (x[2] + x[3] - 2) ** 2 + (x[4] - 1) ** 2 + (x[5] - 1) ** 2), 0.0


def hs65():
    m = model(3, [-5, 5, 0], {1: (-4.5, 4.5), 2: (-4.5, 4.5), 3: (-5, 5)})
    x = m.x
    m.c.add(48 - x[1] ** 2 - x[2] ** 2 - x[3] ** 2 >= 0)
    return minimize(m, (x[1] - x[2]) ** 2 + (x[1] + x[2] - 10) ** 2 / 9 + (x[3] - 5) ** 2), 0.953528856757


def hs77():
    m = model(5, [2, 2, 2, 2, 2])
    x = m.x
    m.c.add(x[1] ** 2 * x[4] + sin(x[4] - x[5]) - 2 * math.sqrt(2) == 0)
    m.c.add(x[2] + x[3] ** 4 * x[4] ** 2 - 8 - math.sqrt(2) == 0)
    f = (x[1] - 1) ** 2 + (x[1] - x[2]) ** 2 + (x[3] - 1) ** 2 + (x[4] - 1) ** 4 + (x[5] - 1) ** 6
    return minimize(m, f), 0.241505128786


def hs79():
    m = model(5, [2, 2, 2, 2, 2])
    x = m.x
    m.c.add(x[1] + x[2] ** 2 + x[3] ** 3 - 2 - 3 * math.sqrt(2) == 0)
    m.c.add(x[2] - x[3] ** 2 + x[4] + 2 - 2 * math.sqrt(2) == 0)
    m.c.add(x[1] * x[5] - 2 == 0)
    f = (x[1] - 1) ** 2 + (x[1] - x[2]) ** 2 + (x[2] - x[3]) ** 2 + (x[3] - x[4]) ** 4 + (x[4] - x[5]) ** 4
    return minimize(m, f), 0.0787768208538


def hs104_common():
    """HS104 with its definition h as a Pyomo Expression: written as a common expression."""
    m = model(8, [6, 3, 0.4, 0.2, 6, 6, 1, 0.5], {k: (0.1, 10) for k in range(1, 9)})
    x = m.x
    m.h = pe.Expression(expr=0.4 * x[1] ** 0.67 * x[7] ** (-0.67) + 0.4 * x[2] ** 0.67 * x[8] ** (-0.67) + 10 - x[1] - x[2])
    m.c.add(1 - 0.0588 * x[5] * x[7] - 0.1 * x[1] >= 0)
    m.c.add(1 - 0.0588 * x[6] * x[8] - 0.1 * x[1] - 0.1 * x[2] >= 0)
    m.c.add(1 - 4 * x[3] / x[5] - 2 * x[3] ** (-0.71) / x[5] - 0.0588 * x[3] ** (-1.3) * x[7] >= 0)
    m.c.add(1 - 4 * x[4] / x[6] - 2 * x[4] ** (-0.71) / x[6] - 0.0588 * x[4] ** (-1.3) * x[8] >= 0)
    m.c.add(m.h - 1 >= 0)
    m.c.add(4.2 - m.h >= 0)
    return minimize(m, m.h), 3.95116343955


def hs118_ranges():
    """HS118 with its six families of paired inequalities written as 12 range constraints."""
    b = {1: (8, 21), 2: (43, 57), 3: (3, 16)}
    for k in range(1, 5):
        b[3 * k + 1], b[3 * k + 2], b[3 * k + 3] = (0, 90), (0, 120), (0, 60)
    m = model(15, [20, 55, 15, 20, 60, 20, 20, 60, 20, 20, 60, 20, 20, 60, 20], b)
    x = m.x
    for j in range(1, 5):
        m.c.add(pe.inequality(-7, x[3 * j + 1] - x[3 * j - 2], 6))
        m.c.add(pe.inequality(-7, x[3 * j + 2] - x[3 * j - 1], 7))
        m.c.add(pe.inequality(-7, x[3 * j + 3] - x[3 * j], 6))
    for k, rhs in enumerate([60, 50, 70, 85, 100]):
        m.c.add(x[3 * k + 1] + x[3 * k + 2] + x[3 * k + 3] >= rhs)
    f = sum(
        2.3 * x[3 * k + 1] + 0.0001 * x[3 * k + 1] ** 2 + 1.7 * x[3 * k + 2] + 0.0001 * x[3 * k + 2] ** 2
        + 2.2 * x[3 * k + 3] + 0.00015 * x[3 * k + 3] ** 2
        for k in range(5)
    )
    return minimize(m, f), 664.820449993


def hs35_maximised():
    """HS35 as the maximisation of -f: optimum -f*."""
    m, fstar = hs35()
    expr = m.obj.expr
    m.del_component(m.obj)
    m.obj = pe.Objective(expr=-expr, sense=pe.maximize)
    return m, -fstar


HS = [hs1, hs3, hs5, hs6, hs7, hs9, hs10, hs11, hs14, hs15, hs18, hs21, hs22, hs26, hs28,
      hs29, hs35, hs39, hs42, hs43, hs48, hs51, hs65, hs77, hs79]
EXTRA = [hs104_common, hs118_ranges, hs35_maximised]


def solve(m, options=None):
    opt = pe.SolverFactory("asl:hybrid-to-nl")
    for k, v in (options or {}).items():
        opt.options[k] = v
    if not hasattr(m, "dual"):
        m.dual = pe.Suffix(direction=pe.Suffix.IMPORT)
    return opt.solve(m, tee=False, load_solutions=True)


def close(f, fstar):
    return abs(f - fstar) <= (1e-6 * abs(fstar) if fstar != 0 else 1e-7)


def dual_checks():
    """Duals in AMPL's convention (d objective / d rhs), minimising and maximising."""
    failures = []
    for sense, sign in [(pe.minimize, 1.0), (pe.maximize, -1.0)]:
        m = pe.ConcreteModel()
        m.x = pe.Var([0, 1], initialize=0.3)
        m.obj = pe.Objective(expr=sign * (m.x[0] ** 2 + m.x[1] ** 2), sense=sense)
        m.balance = pe.Constraint(expr=m.x[0] + m.x[1] == 2)
        solve(m)
        # f* = sign * b^2 / 2 with b = 2: d f* / d b = 2 sign.
        d = m.dual[m.balance]
        if abs(d - 2 * sign) > 1e-6:
            failures.append(f"dual ({'min' if sign > 0 else 'max'}): {d}, expected {2 * sign}")
    return failures


def main():
    failures = []
    for build in HS + EXTRA:
        m, fstar = build()
        try:
            res = solve(m)
        except Exception as e:  # a crash or an unreadable .sol file
            failures.append(f"{build.__name__}: {e}")
            continue
        term = res.solver.termination_condition
        f = pe.value(m.obj)
        ok = term == TerminationCondition.optimal and close(f, fstar)
        print(f"{build.__name__:16s} {str(term):12s} f = {f:.12g}  f* = {fstar:.12g}  {'ok' if ok else 'FAIL'}")
        if not ok:
            failures.append(f"{build.__name__}: {term}, f = {f}, f* = {fstar}")
    failures += dual_checks()
    # Options pass through the command line: a tiny iteration limit stops early.
    m, _ = hs1()
    res = solve(m, {"max_iter": 1})
    if res.solver.termination_condition != TerminationCondition.maxIterations:
        failures.append(f"max_iter=1 gave {res.solver.termination_condition}")
    n = len(HS) + len(EXTRA) + 3
    print(f"{n - len(failures)} passed, {len(failures)} failed")
    for f in failures:
        print("  " + f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
