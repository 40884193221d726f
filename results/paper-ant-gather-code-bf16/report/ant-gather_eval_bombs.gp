set terminal pngcairo size 900,540
set output 'ant-gather_eval_bombs.png'
set title 'ant-gather: evaluation bombs' noenhanced
set xlabel 'environment steps'
set ylabel 'bombs' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ant-gather_cher_0.0100_bf16.bombs.dat' using 1:5:6 with filledcurves lc 1 notitle, 'data/ant-gather_cher_0.0100_bf16.bombs.dat' using 1:2 with linespoints lw 2 pt 7 ps 0.5 lc 1 title 'ant-gather cher λ=0.0100 bf16', 'data/ant-gather-cher-s0-629ef9.bombs.dat' using 1:2 with lines dt 2 lw 2 lc 2 title 'ant-gather cher λ=0.0100 bf16 s0, diverged at step 591700', 'data/ant-gather-cher-s2-57bab6.bombs.dat' using 1:2 with lines dt 2 lw 2 lc 3 title 'ant-gather cher λ=0.0100 bf16 s2, diverged at step 978850'
