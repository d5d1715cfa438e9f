set terminal pngcairo size 900,600
set output 'docs/bench/sweep-quick/sweep_error_vs_time.png'
set title '2e4 photons, r0 = 0.052, height 12 (one noisy run)'
set logscale xy
set grid
set key outside
set xlabel 'total time (emit + layers + render), s'
set ylabel 'relative MSE'
plot 'docs/bench/sweep-quick/sweep_curves.dat' index 0 using 2:4 with linespoints title 'footprint/solid-angle', 'docs/bench/sweep-quick/sweep_curves.dat' index 1 using 2:4 with linespoints title 'footprint/paper', 'docs/bench/sweep-quick/sweep_curves.dat' index 2 using 2:4 with linespoints title 'atlas/solid-angle', 'docs/bench/sweep-quick/sweep_curves.dat' index 3 using 2:4 with linespoints title 'nearest', 'docs/bench/sweep-quick/sweep_curves.dat' index 4 using 2:4 with linespoints title 'photons'
