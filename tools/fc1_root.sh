#!/usr/bin/env bash
# Build (once) and cache a Debian 13 (trixie) root with FreeCAD 1.0 for the second test tier,
# and run commands inside it with this repo bind-mounted.
#
#   tools/fc1_root.sh build            build or refresh the root (idempotent; seconds when cached)
#   tools/fc1_root.sh run CMD [ARG..]  build if needed, then run CMD in the root (cwd = the repo)
#   tools/fc1_root.sh path             print the root's folder
#   tools/fc1_root.sh scratch CMD ...  run CMD as root in a throwaway overlay of the root, with a
#                                      copy of the repo's working tree at /root/iMold (not the repo
#                                      itself, no .venv): for trying tools/install.sh on a "fresh"
#                                      Debian 13 machine; nothing it does reaches the cache
#   tools/fc1_root.sh clean            delete the cached root
#
# The mirror is read from this machine's apt sources (/etc/apt/sources.list.d/*.sources URIs:,
# else /etc/apt/sources.list deb lines); set IMOLD_FC1_MIRROR to override. The root lives outside
# the repo: $IMOLD_FC1_CACHE (default /var/cache/imold-fc1 as root, ~/.cache/imold/fc1 otherwise),
# built in a temporary folder and renamed when complete, with a stamp file recording the package
# list, so an interrupted build never leaves a half root that looks finished. /proc, /sys, /dev and
# the repo are mounted only while a command runs and are unmounted on exit, error or interrupt.
# Needs root (debootstrap, chroot, mount). Exit code: that of CMD, 2 for a setup failure.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SUITE="${IMOLD_FC1_SUITE:-trixie}"
if [ "$(id -u)" = 0 ]; then
  CACHE="${IMOLD_FC1_CACHE:-/var/cache/imold-fc1}"
else
  CACHE="${IMOLD_FC1_CACHE:-$HOME/.cache/imold/fc1}"
fi
ROOT="$CACHE/$SUITE"
REPO_IN_ROOT=/imold          # where the repo appears inside the root

# Packages: required ones must exist in the suite; optional ones are installed when they do.
# libfreetype-dev / libfontconfig-dev: Coin3D (FreeCAD's 3D view) dlopens FreeType and fontconfig
# by their unversioned names (libfreetype.so), which only the -dev packages provide; without them
# 3D text (the colour legend's labels) falls back to Coin's built-in bitmap font, whose wide
# screen-space bounding box makes View fit zoom far out (tests/gui/test_gui_workbench.py).
REQUIRED="freecad-python3 python3-numpy python3-scipy python3-pytest python3-venv xvfb xauth \
libfreetype-dev libfontconfig-dev"
OPTIONAL="python3-gmsh python3-trimesh python3-networkx python3-shapely python3-ezdxf \
python3-reportlab poppler-utils python3-matplotlib python3-yaml python3-rtree python3-lxml \
locales-all imagemagick"
STAMP="$ROOT/.imold-fc1-stamp"
STAMP_TEXT="suite=$SUITE required=$REQUIRED optional=$OPTIONAL v=2"
VENV_IN_ROOT=/opt/imold-venv     # the tier's venv: Debian 13's python3 + system site packages
FC_USER_IN_ROOT=/root/.local/share/FreeCAD

say() { echo "fc1_root: $*" >&2; }
die() { say "$*"; exit 2; }

# Run in a private mount namespace when possible: every mount made below then disappears with
# this process, even if it is killed; the traps unmount as well (for hosts without unshare).
if [ "$(id -u)" = 0 ] && [ -z "${IMOLD_FC1_NS:-}" ] && command -v unshare >/dev/null \
    && unshare -m --propagation private true 2>/dev/null; then
  export IMOLD_FC1_NS=1
  exec unshare -m --propagation private "$0" "$@"
fi

mirror() {
  if [ -n "${IMOLD_FC1_MIRROR:-}" ]; then echo "$IMOLD_FC1_MIRROR"; return; fi
  local uri
  # deb822 sources: the first URIs: line whose entry is not the security archive
  uri=$(awk 'BEGIN{IGNORECASE=1} /^URIs:/ {for (i = 2; i <= NF; i++) if ($i !~ /security/) {print $i; exit}}' \
        /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
  if [ -z "$uri" ] && [ -f /etc/apt/sources.list ]; then
    uri=$(awk '$1 == "deb" {for (i = 2; i <= NF; i++) if ($i ~ /^[a-z]+:\/\//) {if ($i !~ /security/) {print $i; exit} else break}}' \
          /etc/apt/sources.list || true)
  fi
  [ -n "$uri" ] || die "no apt mirror found in /etc/apt/sources.list.d/*.sources or /etc/apt/sources.list (set IMOLD_FC1_MIRROR)"
  echo "${uri%/}"
}

# --- mounts ------------------------------------------------------------------------------
MOUNTED=()
umount_all() {
  local i
  for ((i = ${#MOUNTED[@]} - 1; i >= 0; i--)); do
    umount -l "${MOUNTED[$i]}" 2>/dev/null || say "could not unmount ${MOUNTED[$i]}"
  done
  MOUNTED=()
}
trap umount_all EXIT
trap 'umount_all; exit 130' INT
trap 'umount_all; exit 143' TERM

mount_in() {  # mount_in ROOTDIR: /proc /sys /dev /dev/pts (+ the repo with $2=repo)
  local r="$1"
  mountpoint -q "$r/proc" || { mount -t proc proc "$r/proc" && MOUNTED+=("$r/proc"); } \
    || die "cannot mount /proc in $r: this machine does not allow mounts (a container without CAP_SYS_ADMIN?), so it cannot run a chroot"
  mountpoint -q "$r/sys" || { mount --rbind /sys "$r/sys" && mount --make-rslave "$r/sys" && MOUNTED+=("$r/sys"); }
  mountpoint -q "$r/dev" || { mount --rbind /dev "$r/dev" && mount --make-rslave "$r/dev" && MOUNTED+=("$r/dev"); }
  if [ "${2:-}" = repo ]; then
    mkdir -p "$r$REPO_IN_ROOT"
    mountpoint -q "$r$REPO_IN_ROOT" || { mount --bind "$REPO" "$r$REPO_IN_ROOT" && MOUNTED+=("$r$REPO_IN_ROOT"); }
    # Inside the root the repo's .venv is Debian 13's venv and tests/out is the root's own
    # (outside the repo: a host test run at the same time keeps its outputs)
    if [ -d "$REPO/.venv" ] && [ -x "$r$VENV_IN_ROOT/bin/python" ]; then
      mount --bind "$r$VENV_IN_ROOT" "$r$REPO_IN_ROOT/.venv" && MOUNTED+=("$r$REPO_IN_ROOT/.venv")
    fi
    if [ -d "$REPO/tests/out" ]; then
      mkdir -p "$CACHE/tests-out"
      mount --bind "$CACHE/tests-out" "$r$REPO_IN_ROOT/tests/out" && MOUNTED+=("$r$REPO_IN_ROOT/tests/out")
    fi
  fi
}

# --- build ---------------------------------------------------------------------------------
build() {
  [ "$(id -u)" = 0 ] || die "building the root needs root (debootstrap, chroot, mount)"
  if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$STAMP_TEXT" ]; then
    return 0
  fi
  [ -f /etc/debian_version ] && command -v apt-get >/dev/null \
    || die "this machine is not Debian (no apt-get): the root is made with Debian's debootstrap"
  command -v debootstrap >/dev/null || {
    say "installing debootstrap (apt-get)"
    # a fresh machine may have no package lists yet: update once if the first try fails
    local apt=(env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600)
    "${apt[@]}" install -y --no-install-recommends debootstrap >&2 \
      || { "${apt[@]}" update >&2 && "${apt[@]}" install -y --no-install-recommends debootstrap >&2; } \
      || die "apt-get install debootstrap failed"
  }
  local url t0 t1 t2 tmp
  url=$(mirror)
  mkdir -p "$CACHE"
  # one builder at a time; a second caller waits, then finds the stamp
  exec 9>"$CACHE/.lock"
  flock 9
  if [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$STAMP_TEXT" ]; then
    exec 9>&-; return 0
  fi
  t0=$(date +%s)
  if [ ! -x "$ROOT/usr/bin/apt-get" ]; then
    tmp="$CACHE/.$SUITE.partial"
    rm -rf --one-file-system "$tmp"
    say "debootstrap --variant=minbase $SUITE from $url into $ROOT"
    debootstrap --variant=minbase "$SUITE" "$tmp" "$url" >"$CACHE/debootstrap.log" 2>&1 \
      || { tail -20 "$CACHE/debootstrap.log" >&2; die "debootstrap failed (log: $CACHE/debootstrap.log)"; }
    echo "deb $url $SUITE main" >"$tmp/etc/apt/sources.list"
    mv "$tmp" "$ROOT"
  fi
  t1=$(date +%s)
  cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf" 2>/dev/null || true
  # No daemons in the root (postinst scripts may try to start some)
  printf '#!/bin/sh\nexit 101\n' >"$ROOT/usr/sbin/policy-rc.d"; chmod +x "$ROOT/usr/sbin/policy-rc.d"
  mount_in "$ROOT"
  local ch="chroot $ROOT env DEBIAN_FRONTEND=noninteractive LC_ALL=C"
  $ch apt-get update >"$CACHE/apt.log" 2>&1 || { tail -20 "$CACHE/apt.log" >&2; die "apt-get update in the root failed"; }
  local pkgs="$REQUIRED" p missing=""
  for p in $REQUIRED; do
    $ch apt-cache show "$p" >/dev/null 2>&1 || missing="$missing $p"
  done
  [ -z "$missing" ] || die "packages not in $SUITE:$missing"
  for p in $OPTIONAL; do
    if $ch apt-cache show "$p" >/dev/null 2>&1; then pkgs="$pkgs $p"; else say "not in $SUITE (skipped): $p"; fi
  done
  say "apt-get install (in the root):$(echo " $pkgs" | tr -s ' ')"
  # shellcheck disable=SC2086
  $ch apt-get install -y --no-install-recommends $pkgs >>"$CACHE/apt.log" 2>&1 \
    || { tail -30 "$CACHE/apt.log" >&2; die "apt-get install in the root failed (log: $CACHE/apt.log)"; }
  $ch apt-get clean >/dev/null 2>&1 || true
  # A venv over Debian 13's packages (no pip installs): bind-mounted at the repo's .venv while
  # a command runs, so tests that start .venv/bin/python get Debian 13's interpreter.
  rm -rf "$ROOT$VENV_IN_ROOT"
  $ch /usr/bin/python3 -m venv --system-site-packages --without-pip "$VENV_IN_ROOT" \
    || die "python3 -m venv in the root failed"
  # The workbench as a FreeCAD 1.0 user addon (the repo appears at $REPO_IN_ROOT)
  mkdir -p "$ROOT$FC_USER_IN_ROOT/Mod"
  ln -sfn "$REPO_IN_ROOT" "$ROOT$FC_USER_IN_ROOT/Mod/iMold"
  umount_all
  t2=$(date +%s)
  $0 _versions >"$CACHE/versions.txt" 2>/dev/null || true
  echo "$STAMP_TEXT" >"$STAMP"
  exec 9>&-
  say "root ready: debootstrap $((t1 - t0)) s, packages $((t2 - t1)) s; $(du -sh --one-file-system "$ROOT" 2>/dev/null | cut -f1)"
}

run_in() {
  build
  mount_in "$ROOT" repo
  cp -L /etc/resolv.conf "$ROOT/etc/resolv.conf" 2>/dev/null || true
  local rc=0
  chroot "$ROOT" /usr/bin/env -i \
    HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 LC_ALL=C.UTF-8 TERM="${TERM:-dumb}" CI="${CI:-}" \
    IMOLD_TIER=fc1 IMOLD_REPO_OUTSIDE="$REPO" PYTHONPYCACHEPREFIX=/var/cache/imold-pycache \
    ${IMOLD_FC1_ENV:-} \
    /bin/bash -c 'cd "$0" && exec "$@"' "$REPO_IN_ROOT" "$@" || rc=$?
  umount_all
  return $rc
}

scratch() {
  build
  local t rc=0
  t=$(mktemp -d "${TMPDIR:-/tmp}/imold-fc1-scratch.XXXXXX")
  mkdir -p "$t/upper" "$t/work" "$t/merged"
  mount -t overlay overlay -o "lowerdir=$ROOT,upperdir=$t/upper,workdir=$t/work" "$t/merged" \
    || die "cannot mount an overlay of the root (no overlayfs?)"
  MOUNTED+=("$t/merged")
  # What a new user has: no addon link, no tier venv; the working tree as files of its own
  rm -rf "$t/merged$FC_USER_IN_ROOT" "$t/merged$VENV_IN_ROOT"
  mkdir -p "$t/merged/root/iMold"
  (cd "$REPO" && git ls-files -co --exclude-standard -z \
     | tar --null --ignore-failed-read -T - -cf - 2>/dev/null) | tar -xf - -C "$t/merged/root/iMold" \
    || die "copying the working tree into the scratch root failed"
  mount_in "$t/merged"
  cp -L /etc/resolv.conf "$t/merged/etc/resolv.conf" 2>/dev/null || true
  # The host's CA bundle too, so pip in the root trusts what the host trusts (e.g. an HTTPS proxy)
  cp -L /etc/ssl/certs/ca-certificates.crt "$t/merged/etc/ssl/certs/ca-certificates.crt" 2>/dev/null || true
  say "scratch root $t/merged (overlay; the cached root is not changed)"
  chroot "$t/merged" /usr/bin/env -i \
    HOME=/root PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
    LANG=C.UTF-8 LC_ALL=C.UTF-8 TERM="${TERM:-dumb}" ${IMOLD_FC1_ENV:-} \
    /bin/bash -c 'cd /root/iMold && exec "$@"' scratch "$@" || rc=$?
  umount_all
  if [ -n "${IMOLD_FC1_KEEP_SCRATCH:-}" ]; then
    say "kept the scratch changes in $t/upper"
  else
    rm -rf --one-file-system "$t"
  fi
  return $rc
}

case "${1:-build}" in
  build) build ;;
  run) shift; [ $# -gt 0 ] || die "usage: $0 run CMD [ARG...]"; run_in "$@" ;;
  scratch) shift; [ $# -gt 0 ] || die "usage: $0 scratch CMD [ARG...]"; scratch "$@" ;;
  path) echo "$ROOT" ;;
  cache) echo "$CACHE" ;;
  clean) umount_all; rm -rf --one-file-system "$ROOT" "$CACHE/.$SUITE.partial" ;;
  _versions)
    mount_in "$ROOT"
    chroot "$ROOT" /usr/bin/python3 -c '
import sys; sys.path.append("/usr/lib/freecad-python3/lib")
import FreeCAD, numpy, scipy, Part
print("FreeCAD", ".".join(FreeCAD.Version()[:3]), "Python", sys.version.split()[0],
      "numpy", numpy.__version__, "scipy", scipy.__version__, "OCCT", Part.OCC_VERSION)'
    ;;
  *) die "usage: $0 build|run CMD...|scratch CMD...|path|cache|clean" ;;
esac
