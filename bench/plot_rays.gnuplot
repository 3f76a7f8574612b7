# Time against error of the ray intersection methods (bench_rays --csv FILE).
# Usage: gnuplot -e "csv='rays.csv'; out='docs/images/rays_time_error.png'" bench/plot_rays.gnuplot
set terminal pngcairo size 900,560 font ",11"
set output out
set datafile separator ","
set logscale xy
set format x "10^{%L}"
set format y "10^{%L}"
set xlabel "median error of t, relative to the scene size"
set ylabel "rays per second (one thread)"
set key outside right
set grid
lowcut(x) = x < 1e-17 ? 1e-17 : x
plot csv every ::1 using (lowcut($5)):(strcol(1) eq "generic (interval bisection)" ? $3 : 1/0) with linespoints pt 7 title "generic, tolerance 1e-3..1e-12", \
     csv every ::1 using (lowcut($5)):(strcol(1) eq "exact (piecewise polynomial)" ? $3 : 1/0) with points pt 9 ps 2 title "exact", \
     csv every ::1 using (lowcut($5)):(strcol(1) eq "sphere tracing (global Lipschitz)" ? $3 : 1/0) with linespoints pt 5 title "sphere tracing (global L)", \
     csv every ::1 using (lowcut($5)):(strcol(1) ne "generic (interval bisection)" && strcol(1) ne "exact (piecewise polynomial)" && strcol(1) ne "sphere tracing (global Lipschitz)" ? $3 : 1/0) with points pt 13 ps 1.5 title "fixed step + bisection"
