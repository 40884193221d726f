set terminal pngcairo size 900,540
set output 'highway_eval_return_wall.png'
set title 'highway: evaluation return over wall-clock time' noenhanced
set xlabel 'wall-clock time of the learner (s)'
set ylabel 'average return' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/highway_cher_0.0100.average_return.wall.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/highway_cher_0.0100.average_return.wall.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'highway cher λ=0.0100', 'data/highway_td3.average_return.wall.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/highway_td3.average_return.wall.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'highway td3'
