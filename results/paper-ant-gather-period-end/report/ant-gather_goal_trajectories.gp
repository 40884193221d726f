set terminal pngcairo size 1120,620
set output 'ant-gather_goal_trajectories.png'
set datafile separator ','
set grid
set key below noenhanced
set multiplot layout 1,2
set size ratio -1
set xlabel 'x'
set ylabel 'y'
set title 'ant-gather cher λ=0.0100 s0, diverged (policy of step 1000000)' noenhanced
plot '../ant-gather-cher-s0-ed1f05/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'wall') ? ($2+$4)/2 : 1/0):(($3+$5)/2):(($4-$2)/2):(($5-$3)/2) with boxxyerror fs solid 1.0 fc rgb '#555566' notitle, '../ant-gather-cher-s0-ed1f05/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'apple') ? $2 : 1/0):3 with points pt 7 ps 1.5 lc rgb '#2ca02c' title 'apple', '../ant-gather-cher-s0-ed1f05/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'bomb') ? $2 : 1/0):3 with points pt 7 ps 1.5 lc rgb '#d62728' title 'bomb', '../ant-gather-cher-s0-ed1f05/trajectories/final.csv' skip 1 using 2:3 with lines lw 2 lc 1 title 'episode: path (return -1.0, goals missed by 6.87)', '../ant-gather-cher-s0-ed1f05/trajectories/final.csv' skip 1 using (($6 > 0) ? $4 : 1/0):5 with points pt 6 ps 1 lc 1 title 'episode: manager goals'
set title 'ant-gather hrl s0 (policy of step 1000000)' noenhanced
plot '../ant-gather-hrl-s0-d93491/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'wall') ? ($2+$4)/2 : 1/0):(($3+$5)/2):(($4-$2)/2):(($5-$3)/2) with boxxyerror fs solid 1.0 fc rgb '#555566' notitle, '../ant-gather-hrl-s0-d93491/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'apple') ? $2 : 1/0):3 with points pt 7 ps 1.5 lc rgb '#2ca02c' title 'apple', '../ant-gather-hrl-s0-d93491/trajectories/layout.csv' skip 1 using ((strcol(1) eq 'bomb') ? $2 : 1/0):3 with points pt 7 ps 1.5 lc rgb '#d62728' title 'bomb', '../ant-gather-hrl-s0-d93491/trajectories/final.csv' skip 1 using 2:3 with lines lw 2 lc 1 title 'episode: path (return 1.0, goals missed by 6.65)', '../ant-gather-hrl-s0-d93491/trajectories/final.csv' skip 1 using (($6 > 0) ? $4 : 1/0):5 with points pt 6 ps 1 lc 1 title 'episode: manager goals'
unset multiplot
