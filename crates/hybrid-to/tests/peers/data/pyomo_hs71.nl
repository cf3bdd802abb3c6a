g3 1 1 0	# problem unknown
 4 4 1 1 1 	# vars, constraints, objectives, ranges, eqns
 4 1 0 0 0 0	# nonlinear constrs, objs; ccons: lin, nonlin, nd, nzlb
 0 0	# network constraints: nonlinear, linear
 4 4 4 	# nonlinear vars in constraints, objectives, both
 0 0 0 1	# linear network variables; functions; arith, flags
 0 0 0 0 0 	# discrete variables: binary, integer, nonlinear (b,c,o)
 15 4 	# nonzeros in Jacobian, obj. gradient
 3 4	# max name lengths: constraints, variables
 1 0 0 0 0	# common exprs: b,c,o,c1,o1
V4 0 0	#e
o2	#*
v0	#x[0]
v3	#x[3]
C0	#c1
o2	#*
o2	#*
o2	#*
v0	#x[0]
v1	#x[1]
v2	#x[2]
v3	#x[3]
C1	#c2
o54	# sumlist
4	# (n)
o5	#^
v0	#x[0]
n2
o5	#^
v1	#x[1]
n2
o5	#^
v2	#x[2]
n2
o5	#^
v3	#x[3]
n2
C2	#c3
o54	# sumlist
4	# (n)
o41	#sin
v0	#x[0]
o44	#exp
o2	#*
n0.1
v1	#x[1]
o15	# abs
v2	#x[2]
o16	#-
o42	#log10
v3	#x[3]
C3	#c4
o16	#-
v4	#e
O0 0	#obj
o2	#*
v4	#e
o54	# sumlist
3	# (n)
v0	#x[0]
v1	#x[1]
v2	#x[2]
x4	# initial guess
0 1	#x[0]
1 5	#x[1]
2 5	#x[2]
3 1	#x[3]
r	#4 ranges (rhs's)
2 25	#c1
4 40	#c2
0 -1 10	#c3
1 30	#c4
b	#4 bounds (on variables)
0 1 5	#x[0]
0 1 5	#x[1]
0 1 5	#x[2]
0 1 5	#x[3]
k3	#intermediate Jacobian column lengths
4
8
11
J0 4	#c1
0 0
1 0
2 0
3 0
J1 4	#c2
0 0
1 0
2 0
3 0
J2 4	#c3
0 0
1 0
2 0
3 0
J3 3	#c4
0 2
1 3
3 0
G0 4	#obj
0 0
1 0
2 1
3 0
