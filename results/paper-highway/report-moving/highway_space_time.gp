set terminal pngcairo size 2160,480
set output 'highway_space_time.png'
set datafile separator ','
set grid
set key below noenhanced
set multiplot layout 1,3
set xlabel 'time in the episode (s)'
set ylabel 'position along the highway (m)'
set yrange [0:2800]
set arrow 1 from graph 0, first 2500 to graph 1, first 2500 nohead dt 2 lw 1.5 lc rgb '#333333' front
set style textbox opaque noborder
set label 1 'slow stretch (6 m/s)' at graph 0.02, first 2620 front boxed
set cblabel 'speed (m/s)'
set cbrange [0:30]
set palette defined (0 '#b2182b', 3 '#ef8a62', 6 '#fddbc7', 8 '#67a9cf', 10 '#2166ac')
set title 'all human, same episode (mean speed 6.94 m/s, spread 5.05)' noenhanced
stats '../highway-cher-s0-390983/trajectories/final-space-time-human.csv' skip 1 using 1 nooutput
t0 = STATS_min
plot '../highway-cher-s0-390983/trajectories/final-space-time-human.csv' skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle
set title 'highway cher λ=0.0100 s0, diverged (step 1500018; mean speed 7.22 m/s, spread 8.71)' noenhanced
stats '../highway-cher-s0-390983/trajectories/final-space-time.csv' skip 1 using 1 nooutput
t0 = STATS_min
plot '../highway-cher-s0-390983/trajectories/final-space-time.csv' skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle, '../highway-cher-s0-390983/trajectories/final-space-time.csv' skip 1 using (($5 > 0) ? $1 - t0 : 1/0):3 with points pt 7 ps 0.35 lc rgb 'black' title 'controlled vehicles'
set title 'highway td3 s1 (step 1500012; mean speed 8.73 m/s, spread 7.88)' noenhanced
stats '../highway-td3-s1-bf40b4/trajectories/final-space-time.csv' skip 1 using 1 nooutput
t0 = STATS_min
plot '../highway-td3-s1-bf40b4/trajectories/final-space-time.csv' skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle, '../highway-td3-s1-bf40b4/trajectories/final-space-time.csv' skip 1 using (($5 > 0) ? $1 - t0 : 1/0):3 with points pt 7 ps 0.35 lc rgb 'black' title 'controlled vehicles'
unset multiplot
