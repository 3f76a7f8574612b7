# Meshing time against error (bench_polygonize's CSV).
# Usage: gnuplot -e "csv='bench_polygonize.csv'; out='docs/images/meshing_time_error.png'" bench/polygonize/plot_meshing.gnuplot
set terminal pngcairo size 1100,480 font ",11"
set output out
set datafile separator ","
set multiplot layout 1,2
set logscale xy
set format x "10^{%L}"
set format y "10^{%L}"
set grid
set key top right font ",9"
set ylabel "time, one thread (s)"
set xlabel "largest vertex distance to the surface"
A = "marching cubes (ours)"
B = "sparse sample + volumeToMesh"
C = "dense sample + volumeToMesh (baseline)"
D = "Blender 3.4 metaballs"
sel(name, col) = strcol(2) eq name ? column(col) : 1/0
plot csv every ::1 using (sel(A, 7)):6 with linespoints pt 7 title A, \
     csv every ::1 using (sel(B, 7)):6 with linespoints pt 5 title B, \
     csv every ::1 using (sel(C, 7)):6 with linespoints pt 9 title C, \
     csv every ::1 using (sel(D, 7)):6 with linespoints pt 13 title D
set xlabel "Hausdorff distance to the fine reference"
unset key
plot csv every ::1 using (sel(A, 9)):6 with linespoints pt 7 title A, \
     csv every ::1 using (sel(B, 9)):6 with linespoints pt 5 title B, \
     csv every ::1 using (sel(C, 9)):6 with linespoints pt 9 title C, \
     csv every ::1 using (sel(D, 9)):6 with linespoints pt 13 title D
unset multiplot
