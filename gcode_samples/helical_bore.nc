(helical bore: 4 full-turn G3 helices I J of radius 6 mm and pitch 1.5 mm descending in Z, a finishing full circle at the bottom, retract)
G21 G90 G17 G94
G0 Z2
G0 X26 Y20
G1 Z0 F300
F1200
G3 X26 Y20 Z-1.5 I-6 J0
G3 X26 Y20 Z-3 I-6 J0
G3 X26 Y20 Z-4.5 I-6 J0
G3 X26 Y20 Z-6 I-6 J0
G3 X26 Y20 I-6 J0
G1 X20 Y20
G0 Z2
G0 X0 Y0
M2
