#!/usr/bin/env bash
# The FreeCAD 1.0 test tier: document, CLI and GUI (Xvfb) tests against Debian 13's own Python
# packages (FreeCAD 1.0, Python 3.13, numpy 2.2, scipy 1.15, gmsh 4.13), then the cross-version
# tests (the same FCStd on FreeCAD 0.20.2 here and 1.0 in the root, saved by each, opened by the
# other).
#
#   tools/fc1_tests.sh                 the default subset (below; about 9 min with a cached root)
#   tools/fc1_tests.sh tests/gui ...   these pytest arguments instead of the subset (in the root)
#
# On Debian 12 the tests run in the Debian 13 root of tools/fc1_root.sh (built and cached on the
# first run, about 5 min; needs root). On a Debian 13 machine they run natively (no root) and the
# cross-version part is skipped. Tests that need the venv's pip-only libraries (libigl, cadquery,
# gerbonara, scikit-sparse, cholespy) are skipped with that reason (tests/fc1/fc1_plugin.py).
# Exit code: 0 all passed, 1 a test failed, 2 the root could not be built / bad setup.
set -uo pipefail
REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$REPO"
export DEBIAN_FRONTEND=noninteractive

# Document and CLI tests of traces, setups, checks, exports and migrations, every GUI test (each
# command, task panel and view provider under FreeCAD 1.0's Qt/Coin, with screenshots), and the
# tier's own tests. The solver tests are left out (no FreeCAD in them: the same code on numpy 2.x
# is covered by the venv tier).
DEFAULT_TESTS=(
  tests/fc1
  tests/structure
  tests/document/test_trace_objects.py
  tests/document/test_cli.py
  tests/document/test_forming_setup.py
  tests/document/test_incremental_recompute.py
  tests/document/test_migration_v0_1_0.py
  tests/document/test_damaged_fcstd.py
  tests/document/test_value_errors.py
  tests/document/test_print_layer.py
  tests/document/test_exporters.py
  tests/document/test_component_objects.py
  tests/gui/test_gui_*.py
)
if [ $# -gt 0 ]; then TESTS=("$@"); else TESTS=("${DEFAULT_TESTS[@]}"); fi
TIMEOUT="${IMOLD_FC1_TIMEOUT:-40m}"

now() { date +%s.%N; }
secs() { awk -v a="$1" -v b="$2" 'BEGIN { printf "%.1f", b - a }'; }
t0=$(now)
codename=$(. /etc/os-release 2>/dev/null && echo "${VERSION_CODENAME:-}")
# The machine's own FreeCAD major version (0 for 0.20.2; empty if FreeCAD is not installed)
fc_major=$(/usr/bin/python3 -c "import sys; sys.path.append('/usr/lib/freecad-python3/lib')
import FreeCAD; print(FreeCAD.Version()[0])" 2>/dev/null)
PYTEST=(python3 -m pytest -p no:cacheprovider -p fc1_plugin -ra)

if [ "$codename" = trixie ] || { [ -n "$fc_major" ] && [ "$fc_major" -ge 1 ] 2>/dev/null; }; then
  echo "fc1_tests: this machine ($codename) has FreeCAD $fc_major.x: the tier runs natively" >&2
  tb=$(now)
  PYTHONPATH="$REPO/tests/fc1${PYTHONPATH:+:$PYTHONPATH}" IMOLD_TIER=fc1 \
    timeout "$TIMEOUT" /usr/bin/"${PYTEST[@]}" "${TESTS[@]}" </dev/null
  rc=$?
  echo "fc1_tests: tests $(secs "$tb" "$(now)") s, exit $rc" >&2
  exit $([ $rc -eq 0 ] && echo 0 || echo 1)
fi

[ "$(id -u)" = 0 ] || { echo "fc1_tests: needs root (debootstrap, chroot, mount)" >&2; exit 2; }
bash tools/fc1_root.sh build || { echo "fc1_tests: the FreeCAD 1.0 root could not be built" >&2; exit 2; }
t1=$(now)
echo "fc1_tests: root ready in $(secs "$t0" "$t1") s ($(cat "$(bash tools/fc1_root.sh cache)/versions.txt" 2>/dev/null))" >&2

# One pytest process per test file: a crash (FreeCAD 1.0 can segfault) loses one file, not the tier
RUN_EACH='rc=0; for t in "$@"; do
  python3 -X faulthandler -m pytest -p no:cacheprovider -p fc1_plugin -ra -q "$t"; r=$?
  case $r in 0|5) ;; 1) rc=1 ;; *) rc=1; echo "fc1_tests: $t: pytest exit $r (crashed? signal $((r > 128 ? r - 128 : 0)))" >&2 ;; esac
  echo "fc1_tests: $t: exit $r" >>/tmp/fc1_summary.txt
done; exit $rc'
R="$(bash tools/fc1_root.sh path)"
rm -f "$R/tmp/fc1_summary.txt"
IMOLD_FC1_ENV="PYTHONPATH=/imold/tests/fc1 CI=${CI:-}" \
  timeout "$TIMEOUT" bash tools/fc1_root.sh run bash -c "$RUN_EACH" fc1 "${TESTS[@]}" </dev/null
rc_root=$?
t2=$(now)
cat "$R/tmp/fc1_summary.txt" >&2 2>/dev/null
echo "fc1_tests: tests in the root $(secs "$t1" "$t2") s, exit $rc_root" >&2

# Across versions, from the host (FreeCAD 0.20.2 here, 1.0 in the root)
HOST_PY=.venv/bin/python
[ -x "$HOST_PY" ] || HOST_PY=/usr/bin/python3
# required: a root that cannot be found fails these tests instead of skipping them
IMOLD_FC1_CROSS=required timeout "$TIMEOUT" "$HOST_PY" -m pytest -p no:cacheprovider -ra \
  tests/fc1/test_fc1_cross_version.py </dev/null
rc_cross=$?
t3=$(now)
echo "fc1_tests: cross-version tests $(secs "$t2" "$t3") s, exit $rc_cross" >&2
echo "fc1_tests: total $(secs "$t0" "$t3") s (root $(secs "$t0" "$t1") s, root tests $(secs "$t1" "$t2") s, cross-version $(secs "$t2" "$t3") s)" >&2
# pytest: 0 passed, 5 nothing collected (a subset that is all skipped counts as passed)
ok() { [ "$1" -eq 0 ] || [ "$1" -eq 5 ]; }
if ok $rc_root && ok $rc_cross; then exit 0; fi
exit 1
