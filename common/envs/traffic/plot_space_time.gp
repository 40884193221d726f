# Space-time diagram of a traffic episode: every vehicle's position against time, coloured by
# speed (red = stopped, green = fast), as in the paper's figures.
# Usage: gnuplot -e "csv='ring.csv'; png='ring.png'; title='Ring Road'" \
#          common/envs/traffic/plot_space_time.gp
# The CSV is what an environment writes with the option record_space_time = 1
# (columns time_s,vehicle,position_m,speed_mps,controlled).
if (!exists("csv")) csv = "space_time.csv"
if (!exists("png")) png = "space_time.png"
if (!exists("title")) title = "space-time diagram"
if (!exists("vmax")) vmax = 0
set terminal pngcairo size 900,450 font "sans,10"
set output png
set datafile separator ","
set title title noenhanced
set xlabel "time (s)"
set ylabel "position (m)"
set cblabel "speed (m/s)"
set palette defined (0 "#b30000", 0.25 "#ff4d00", 0.5 "#ffd000", 0.75 "#8fd14f", 1 "#1a9641")
if (vmax > 0) set cbrange [0:vmax]
set key off
set grid
# human vehicles coloured by speed; controlled vehicles on top in black
plot csv every ::1 using 1:($5 == 0 ? $3 : 1/0):4 with points pt 7 ps 0.25 lc palette, \
     csv every ::1 using 1:($5 == 1 ? $3 : 1/0) with points pt 7 ps 0.3 lc rgb "black"
