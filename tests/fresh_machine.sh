#!/usr/bin/env bash
# Replays the README's "Set up a fresh machine" on a real fresh machine: a minimal Debian bookworm
# root (debootstrap --variant=minbase, plus git and ca-certificates only), entered with chroot, in
# which a clone of the repository runs `bash .ci/run` and `deploy/cher quickstart`. It catches a
# package that deploy/cher forgets but this machine happens to have (issue 19: OpenGL's dev files).
# Not part of ctest: it needs root and the network and takes tens of minutes.
set -euo pipefail

usage() {
  cat <<'USAGE'
usage: tests/fresh_machine.sh [--root DIR] [--keep] [REPO]

As root: builds a minimal Debian bookworm root in DIR (default /var/tmp/cher-fresh-root, must not
exist yet), clones REPO (a git checkout; default: the one holding this script) into it, and runs
inside it, timed: deploy/cher quickstart (its install and build with the network, its training in
a private network namespace, tests/netns_run.sh, for LCM's multicast route), then bash .ci/run. Prints the packages deploy/cher
installed and the times. The mirror is the one this machine's apt uses for bookworm.

  --root DIR   where to build the root
  --keep       keep the root afterwards (default: unmount and delete it)
  -h, --help   this text
USAGE
}

root=/var/tmp/cher-fresh-root
keep=0
repo=
while [ $# -gt 0 ]; do
  case "$1" in
    -h|--help) usage; exit 0 ;;
    --root) root="${2:?--root needs a directory}"; shift 2 ;;
    --keep) keep=1; shift ;;
    -*) echo "fresh_machine: unknown option '$1'" >&2; usage >&2; exit 2 ;;
    *) [ -z "$repo" ] || { usage >&2; exit 2; }; repo="$1"; shift ;;
  esac
done
[ -n "$repo" ] || repo=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
repo=$(git -C "$repo" rev-parse --show-toplevel)

[ "$(id -u)" -eq 0 ] || { echo "fresh_machine: needs root (debootstrap, mount, chroot)" >&2; exit 2; }
case "$root" in
  /*) ;;
  *) echo "fresh_machine: --root must be an absolute path" >&2; exit 2 ;;
esac
root=${root%/}
if [ -z "$root" ]; then
  echo "fresh_machine: refusing root '/'" >&2
  exit 2
fi
if [ -e "$root" ]; then
  echo "fresh_machine: $root exists; remove it first (a fresh machine starts empty)" >&2
  exit 2
fi

# fmt SECONDS: "12m05s".
fmt() { printf '%dm%02ds' $(($1 / 60)) $(($1 % 60)); }

# mounted_under DIR: whether anything is mounted at or below DIR (rm -rf must never cross one:
# below $root/dev lies the host's /dev).
mounted_under() {
  awk -v d="$1" '$2 == d || index($2, d "/") == 1 { found = 1 } END { exit !found }' /proc/self/mounts
}

created=0
rc_setup=skipped rc_test=skipped rc_quickstart=skipped t_setup=0 t_test=0 t_quickstart=0
logs=$(mktemp -d /tmp/fresh_machine.XXXXXX)
cleanup() {
  local rc=$?
  local m
  for m in dev sys proc; do
    if mounted_under "$root/$m"; then
      umount -R "$root/$m" 2>/dev/null || umount -R -l "$root/$m" ||
        echo "fresh_machine: could not unmount $root/$m" >&2
    fi
  done
  if [ "$created" -eq 1 ] && [ "$keep" -eq 0 ]; then
    if mounted_under "$root"; then
      echo "fresh_machine: something is still mounted under $root; not deleting it" >&2
    else
      rm -rf --one-file-system "$root"
    fi
  elif [ "$created" -eq 1 ]; then
    echo "fresh_machine: kept $root (unmounted)" >&2
  fi
  rm -rf "$logs"
  exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# The mirror: whatever this machine's apt uses for bookworm itself (not -updates or -security).
# shellcheck disable=SC2016  # $(REPO_URI) is apt's placeholder, not a shell expansion
mirror=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE)' 'Identifier: Packages' 2>/dev/null |
  awk '$2 == "bookworm" { print $1; exit }')
if [ -z "$mirror" ]; then
  # No index targets (apt never configured?): read the sources files themselves.
  mirror=$(cat /etc/apt/sources.list /etc/apt/sources.list.d/*.list 2>/dev/null |
    awk '$1 == "deb" && $3 == "bookworm" { print $2; exit }')
fi
if [ -z "$mirror" ]; then
  mirror=$(cat /etc/apt/sources.list.d/*.sources 2>/dev/null | awk '/^URIs:/ { print $2; exit }')
fi
[ -n "$mirror" ] || { echo "fresh_machine: no bookworm mirror in this machine's apt sources" >&2; exit 1; }

if ! command -v debootstrap >/dev/null; then
  echo "fresh_machine: installing debootstrap" >&2
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq debootstrap >/dev/null
fi

# The commit is fixed now: others may commit to REPO while debootstrap runs.
commit=$(git -C "$repo" rev-parse HEAD)
echo "== repository: $repo at $(git -C "$repo" log -1 --format='%h %s' "$commit")"
echo "== debootstrap --variant=minbase bookworm $root (git, ca-certificates)"
created=1
t0=$SECONDS
debootstrap --variant=minbase --include=git,ca-certificates bookworm "$root" "$mirror" \
  >"$logs/debootstrap.log" 2>&1 || { tail -n 30 "$logs/debootstrap.log" >&2; exit 1; }
t_debootstrap=$((SECONDS - t0))
[ -s "$root/etc/resolv.conf" ] || cp /etc/resolv.conf "$root/etc/resolv.conf"

# rslave: unmounting the recursive binds must not propagate back to the host's /dev/pts and such.
for m in proc sys dev; do
  mount --rbind "/$m" "$root/$m"
  mount --make-rslave "$root/$m"
done

git clone -q --no-hardlinks "$repo" "$root/root/cher"
git -C "$root/root/cher" checkout -q --detach "$commit"

# in_root CMD: runs CMD with bash in the clone, in a clean login-like environment.
in_root() {
  chroot "$root" /usr/bin/env -i HOME=/root LANG=C.UTF-8 TERM=dumb \
    PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    bash -c "cd /root/cher && $1"
}
in_root "dpkg-query -W -f='\${Package}\n' | sort" >"$logs/before"

# step NAME CMD: runs CMD in the root, its output shown and kept; sets rc_NAME and t_NAME.
step() {
  local name=$1 cmd=$2 rc=0 t=$SECONDS
  echo "== $cmd"
  in_root "$cmd" 2>&1 | tee "$logs/$name.log" || rc=$?
  printf -v "t_$name" '%s' $((SECONDS - t))
  printf -v "rc_$name" '%s' "$rc"
  echo "== $cmd: exit $rc after $(fmt $((SECONDS - t)))"
}

# The quickstart first, on the fresh clone, as a newcomer meets it, in two steps: what it installs
# and builds needs the network, its training a private network namespace (where apt has none).
# The first step is exactly what the quickstart does before it trains; the second then finds the
# packages and the programs in place. Then the suite, which builds everything else.
quickstart_programs="cher-coordinator cher-learner cher-actor"
step setup "deploy/cher build $quickstart_programs"
if [ "$rc_setup" -eq 0 ]; then
  step quickstart "tests/netns_run.sh deploy/cher quickstart"
  step test "bash .ci/run"
else
  echo "== install or build failed: quickstart and test skipped"
fi

in_root "dpkg-query -W -f='\${Package}\n' | sort" >"$logs/after"
comm -13 "$logs/before" "$logs/after" >"$logs/added"

tests_line=$(grep -E 'tests passed|tests failed out of' "$logs/test.log" 2>/dev/null | tail -n 1 || true)
quickstart_line=$(grep -v '^[[:space:]]*$' "$logs/quickstart.log" 2>/dev/null | tail -n 1 || true)
asked=$(grep -h '^cher: installing ' "$logs/setup.log" 2>/dev/null | sed 's/^cher: installing //' || true)
# the quickstart's split, from the lines deploy/cher and the coordinator print
installed=$(grep -h '^cher: installed ' "$logs/setup.log" 2>/dev/null | sed 's/^cher: //' || true)
built=$(grep -h '^cher: configured and built ' "$logs/setup.log" 2>/dev/null | sed 's/^cher: configured and //' || true)
trained=$(grep -h '^finished ' "$logs/quickstart.log" 2>/dev/null | grep -oE '[0-9]+ steps in [0-9hms]+' || true)

echo
echo "== fresh machine summary (bookworm minbase + git, ca-certificates; $(nproc) cores)"
echo "commit:                   $(git -C "$root/root/cher" log -1 --format='%h %s')"
echo "debootstrap:              $(fmt "$t_debootstrap")"
echo "quickstart from clone:    $(fmt $((t_setup + t_quickstart))) (exit $rc_setup, $rc_quickstart)${quickstart_line:+: $quickstart_line}"
echo "  install:                ${installed:-nothing installed}"
echo "  build:                  ${built:-?}"
echo "  train:                  ${trained:-?}"
echo "test (bash .ci/run):      $(fmt "$t_test") (exit $rc_test)${tests_line:+: $tests_line}"
echo "deploy/cher asked for:    ${asked:-nothing}"
echo "packages added:           $(wc -l <"$logs/added") (with dependencies):"
fold -s -w 100 <<<"$(tr '\n' ' ' <"$logs/added")" | sed 's/^/  /'
[ "$rc_setup" = 0 ] && [ "$rc_test" = 0 ] && [ "$rc_quickstart" = 0 ]
