set terminal pngcairo size 900,600
set output '/tmp/b11/eqt/equal-time-living-room.png'
set title 'living-room: error against CPU time'
set logscale xy
set xlabel 'CPU seconds (emit + layers + render)'
set ylabel 'relative MSE'
set key top right
plot '-' using 1:2 with linespoints title 'path mode', '-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'
1.388 0.081036
4.038 0.020059
14.317 0.0046868
55.372 0.0011741
109.819 0.00058244
222.886 0.00030515
e
12.223 0.0042511
12.852 0.0032312
26.955 0.0017251
35.385 0.00091497
91.319 0.00045426
118.480 0.00023773
e
