set terminal pngcairo size 900,600
set output '/work/bench/et-cb2/equal-time-cornell-box.png'
set title 'cornell-box: error against CPU time'
set logscale xy
set xlabel 'CPU seconds (emit + layers + render)'
set ylabel 'relative MSE'
set key top right
plot '-' using 1:2 with linespoints title 'path mode', '-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'
0.690 0.011891
2.419 0.0024743
e
14.135 0.010776
16.415 0.0010714
18.633 0.0016085
19.956 0.00066826
e
