set terminal pngcairo size 900,600
set output '/work/bench/et-lr/equal-time-living-room.png'
set title 'living-room: error against CPU time'
set logscale xy
set xlabel 'CPU seconds (emit + layers + render)'
set ylabel 'relative MSE'
set key top right
plot '-' using 1:2 with linespoints title 'path mode', '-' using 1:2 with linespoints title 'mg-run (photons:spp:M)'
0.973 0.38508
2.230 0.081028
7.138 0.02007
28.229 0.0046868
e
22.911 0.087389
34.231 0.017181
37.321 0.01016
34.224 0.0089832
33.566 0.012667
78.104 0.0072459
e
