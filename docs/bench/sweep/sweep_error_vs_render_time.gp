set terminal pngcairo size 900,600
set output '/work/main/docs/bench/sweep/sweep_error_vs_render_time.png'
set title '1e6 photons, r0 = 0.05, height 48 (one noisy run)'
set logscale xy
set grid
set key outside
set xlabel 'render time (the renderer loop, without load and I/O), s'
set ylabel 'relative MSE'
plot '/work/main/docs/bench/sweep/sweep_curves.dat' index 0 using 3:4 with linespoints title 'footprint/solid-angle', '/work/main/docs/bench/sweep/sweep_curves.dat' index 1 using 3:4 with linespoints title 'footprint/paper', '/work/main/docs/bench/sweep/sweep_curves.dat' index 2 using 3:4 with linespoints title 'atlas/solid-angle', '/work/main/docs/bench/sweep/sweep_curves.dat' index 3 using 3:4 with linespoints title 'nearest', '/work/main/docs/bench/sweep/sweep_curves.dat' index 4 using 3:4 with linespoints title 'photons'
