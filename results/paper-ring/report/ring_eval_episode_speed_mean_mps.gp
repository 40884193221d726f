set terminal pngcairo size 900,540
set output 'ring_eval_episode_speed_mean_mps.png'
set title 'ring: evaluation episode_speed_mean_mps' noenhanced
set xlabel 'environment steps'
set ylabel 'episode_speed_mean_mps' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ring_cher_0.0100.episode_speed_mean_mps.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/ring_cher_0.0100.episode_speed_mean_mps.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'ring cher λ=0.0100 (3 seeds)', 'data/ring_hrl.episode_speed_mean_mps.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/ring_hrl.episode_speed_mean_mps.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'ring hrl (3 seeds)', 'data/ring_td3.episode_speed_mean_mps.dat' using 1:5:6 with filledcurves lc 3 notitle, 'data/ring_td3.episode_speed_mean_mps.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 3 title 'ring td3 (3 seeds)'
