#!/bin/sh
# Runs a command inside a private network namespace whose loopback carries multicast, so the LCM
# traffic of a test never leaves it (and concurrent tests never hear each other).
exec unshare -n sh -c 'ip link set lo up multicast on && ip route add 224.0.0.0/4 dev lo && exec "$@"' netns "$@"
