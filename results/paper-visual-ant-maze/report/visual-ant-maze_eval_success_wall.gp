set terminal pngcairo size 900,540
set output 'visual-ant-maze_eval_success_wall.png'
set title 'visual-ant-maze: evaluation success rate over wall-clock time' noenhanced
set xlabel 'wall-clock time of the learner (s)'
set ylabel 'success rate' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/visual-ant-maze_cher_0.0050.success_rate.wall.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/visual-ant-maze_cher_0.0050.success_rate.wall.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'visual-ant-maze cher λ=0.0050', 'data/visual-ant-maze_hiro.success_rate.wall.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/visual-ant-maze_hiro.success_rate.wall.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'visual-ant-maze hiro'
