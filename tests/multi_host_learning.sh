#!/bin/bash
# The quickstart's training spread over hosts as docs/CLUSTER.md says, on the LAN of network
# namespaces that tests/net_hosts.sh builds on this machine: CHER on point-maze with the shipped
# configs/point-maze-cher.toml, ending once an evaluation reaches success 0.8 (the quickstart's
# target, here eval.stop_success), over LCM multicast with ttl=1.
#
#   tests/multi_host_learning.sh [--out DIR] [--timeout S] [--loss PERCENT] [BUILD_DIR]  (as root)
#
# The learner host runs `cher-coordinator train --actors 1` (its learner, training actor 0 and
# the eval actor); once its learner runs, each actor host takes its own copy of the run's
# resolved config.toml, as scp would bring it, and starts one more training actor with
# `cher-coordinator actors` (id 1 on actor-a, id 2 on actor-b).
#
# Prints the run directory, the final evaluation (eval.csv's last rows, summary.json's
# final_eval), the chunks each actor delivered and lost (transport.csv) and each command's exit
# status; exits 0 when train and both actor hosts exit 0. The run directory stays under DIR
# (default: runs); --timeout (default 1800 s) bounds the whole run (tests/net_hosts.sh's).
#
# --loss PERCENT (a whole number, 0-100) loses datagrams in the network: before the run starts, a
# rule in the bridge's forward chain in the switch namespace (nftables family bridge, `numgen
# random mod 100 lt PERCENT drop`) drops PERCENT % of the frames crossing the switch, each copy
# of a flooded multicast frame on its own. So what goes between hosts is lost: every remote
# actor's chunks, and the learner's weights, credit, heartbeats and stop to the remote actors. A
# datagram larger than one frame (a ~60 KB weights fragment: about 41 frames; a chunk: several)
# travels as IP fragments, and is lost whole when any one is. What stays on the learner host
# (training actor 0 and the eval actor, so the evaluations themselves) never crosses the bridge
# and is not affected. --loss 0 adds the rule dropping nothing (its counters still count). The
# script then prints, after the rest: the injected loss and the frames the rule saw and dropped,
# the chunks counted lost against the remote actors (transport.csv's lost over chunks + lost for
# actors 1 and 2), the steps and wall time to the run's end, its final evaluation's success and
# return, and each command's exit status. Without --loss no rule is added.
set -eu

repo=$(cd "$(dirname "$0")/.." && pwd)
out=runs
timeout_s=1800
loss=""
build=""
while [ $# -gt 0 ]; do
  case "$1" in
    --out) out=$2; shift 2 ;;
    --timeout) timeout_s=$2; shift 2 ;;
    --loss) [ $# -ge 2 ] || { echo "multi_host_learning.sh: --loss wants a percentage" >&2; exit 2; }
      loss=$2; shift 2 ;;
    -h | --help) sed -n '2,31p' "$0"; exit 0 ;;
    -*) echo "multi_host_learning.sh: unknown option $1" >&2; exit 2 ;;
    *) build=$1; shift ;;
  esac
done
case "$loss" in
  '') ;;
  *[!0-9]* | ????*) echo "multi_host_learning.sh: --loss wants a whole percentage 0-100" >&2; exit 2 ;;
  *) [ "$loss" -le 100 ] || { echo "multi_host_learning.sh: --loss wants 0-100" >&2; exit 2; }
     loss=$((10#$loss)) ;;
esac
bin=$(cd "${build:-$repo/build}/bin" && pwd)
for program in cher-coordinator cher-learner cher-actor; do
  [ -x "$bin/$program" ] || { echo "multi_host_learning.sh: no $bin/$program; build it first" >&2; exit 2; }
done
mkdir -p "$out"
out=$(cd "$out" && pwd)

work=$(mktemp -d /tmp/cher-multi-host.XXXXXX)
trap 'rm -rf "$work"' EXIT
export CHER_MH_BIN=$bin CHER_MH_OUT=$out CHER_MH_WORK=$work CHER_MH_LOSS=$loss

# what runs on the LAN (tests/net_hosts.sh names the hosts' namespaces in the environment)
cat >"$work/run.sh" <<'RUN'
#!/bin/bash
set -u
bin=$CHER_MH_BIN out=$CHER_MH_OUT work=$CHER_MH_WORK loss=$CHER_MH_LOSS
url='udpm://239.255.76.67:7667?ttl=1&recv_buf_size=8388608'
# the loss, in the switch: every frame the bridge forwards is counted, PERCENT % of them dropped
if [ -n "$loss" ]; then
  in_switch=(ip netns exec "$CHER_HOST_SWITCH" nft)
  if ! { "${in_switch[@]}" add table bridge cher_loss &&
    "${in_switch[@]}" add chain bridge cher_loss forward '{ type filter hook forward priority 0; }' &&
    "${in_switch[@]}" add rule bridge cher_loss forward counter &&
    "${in_switch[@]}" add rule bridge cher_loss forward numgen random mod 100 lt "$loss" counter drop
  }; then
    echo "multi_host_learning.sh: nft could not add the loss rule in the switch" >&2
    exit 1
  fi
  echo "multi_host_learning.sh: the switch drops $loss % of the frames it forwards:"
  "${in_switch[@]}" list chain bridge cher_loss forward | grep -E 'counter|numgen'
fi
start=$(date +%s)
ip netns exec "$CHER_HOST_LEARNER" "$bin/cher-coordinator" train --env point-maze --algo cher \
  --actors 1 --out "$out" --set "run.lcm_url=\"$url\"" --set eval.enabled=true \
  --set eval.stop_success=0.8 >"$work/train.out" 2>"$work/train.err" &
train=$!
# the run directory (train prints it first) once its learner writes progress
run_dir=""
for _ in $(seq 600); do
  run_dir=$(grep -m1 "^$out/" "$work/train.out" 2>/dev/null || true)
  [ -n "$run_dir" ] && [ -s "$run_dir/progress.csv" ] && break
  kill -0 "$train" 2>/dev/null || break
  sleep 0.2
done
if [ -z "$run_dir" ] || [ ! -s "$run_dir/progress.csv" ]; then
  cat "$work/train.err" >&2
  echo "multi_host_learning.sh: the run did not start" >&2
  exit 1
fi
pids=()
for host in a b; do
  if [ "$host" = a ]; then ns=$CHER_HOST_ACTOR_A id=1; else ns=$CHER_HOST_ACTOR_B id=2; fi
  cp "$run_dir/config.toml" "$work/actor-$host.toml"
  ip netns exec "$ns" "$bin/cher-coordinator" actors --config "$work/actor-$host.toml" \
    --ids "$id" --logs "$work/logs-$host" 2>"$work/actors-$host.err" &
  pids+=($!)
done
wait "$train"; train_status=$?
wait "${pids[0]}"; a_status=$?
wait "${pids[1]}"; b_status=$?
tail -2 "$work/train.err"
for host in a b; do echo "actor-$host: $(tail -1 "$work/actors-$host.err")"; done
elapsed=$(($(date +%s) - start))
echo "multi_host_learning.sh: train exit $train_status, actors on actor-a exit $a_status," \
  "on actor-b exit $b_status, after $elapsed s"
echo "$train_status $a_status $b_status $elapsed" >"$work/statuses"
if [ -n "$loss" ]; then
  # frames forwarded (first rule) and dropped (second), before the switch goes
  ip netns exec "$CHER_HOST_SWITCH" nft list chain bridge cher_loss forward |
    sed -n 's/.*counter packets \([0-9]*\).*/\1/p' | tr '\n' ' ' >"$work/frames"
  echo >>"$work/frames"
fi
[ "$train_status" -eq 0 ] && [ "$a_status" -eq 0 ] && [ "$b_status" -eq 0 ]
RUN
chmod +x "$work/run.sh"

set +e
"$repo/tests/net_hosts.sh" --timeout "$timeout_s" -- "$work/run.sh"
status=$?
set -e

run_dir=$(grep -m1 "^$out/" "$work/train.out" 2>/dev/null || true)
if [ -z "$run_dir" ] || [ ! -d "$run_dir" ]; then
  echo "multi_host_learning.sh: no run directory (exit $status)" >&2
  exit "$status"
fi
echo "run directory: $run_dir"
grep '^lcm_url' "$run_dir/config.toml"
echo "--- eval.csv (last rows)"
head -1 "$run_dir/eval.csv"
tail -3 "$run_dir/eval.csv"
echo "--- summary.json"
python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
for key in ("stop_reason", "steps", "wall_s", "final_eval"):
    print(key + ":", json.dumps(s.get(key)))
' "$run_dir/summary.json" 2>/dev/null || cat "$run_dir/summary.json"
echo "--- transport.csv: chunks and lost per actor (0 on the learner host, 1 and 2 remote)"
awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
         $1 != "unattributed" { print "actor " $1 ": chunks " $col["chunks"] ", lost " $col["lost"] }' \
  "$run_dir/transport.csv"
if [ -n "$loss" ]; then
  echo "--- loss"
  read -r train_status a_status b_status elapsed <"$work/statuses" 2>/dev/null ||
    train_status=? a_status=? b_status=? elapsed=?
  read -r frames dropped <"$work/frames" 2>/dev/null || frames=? dropped=?
  echo "injected: $loss % of the frames crossing the switch (the rule saw $frames, dropped $dropped)"
  awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) col[$i] = i; next }
           $1 == "1" || $1 == "2" {
             chunks += $col["chunks"]; lost += $col["lost"]; late += $col["late"]
             rows++; stale += $col["staleness"]
             if ($col["last_version"] > last) last = $col["last_version"]
           }
           END {
             share = chunks + lost > 0 ? 100 * lost / (chunks + lost) : 0
             printf "remote actors 1 and 2: %d of %d chunks counted lost (%.1f %%), %d late;" \
               " over %d incarnation rows, mean staleness %.2f versions, newest version acted on %d\n",
               lost, chunks + lost, share, late, rows, rows ? stale / rows : 0, last
           }' "$run_dir/transport.csv"
  python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
e = s.get("final_eval") or {}
wall = s.get("wall_s")
print("run end: %s steps (of %s), learner wall %s s; stop: %s" % (
    s.get("steps"), s.get("target_steps"), "%.0f" % wall if wall is not None else "?",
    s.get("stop_reason")))
print("final evaluation: success %s, return %s (at %s steps, %s episodes)" % (
    e.get("success_rate"), e.get("average_return"), e.get("steps"), e.get("episodes")))
' "$run_dir/summary.json" 2>/dev/null || echo "run end: summary.json unreadable"
  # what each remote actor says at its exit: the weights versions it completed and dropped
  for host in a b; do
    id=1; [ "$host" = b ] && id=2
    echo "actor-$host: $(grep -h 'exit' "$work/logs-$host/actor-$id.log" 2>/dev/null | tail -1)"
  done
  # the learner's own word on why it ended (summary.json's stop_reason is the coordinator's)
  grep -m1 'finishing:' "$run_dir/logs/learner.log" 2>/dev/null || true
  echo "exit statuses: train $train_status, actors on actor-a $a_status, on actor-b $b_status," \
    "net_hosts.sh $status (run.sh timed $elapsed s)"
fi
exit "$status"
