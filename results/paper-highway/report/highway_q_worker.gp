set terminal pngcairo size 900,540
set output 'highway_q_worker.png'
set title 'highway: worker value q_worker (Q_w + r_w) and its target δ' noenhanced
set xlabel 'environment steps'
set ylabel 'q_worker' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/highway_cher_0.0100.q_worker.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/highway_cher_0.0100.q_worker.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'highway cher λ=0.0100 (2 seeds)', 'data/highway-cher-s0-390983.q_worker.dat' using 1:2 with lines dt 2 lw 2 lc 2 title 'highway cher λ=0.0100 s0, diverged at step 1306032', 'data/highway_hrl.q_worker.dat' using 1:5:6 with filledcurves lc 3 notitle, 'data/highway_hrl.q_worker.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 3 title 'highway hrl (3 seeds)', 'data/highway_td3.q_worker.dat' using 1:5:6 with filledcurves lc 4 notitle, 'data/highway_td3.q_worker.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 4 title 'highway td3 (3 seeds)'
