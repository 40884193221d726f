set terminal pngcairo size 1120,480
set output 'ring_space_time.png'
set datafile separator ','
set grid
set key below noenhanced
set multiplot layout 1,2
set xlabel 'time in the episode (s)'
set ylabel 'position on the ring (m)'
set cblabel 'speed (m/s)'
set cbrange [0:10]
set palette defined (0 '#b2182b', 3 '#ef8a62', 6 '#fddbc7', 8 '#67a9cf', 10 '#2166ac')
set title 'all human, same episode (mean speed 3.66 m/s, spread 3.01)' noenhanced
stats '../ring-cher-s0-032281/trajectories/final-space-time-human.csv' skip 1 using 1 nooutput
t0 = STATS_min
plot '../ring-cher-s0-032281/trajectories/final-space-time-human.csv' skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle
set title 'ring cher ρ=0.250 s0 (step 500000; mean speed 4.05 m/s, spread 1.85)' noenhanced
stats '../ring-cher-s0-032281/trajectories/final-space-time.csv' skip 1 using 1 nooutput
t0 = STATS_min
plot '../ring-cher-s0-032281/trajectories/final-space-time.csv' skip 1 using ($1 - t0):3:4 with points pt 7 ps 0.35 palette notitle, '../ring-cher-s0-032281/trajectories/final-space-time.csv' skip 1 using (($5 > 0) ? $1 - t0 : 1/0):3 with points pt 7 ps 0.35 lc rgb 'black' title 'controlled vehicle'
unset multiplot
