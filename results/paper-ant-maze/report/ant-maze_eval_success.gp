set terminal pngcairo size 900,540
set output 'ant-maze_eval_success.png'
set title 'ant-maze: evaluation success rate' noenhanced
set xlabel 'environment steps'
set ylabel 'success rate' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ant-maze_cher_0.0050.success_rate.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/ant-maze_cher_0.0050.success_rate.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'ant-maze cher λ=0.0050 (3 seeds)', 'data/ant-maze_hrl.success_rate.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/ant-maze_hrl.success_rate.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'ant-maze hrl (3 seeds)'
