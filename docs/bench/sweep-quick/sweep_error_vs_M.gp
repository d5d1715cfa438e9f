set terminal pngcairo size 900,600
set output 'docs/bench/sweep-quick/sweep_error_vs_M.png'
set title '2e4 photons, r0 = 0.052, height 12 (one noisy run)'
set logscale xy
set grid
set key outside
set xlabel 'gather samples M'
set ylabel 'relative MSE'
plot 'docs/bench/sweep-quick/sweep_curves.dat' index 0 using 1:4 with linespoints title 'footprint/solid-angle', 'docs/bench/sweep-quick/sweep_curves.dat' index 1 using 1:4 with linespoints title 'footprint/paper', 'docs/bench/sweep-quick/sweep_curves.dat' index 2 using 1:4 with linespoints title 'atlas/solid-angle', 'docs/bench/sweep-quick/sweep_curves.dat' index 3 using 1:4 with linespoints title 'nearest', 'docs/bench/sweep-quick/sweep_curves.dat' index 4 using 1:4 with linespoints title 'photons'
