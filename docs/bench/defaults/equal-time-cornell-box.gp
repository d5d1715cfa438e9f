set terminal pngcairo size 900,600
set output '/work/bench/et-cb/equal-time-cornell-box.png'
set title 'cornell-box: error against CPU time'
set logscale xy
set xlabel 'CPU seconds (emit + layers + render)'
set ylabel 'relative MSE'
set key top right
plot '-' using 1:2 with linespoints title 'path mode', '-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'
0.847 0.011891
3.182 0.0024743
e
19.504 0.010776
32.064 0.0010695
27.909 0.0016201
27.791 0.00070246
22.845 0.0016377
e
