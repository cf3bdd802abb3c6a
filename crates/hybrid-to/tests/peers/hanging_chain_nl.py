"""Writes the COPS hanging chain (Dolan, More & Munson 2004) as an .nl file through Pyomo.

Chain of length L = 4 hanging between heights a = 1 and b = 3 over t in [0, 1],
trapezoidal discretisation with `nh` intervals: variables x[0..nh] (height) and
u[0..nh] (slope), so 2 (nh + 1) variables.

    minimise   h/2 sum_i (x_i sqrt(1 + u_i^2) + x_{i+1} sqrt(1 + u_{i+1}^2))
    subject to x_{i+1} - x_i = h/2 (u_i + u_{i+1}),        i = 0..nh-1
               h/2 sum_i (sqrt(1 + u_i^2) + sqrt(1 + u_{i+1}^2)) = L
               x_0 = a, x_nh = b

Usage: python hanging_chain_nl.py NH OUT.nl
"""

import sys

import pyomo.environ as pe


def chain(nh: int) -> pe.ConcreteModel:
    a, b, length = 1.0, 3.0, 4.0
    h = 1.0 / nh
    tmin = 0.25 if b > a else 0.75
    m = pe.ConcreteModel()
    m.I = pe.RangeSet(0, nh)
    t = {i: i * h for i in m.I}
    m.x = pe.Var(m.I, initialize={i: 2 * abs(b - a) * t[i] * (t[i] - 2 * tmin) + a for i in m.I})
    m.u = pe.Var(m.I, initialize={i: 4 * abs(b - a) * (t[i] - tmin) for i in m.I})
    m.x[0].fix(a)
    m.x[nh].fix(b)
    # One defined variable per knot: Pyomo writes each as a common expression.
    m.arc = pe.Expression(m.I, rule=lambda m, i: pe.sqrt(1 + m.u[i] ** 2))
    m.energy = pe.Objective(
        expr=h / 2 * sum(m.x[i] * m.arc[i] + m.x[i + 1] * m.arc[i + 1] for i in range(nh))
    )
    m.slope = pe.Constraint(
        range(nh), rule=lambda m, i: m.x[i + 1] - m.x[i] == h / 2 * (m.u[i] + m.u[i + 1])
    )
    m.length = pe.Constraint(expr=h / 2 * sum(m.arc[i] + m.arc[i + 1] for i in range(nh)) == length)
    return m


if __name__ == "__main__":
    nh, out = int(sys.argv[1]), sys.argv[2]
    # Fixed variables are kept as variables with equal bounds, as in the COPS model.
    chain(nh).write(out, format="nl", io_options={"symbolic_solver_labels": False, "skip_trivial_constraints": False})
