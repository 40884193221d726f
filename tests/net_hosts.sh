#!/bin/bash
# A small LAN on this one machine, for running cher as on several hosts (docs/CLUSTER.md, ttl=1).
#
#   tests/net_hosts.sh [--timeout S] [--allow-no-hosts] -- COMMAND [ARG...]
#
# Builds three hosts, network namespaces named <prefix>-learner, <prefix>-actor-a and
# <prefix>-actor-b (the prefix holds this script's pid, so concurrent runs never collide), each
# with loopback up and an eth0 (10.77.0.1, .2, .3 /24) whose veth peer is a port of one Linux
# bridge, the switch, in a namespace of its own. The bridge's multicast snooping is off, so
# multicast floods every port as on a switch without IGMP snooping; each host routes
# 224.0.0.0/4 via its eth0. A probe then checks that a ttl=1 datagram from the learner host
# reaches both actor hosts and one from actor-a reaches the learner (python3, when there is one).
#
# Then COMMAND runs, with these in its environment:
#   CHER_HOST_LEARNER, CHER_HOST_ACTOR_A, CHER_HOST_ACTOR_B   the hosts' namespace names
#   CHER_HOST_SWITCH                                         the switch's namespace name
# and starts programs on a host with `ip netns exec "$CHER_HOST_ACTOR_A" PROGRAM ...`.
# COMMAND itself runs on no host: in a network namespace of its own holding only a loopback
# that is down, so nothing it forgets to place reaches any network.
#
# Everything is private. The script first re-executes itself under `unshare --net --mount`: the
# switch, the hosts and their links live only in namespaces made here, and the hosts' names are
# bind mounts on a tmpfs over /run/netns that only this mount namespace sees. No interface, route
# or address of the machine's own network is touched, and nothing is addressed outside 10.77.0.0/24
# and multicast with ttl=1 on the private bridge.
#
# Teardown: on exit, on SIGINT, SIGTERM and SIGHUP, and after --timeout seconds (default 300;
# then exit 124), COMMAND's process group gets SIGTERM, then SIGKILL 3 s later; whatever still
# runs on a host is killed, and the namespaces are deleted. Even a SIGKILL of this script leaks
# nothing lasting: the hosts' names die with its mount namespace, and the hosts with their last
# process.
#
# Exit status: COMMAND's; 124 on the timeout; 2 for a usage error; 77 where the hosts cannot be
# made here (no root, namespaces not permitted, no veth or bridge), saying why on stderr. With
# --allow-no-hosts COMMAND runs even then, with CHER_HOSTS_UNAVAILABLE holding the reason instead
# of the hosts' names, so a test can report the skip itself (tests/integration/multi_host_test.cc).
set -u

usage() {
  sed -n '4p' "$0" | sed 's/^# */usage: /' >&2
  exit 2
}

timeout_s=300
allow_no_hosts=0
inner=0
while [ $# -gt 0 ]; do
  case "$1" in
    --timeout) [ $# -ge 2 ] || usage; timeout_s=$2; shift 2 ;;
    --allow-no-hosts) allow_no_hosts=1; shift ;;
    --in-private-namespaces) inner=1; shift ;;  # set by the re-execution below
    --) shift; break ;;
    *) usage ;;
  esac
done
[ $# -gt 0 ] || usage
case "$timeout_s" in '' | *[!0-9]*) echo "net_hosts.sh: --timeout wants whole seconds" >&2; exit 2 ;; esac

# the hosts cannot be made: say why, and run COMMAND without them only when asked to
no_hosts() {
  local reason=$1
  shift
  echo "net_hosts.sh: cannot make the hosts: $reason" >&2
  [ "$allow_no_hosts" = 1 ] || exit 77
  CHER_HOSTS_UNAVAILABLE="$reason" exec "$@"
}

if [ "$inner" = 0 ]; then
  flags=(--timeout "$timeout_s")
  [ "$allow_no_hosts" = 1 ] && flags+=(--allow-no-hosts)
  if ! why=$(unshare --net --mount true 2>&1); then
    no_hosts "unshare --net --mount is not permitted here (${why:-no reason given})" "$@"
  fi
  exec unshare --net --mount --propagation private -- "$0" --in-private-namespaces \
    "${flags[@]}" -- "$@"
fi

prefix="cher$$"
switch="$prefix-switch"
hosts=(learner actor-a actor-b)
command_pid=""
watchdog_pid=""

# every process still on a host is killed, then the namespaces go (the switch's last: deleting
# it destroys the bridge and every veth pair)
teardown() {
  trap - EXIT INT TERM HUP
  [ -n "$watchdog_pid" ] && kill "$watchdog_pid" 2>/dev/null
  # the whole group: what COMMAND left running in the background too
  if [ -n "$command_pid" ] && kill -TERM -- "-$command_pid" 2>/dev/null; then
    for _ in 1 2 3 4 5 6; do
      kill -0 -- "-$command_pid" 2>/dev/null || break
      sleep 0.5
    done
    kill -KILL -- "-$command_pid" 2>/dev/null
  fi
  for host in "${hosts[@]}" switch; do
    ns="$prefix-$host"
    [ -e "/run/netns/$ns" ] || continue
    pids=$(ip netns pids "$ns" 2>/dev/null)
    [ -n "$pids" ] && kill -KILL $pids 2>/dev/null
    ip netns delete "$ns" 2>/dev/null
  done
}

# the hosts' names live on a tmpfs only this mount namespace sees
mkdir -p /run/netns 2>/dev/null && mount -t tmpfs -o size=64k,mode=0755 cher-netns /run/netns ||
  no_hosts "cannot mount a private /run/netns (root is needed)" "$@"
trap teardown EXIT
trap 'teardown; exit 130' INT
trap 'teardown; exit 143' TERM
trap 'teardown; exit 129' HUP

# one step of the setup; a failure names the step and ends the script
step() {
  local out
  if ! out=$("$@" 2>&1); then
    teardown
    no_hosts "'$*' failed: $out" "${command[@]}"
  fi
}
command=("$@")

step ip netns add "$switch"
step ip -n "$switch" link add br0 type bridge mcast_snooping 0 stp_state 0
step ip -n "$switch" link set br0 up
address=1
for host in "${hosts[@]}"; do
  ns="$prefix-$host"
  step ip netns add "$ns"
  step ip -n "$ns" link set lo up
  # the host's end is eth0, the switch's end is named after the host (15 characters at most)
  step ip -n "$switch" link add "p-$host" type veth peer name eth0 netns "$ns"
  step ip -n "$switch" link set "p-$host" master br0 up
  step ip -n "$ns" addr add "10.77.0.$address/24" dev eth0
  step ip -n "$ns" link set eth0 up multicast on
  step ip -n "$ns" route add 224.0.0.0/4 dev eth0
  address=$((address + 1))
done

export CHER_HOST_SWITCH="$switch"
export CHER_HOST_LEARNER="$prefix-learner"
export CHER_HOST_ACTOR_A="$prefix-actor-a"
export CHER_HOST_ACTOR_B="$prefix-actor-b"

# the probe: a ttl=1 datagram from one host heard on another, across the bridge. The receiver
# has joined the group before the sender's first datagram; the sender repeats until it is heard.
probe() {
  local from=$1 to=$2 heard
  heard=$(timeout 5 ip netns exec "$to" python3 -c '
import socket, struct, sys
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("", 7450))
s.setsockopt(socket.IPPROTO_IP, socket.IP_ADD_MEMBERSHIP,
             struct.pack("4s4s", socket.inet_aton("239.255.74.50"), socket.inet_aton("0.0.0.0")))
print("ready", flush=True)
print(s.recvfrom(64)[1][0], flush=True)
' | {
    read -r ready
    ip netns exec "$from" python3 -c '
import socket, time
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.setsockopt(socket.IPPROTO_IP, socket.IP_MULTICAST_TTL, 1)
for _ in range(40):
    s.sendto(b"cher net_hosts probe", ("239.255.74.50", 7450))
    time.sleep(0.1)
' >/dev/null 2>&1 &
    read -r source
    kill $! 2>/dev/null
    echo "$source"
  })
  case "$heard" in
    10.77.0.*) ;;
    *)
      teardown
      echo "net_hosts.sh: a ttl=1 multicast datagram from $from did not reach $to" >&2
      exit 1
      ;;
  esac
}
if command -v python3 >/dev/null 2>&1; then
  probe "$CHER_HOST_LEARNER" "$CHER_HOST_ACTOR_A"
  probe "$CHER_HOST_LEARNER" "$CHER_HOST_ACTOR_B"
  probe "$CHER_HOST_ACTOR_A" "$CHER_HOST_LEARNER"
fi

# COMMAND in a process group of its own (job control), so the teardown reaches all of it
set -m
"${command[@]}" &
command_pid=$!
set +m
sleep "$timeout_s" &
watchdog_pid=$!
finished=""
wait -n -p finished "$command_pid" "$watchdog_pid"
status=$?
if [ "$finished" = "$watchdog_pid" ]; then
  watchdog_pid=""
  echo "net_hosts.sh: COMMAND ran past --timeout $timeout_s s; stopping it" >&2
  teardown
  exit 124
fi
teardown
exit "$status"
