"""Writes pyomo_hs71.nl: HS071-like model with a common expression, a range and every sense of bound."""
import pyomo.environ as pe
m = pe.ConcreteModel()
m.x = pe.Var(range(4), bounds=(1,5), initialize=[1,5,5,1])
m.e = pe.Expression(expr=m.x[0]*m.x[3])
m.obj = pe.Objective(expr=m.e*(m.x[0]+m.x[1]+m.x[2]) + m.x[2])
m.c1 = pe.Constraint(expr=m.x[0]*m.x[1]*m.x[2]*m.x[3] >= 25)
m.c2 = pe.Constraint(expr=sum(m.x[i]**2 for i in range(4)) == 40)
m.c3 = pe.Constraint(expr=pe.inequality(-1, pe.sin(m.x[0]) + pe.exp(m.x[1]/10) + abs(m.x[2]) - pe.log10(m.x[3]) , 10))
m.c4 = pe.Constraint(expr= 2*m.x[0] + 3*m.x[1] <= 30 + m.e)
m.write(__import__('sys').argv[1] if len(__import__('sys').argv) > 1 else 'pyomo_hs71.nl', format='nl', io_options={'symbolic_solver_labels': True})
