set terminal pngcairo size 900,600
set output '/work/bench/et-lr2/equal-time-living-room.png'
set title 'living-room: error against CPU time'
set logscale xy
set xlabel 'CPU seconds (emit + layers + render)'
set ylabel 'relative MSE'
set key top right
plot '-' using 1:2 with linespoints title 'path mode', '-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'
2.025 0.081028
6.053 0.02007
23.477 0.0046868
e
19.217 0.087389
22.190 0.016861
23.784 0.0065557
25.774 0.0054319
45.759 0.0048567
e
