set terminal pngcairo size 900,540
set output 'highway_lambda.png'
set title 'highway: λ over time' noenhanced
set xlabel 'environment steps'
set ylabel 'λ' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/highway_cher_0.0100.lambda.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/highway_cher_0.0100.lambda.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'highway cher λ=0.0100 (2 seeds)', 'data/highway-cher-s0-390983.lambda.dat' using 1:2 with lines dt 2 lw 2 lc 2 title 'highway cher λ=0.0100 s0, diverged at step 1306032'
