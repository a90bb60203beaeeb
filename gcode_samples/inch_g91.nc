(inch program: G20 with G91 incremental rapids, lines and G3 arcs in I J and R forms, a rounded-rectangle outline cut at two depths, feeds in inch/min)
G20 G17 G94 G91
G0 X1. Y0.5 Z0.2
G1 Z-0.25 F20
F40
G1 X1.5
G3 X0.5 Y0.5 I0 J0.5
G1 Y1.
G3 X-0.5 Y0.5 R0.5
G1 X-1.5
G3 X-0.5 Y-0.5 I0 J-0.5
G1 Y-1.
G3 X0.5 Y-0.5 R0.5
G1 Z-0.05 F20
F40
G1 X1.5
G3 X0.5 Y0.5 I0 J0.5
G1 Y1.
G3 X-0.5 Y0.5 R0.5
G1 X-1.5
G3 X-0.5 Y-0.5 I0 J-0.5
G1 Y-1.
G3 X0.5 Y-0.5 R0.5
G0 Z0.3
G0 X-0.5 Y-0.5 Z0
G90
M2
