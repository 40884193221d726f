set terminal pngcairo size 900,540
set output 'ant-gather_lambda.png'
set title 'ant-gather: λ over time' noenhanced
set xlabel 'environment steps'
set ylabel 'λ' noenhanced
set grid
set key below noenhanced
set format x '%.1s%c'
set style fill transparent solid 0.2 noborder
plot 'data/ant-gather-cher-s0-ed1f05.lambda.dat' using 1:2 with lines dt 2 lw 2 lc 1 title 'ant-gather cher λ=0.0100 s0, diverged at step 556850', 'data/ant-gather-cher-s1-430346.lambda.dat' using 1:2 with lines dt 2 lw 2 lc 2 title 'ant-gather cher λ=0.0100 s1, diverged at step 720000'
