(arcs off the XY plane: G18 ZX arcs with I K, a quarter and a three-quarter, a G18 helix along Y, G19 YZ arcs with J K and R, a G19 full circle, then a G17 arc with negative R)
G21 G90 G94
G0 X10 Y0 Z5
G1 Z0 F600
F1500
G18
G3 X20 Z-10 I0 K-10
G2 X10 Z-20 I-10 K0
G3 X10 Y10 Z-20 I0 K5
G1 X0
G19
G3 Y20 Z-10 J0 K10
G2 Y30 Z-20 R10
G2 Y30 Z-20 J5 K0
G17
G1 X10 Y30 Z-20
G2 X20 Y40 R10
G3 X30 Y30 R-10
G0 Z5
G0 X0 Y0
M2
