set terminal pngcairo size 900,540
set output 'ring_eval_return.png'
set title 'ring: evaluation return' noenhanced
set xlabel 'environment steps'
set ylabel 'average return' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ring_cher_0.250.average_return.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/ring_cher_0.250.average_return.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'ring cher ρ=0.250 (3 seeds)'
