#!/usr/bin/env bash
# The fresh-machine check (issue 13): a minimal Debian 12 root filesystem from the Debian
# mirror, a clone of this repository in it, and then only what the README's quick start
# says, as a new user would: `make serve` (wait for /readyz, POST the manual's first /cubemap
# request, stop it) and `make test`. Run as root on a Debian host with network access to
# the package registries:
#
#     tools/fresh-debian.sh [DIR [serve]]   # DIR defaults to /tmp/cubeprobe-fresh
#
# With `serve`, only the make serve steps run (no make test).
#
# The clone is of this checkout's HEAD: commit first. DIR is debootstrapped unless it already
# holds an unused debootstrap (no /work in it); the debootstrap is kept as DIR.base.tar, and a
# rerun after `rm -rf DIR` starts from a copy of it. The host lends only what its registries
# need: /opt (local package indexes) read-only, pip and npm configuration, its CA
# certificates and its apt sources, and /proc, /sys and /dev for Chromium and EGL. Step
# timings go to DIR.times, the output of each step to DIR.logs/. Every mount is undone on exit.
set -euo pipefail
{  # read whole before it runs: editing the file mid-run cannot change what runs


ROOT=$(realpath -m "${1:-/tmp/cubeprobe-fresh}")
ONLY=${2:-all}
REPO=$(git -C "$(dirname "$0")/.." rev-parse --show-toplevel)
COMMON=$(realpath "$(git -C "$REPO" rev-parse --git-common-dir)")
SHARED=$(realpath -m "$REPO/../shared")  # the glTF samples tests read as ../shared/gltf
LOGS=$ROOT.logs
TIMES=$ROOT.times
mkdir -p "$LOGS"
: >"$TIMES"

step() {  # step NAME COMMAND...: run it, log its output, record its seconds and status
  local name=$1 start rc=0
  shift
  start=$(date +%s)
  echo "== $name"
  "$@" >"$LOGS/$name.log" 2>&1 || rc=$?
  printf '%-12s %5ss  exit %s\n' "$name" $(($(date +%s) - start)) "$rc" | tee -a "$TIMES"
  return "$rc"
}

BASE=$ROOT.base.tar  # the untouched debootstrap, so a rerun (rm -rf DIR) skips the download
if [ ! -f "$ROOT/etc/debian_version" ] && [ -f "$BASE" ]; then
  mkdir -p "$ROOT" && step unpack-base tar -C "$ROOT" -xpf "$BASE"
elif [ ! -f "$ROOT/etc/debian_version" ]; then
  step debootstrap debootstrap --variant=minbase bookworm "$ROOT" http://deb.debian.org/debian
  tar -C "$ROOT" -cpf "$BASE" .
elif [ -e "$ROOT/work" ]; then
  echo "$ROOT has been used already; remove it for a fresh check" >&2
  exit 1
fi

unmount_all() {  # deepest first; leaves nothing under $ROOT mounted
  findmnt -rn -o TARGET | grep -F "$ROOT/" | sort -r | while read -r target; do
    umount "$target" || umount -l "$target"
  done
}
trap unmount_all EXIT

bind_ro() {  # bind_ro SOURCE TARGET-IN-ROOT
  local target=$ROOT$2
  if [ -d "$1" ]; then mkdir -p "$target"; else mkdir -p "$(dirname "$target")" && touch "$target"; fi
  mount --bind "$1" "$target"
  mount -o remount,bind,ro "$target"
}

# What a machine on this network has configured, not what the project installs.
cp /etc/resolv.conf /etc/hosts "$ROOT/etc/"
cp /etc/apt/sources.list.d/*.sources "$ROOT/etc/apt/sources.list.d/" 2>/dev/null &&
  rm -f "$ROOT/etc/apt/sources.list"
cp /etc/apt/apt.conf.d/99* "$ROOT/etc/apt/apt.conf.d/" 2>/dev/null || true
mkdir -p "$ROOT/usr/local/share/ca-certificates" "$ROOT/etc/ssl/certs"
cp /usr/local/share/ca-certificates/* "$ROOT/usr/local/share/ca-certificates/" 2>/dev/null || true
cp /etc/ssl/certs/ca-certificates.crt "$ROOT/etc/ssl/certs/"  # until Debian's ca-certificates
# A chroot has no init: packages must not start their daemons (redis-server) on the host's
# network, as in Debian's container images.
printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"
chmod +x "$ROOT/usr/sbin/policy-rc.d"

mount -t proc proc "$ROOT/proc"
mount -t sysfs sysfs "$ROOT/sys"
mount --bind /dev "$ROOT/dev"
mount -t devpts -o newinstance,ptmxmode=0666 devpts "$ROOT/dev/pts"
mount -t tmpfs -o mode=1777 shm "$ROOT/dev/shm"
bind_ro /opt /opt
for f in /etc/pip.conf /etc/xdg/pip; do
  if [ -e "$f" ]; then bind_ro "$f" "$f"; fi
done
for f in .config/pip .npmrc; do
  if [ -e "$HOME/$f" ]; then bind_ro "$HOME/$f" "/root/$f"; fi
done
bind_ro "$COMMON" "$COMMON"  # the clone's source: this checkout and its git directory
bind_ro "$REPO" "$REPO"
if [ -d "$SHARED" ]; then bind_ro "$SHARED" /work/shared; fi

# The host's registry settings that live in its environment (CA bundle, local wheels).
ENV=(HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin LANG=C.UTF-8)
for v in PIP_FIND_LINKS PIP_DEFAULT_TIMEOUT PIP_DISABLE_PIP_VERSION_CHECK PIP_CERT SSL_CERT_FILE \
  SSL_CERT_DIR REQUESTS_CA_BUNDLE CURL_CA_BUNDLE NODE_EXTRA_CA_CERTS GIT_SSL_CAINFO \
  OPENBLAS_CORETYPE OPENBLAS_L2_SIZE; do
  if [ -n "${!v:-}" ]; then ENV+=("$v=${!v}"); fi
done
in_root() { chroot "$ROOT" /usr/bin/env -i "${ENV[@]}" bash -c "$1"; }

# A new user: git and make from apt, a clone, then the README's two commands.
step prereqs in_root 'apt-get update -qq && DEBIAN_FRONTEND=noninteractive \
  apt-get install -y -qq --no-install-recommends git make'
step clone in_root "git clone -q --no-hardlinks '$REPO' /work/cubeprobe && git -C /work/cubeprobe log --oneline -1"

# make serve in the background; ready when /readyz answers 200 (it installs first: minutes).
serve() {
  in_root 'cd /work/cubeprobe && exec setsid bash -c "echo \$\$ >/tmp/serve.pid; exec make serve"' \
    >"$LOGS/serve-server.log" 2>&1 &
  local pid=$! deadline=$(($(date +%s) + 1800))
  until in_root 'exec 3<>/dev/tcp/127.0.0.1/8000 && printf "GET /readyz HTTP/1.0\r\n\r\n" >&3 &&
    head -1 <&3 | grep -q " 200 "' 2>/dev/null; do
    kill -0 "$pid" 2>/dev/null || { echo "make serve exited"; tail -40 "$LOGS/serve-server.log"; return 1; }
    [ "$(date +%s)" -lt "$deadline" ] || { echo "not ready in 30 min"; return 1; }
    sleep 2
  done
  echo "ready: $(in_root 'curl -sS http://127.0.0.1:8000/readyz' 2>&1)"
}
stop_serve() {  # SIGTERM to the session make serve leads (make and cubeprobe serve)
  local sid
  sid=$(cat "$ROOT/tmp/serve.pid" 2>/dev/null) || return 0
  kill -TERM -- "-$sid" 2>/dev/null || return 0
  for _ in $(seq 30); do pgrep -s "$sid" >/dev/null || return 0; sleep 1; done
  kill -KILL -- "-$sid"
}
# The first curl of docs/service.md: the demo probe as a PNG, with its headers.
readme_post() {
  in_root 'cd /work/cubeprobe && curl -sS -D - -o probe.png -H "Content-Type: application/json" \
    --data @examples/demo.json http://127.0.0.1:8000/cubemap && head -c 8 probe.png | od -c | head -1'
}
rc=0
step serve serve || rc=1
[ "$rc" = 0 ] && { step readme-post readme_post || rc=1; }
stop_serve || true
if [ "$ONLY" != serve ]; then
  step make-test in_root 'cd /work/cubeprobe && nice -n 10 make test' || rc=1
  tail -3 "$LOGS/make-test.log" || true
fi
cat "$TIMES"
exit "$rc"
}
