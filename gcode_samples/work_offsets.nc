(work coordinates: G54 and G55 offsets from work_offsets.machine.toml, a G92 shift and G92.1, G53 machine-coordinate rapids, G28 home through an intermediate point)
G21 G90 G17 G94
G54
G0 X0 Y0 Z10
G1 Z-1 F600
G1 X20 F1500
G1 Y15
G0 Z10
G55
G0 X0 Y0
G1 Z-1 F600
G2 X10 Y0 I5 J0 F1500
G92 X0 Y0
G1 X5 Y5
G1 X0 Y0
G92.1
G0 Z10
G53 G0 Z0
G53 G0 X150 Y60
G28 X0 Y0 Z20
M2
