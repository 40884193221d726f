set terminal pngcairo size 900,540
set output 'ant-four-rooms_train_return.png'
set title 'ant-four-rooms: training return (mean of last 100 episodes)' noenhanced
set xlabel 'environment steps'
set ylabel 'return_mean100' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ant-four-rooms_cher_0.0050.return_mean100.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/ant-four-rooms_cher_0.0050.return_mean100.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'ant-four-rooms cher λ=0.0050 (3 seeds)', 'data/ant-four-rooms_hrl.return_mean100.dat' using 1:5:6 with filledcurves lc 2 notitle, 'data/ant-four-rooms_hrl.return_mean100.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 2 title 'ant-four-rooms hrl (3 seeds)'
