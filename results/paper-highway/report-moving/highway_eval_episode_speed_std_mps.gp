set terminal pngcairo size 900,540
set output 'highway_eval_episode_speed_std_mps.png'
set title 'highway: evaluation episode_speed_std_mps' noenhanced
set xlabel 'environment steps'
set ylabel 'episode_speed_std_mps' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/highway-cher-s0-390983.episode_speed_std_mps.dat' using 1:2 with lines dt 2 lw 2 lc 1 title 'highway cher λ=0.0100 s0, diverged at step 1306032', 'data/highway_td3.episode_speed_std_mps.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/highway_td3.episode_speed_std_mps.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'highway td3'
