# Time and peak RSS of each stage against the photon count (docs/RESULTS.md, "Memory").
# Run from this folder: gnuplot plot.gp
set terminal pngcairo size 900,420
set output 'memory_vs_photons.png'
set datafile separator ','
set logscale xy
set xrange [5e5:2e8]
set yrange [5:2000]
set key top left Left reverse
set grid
set multiplot layout 1,2
set title 'peak RSS'
set xlabel 'photons emitted'
set ylabel 'MiB'
plot 'memory.csv' using 1:3 with linespoints title 'mg-emit', \
     '' using 1:5 with linespoints title 'mg-layer level 0 (256 MiB budget)', \
     '' using 1:8 with linespoints title 'mg-render footprint'
set autoscale y
set title 'time'
set ylabel 's'
plot 'memory.csv' using 1:2 with linespoints title 'mg-emit', \
     '' using 1:4 with linespoints title 'mg-layer level 0'
unset multiplot
