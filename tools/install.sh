#!/usr/bin/env bash
# iMold installer for Debian 12 (FreeCAD 0.20.2, Python 3.11) and Debian 13 (FreeCAD 1.0,
# Python 3.13): the same package names on both. Idempotent: each step checks first and only does what is missing,
# so a second run takes a second or two. Run from anywhere; as root, or as a user with sudo.
#
#   bash tools/install.sh            install / check everything
#   bash tools/install.sh demo|test  ... then run `make demo|test` (for machines without make)
#
# Steps: 1. apt packages (FreeCAD and friends)  2. venv .venv from /usr/bin/python3 with
# --system-site-packages  3. pip install -r requirements.txt  4. packages for FreeCAD's own
# interpreter (AdditionalPythonPackages: trimesh, networkx, cholespy)  5. link the repo into
# FreeCAD's user Mod folder. The user folders are FreeCAD's own answer (getUserAppDataDir():
# ~/.local/share/FreeCAD/ on 0.20 and 1.0, versioned from 1.1); FreeCAD >= 1.0 looks for pip
# packages in AdditionalPythonPackages/py<major><minor> first, 0.20 only in AdditionalPythonPackages.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$REPO/.venv"
# python3-shapely / python3-ezdxf / python3-reportlab: the print layers and their DXF and PDF
# exporters inside FreeCAD's own interpreter (compiled or numpy-bound, so from apt, not pip);
# poppler-utils: pdftoppm / pdftotext, which the tests use to rasterise and read the PDF proof.
# build-essential, python3-dev, libsuitesparse-dev: scikit-sparse is built from source.
# libfreetype-dev, libfontconfig-dev: Coin3D (FreeCAD's 3D view) loads FreeType and fontconfig by
# their unversioned names (libfreetype.so), which only these provide; without them 3D text (the
# colour legends) falls back to Coin's bitmap font and View fit zooms far out.
APT_PKGS=(freecad-python3 python3-numpy python3-scipy python3-venv python3-pip xvfb python3-gmsh
          imagemagick python3-ezdxf python3-shapely python3-reportlab poppler-utils make xauth
          libsuitesparse-dev build-essential python3-dev libfreetype-dev libfontconfig-dev)

log() { printf 'install: %s\n' "$*"; }

# 1. apt --------------------------------------------------------------------------------------
missing=()
for p in "${APT_PKGS[@]}"; do
    status="$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)"
    [ "$status" = "install ok installed" ] || missing+=("$p")
done
if ((${#missing[@]})); then
    log "apt packages missing: ${missing[*]}"
    SUDO=()
    if [ "$(id -u)" -ne 0 ]; then
        command -v sudo >/dev/null || { echo "install: need root (or sudo) to apt-get install ${missing[*]}" >&2; exit 1; }
        SUDO=(sudo)
    fi
    # Lock timeout: another apt run (e.g. CI's chroot build installing debootstrap) may hold the lock
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 update
    "${SUDO[@]}" env DEBIAN_FRONTEND=noninteractive apt-get -o DPkg::Lock::Timeout=600 install -y \
        --no-install-recommends "${missing[@]}"
else
    log "apt packages: all present"
fi
[ -x /usr/bin/python3 ] && /usr/bin/python3 -c "import sys; sys.path.append('/usr/lib/freecad-python3/lib'); import FreeCAD" \
    || { echo "install: FreeCAD does not import in /usr/bin/python3" >&2; exit 1; }
/usr/bin/python3 -c "import shapely.geometry, shapely.ops, ezdxf, reportlab.pdfgen.canvas" \
    || { echo "install: shapely, ezdxf or reportlab does not import in /usr/bin/python3" >&2; exit 1; }
# FreeCAD's version, Python tag and user data folder, asked from FreeCAD itself
read -r FC_MAJOR PY_TAG FC_USER_FOUND < <(/usr/bin/python3 -c "
import os, sys; sys.path.append('/usr/lib/freecad-python3/lib'); import FreeCAD
print(FreeCAD.Version()[0], 'py%d%d' % sys.version_info[:2], os.path.normpath(FreeCAD.getUserAppDataDir()))")
[ -n "${FC_USER_FOUND:-}" ] || { echo "install: FreeCAD did not report its version and user folder" >&2; exit 1; }
FC_USER="${IMOLD_FREECAD_USER_DIR:-$FC_USER_FOUND}"
FC_MOD="$FC_USER/Mod"
if [ "$FC_MAJOR" -ge 1 ]; then
    FC_PKGS="$FC_USER/AdditionalPythonPackages/$PY_TAG"
else
    FC_PKGS="$FC_USER/AdditionalPythonPackages"
fi
log "FreeCAD $FC_MAJOR.x, Python $PY_TAG, user folder $FC_USER"

# 2. venv -------------------------------------------------------------------------------------
# A usable venv is one made from /usr/bin/python3 that sees FreeCAD (system site packages).
if ! "$VENV/bin/python" -c "import sys; assert sys.prefix != sys.base_prefix and sys.base_prefix == '/usr'
sys.path.append('/usr/lib/freecad-python3/lib'); import FreeCAD" >/dev/null 2>&1; then
    log "creating venv $VENV (missing or not made from /usr/bin/python3 with system site packages)"
    rm -rf "$VENV"
    /usr/bin/python3 -m venv --system-site-packages "$VENV"
else
    log "venv: present"
fi

# 3. pip requirements (skipped when requirements.txt is unchanged since the last good install) --
STAMP="$VENV/.imold-requirements.sha256"
REQ_SUM="$(sha256sum "$REPO/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$STAMP" 2>/dev/null || true)" != "$REQ_SUM" ] \
        || ! "$VENV/bin/python" -c "import numpy, scipy, pytest, igl, trimesh, networkx, cadquery, sksparse.cholmod, cholespy, shapely, ezdxf, reportlab, gerbonara" 2>/dev/null; then
    log "pip install -r requirements.txt (first time: several minutes, about 1.8 GB)"
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q -r "$REPO/requirements.txt"
    "$VENV/bin/python" -c "import numpy, scipy, pytest, igl, trimesh, networkx, cadquery, sksparse.cholmod, cholespy, shapely, ezdxf, reportlab, gerbonara"
    echo "$REQ_SUM" > "$STAMP"
else
    log "pip requirements: up to date"
fi

# 4. packages for FreeCAD's interpreter (pure Python, and cholespy's self-contained wheel;
#    never numpy & co: --no-deps) ------------------------------------------------------------
FC_REQ="$REPO/requirements-freecad.txt"
FC_STAMP="$FC_PKGS/.imold-requirements.sha256"
FC_SUM="$(sha256sum "$FC_REQ" | cut -d' ' -f1)"
if [ "$(cat "$FC_STAMP" 2>/dev/null || true)" != "$FC_SUM" ] \
        || ! /usr/bin/python3 -c "import sys; sys.path.insert(0, '$FC_PKGS'); import trimesh, networkx, cholespy" 2>/dev/null; then
    log "pip install --no-deps --target $FC_PKGS"
    mkdir -p "$FC_PKGS"
    "$VENV/bin/python" -m pip install --disable-pip-version-check -q --no-deps --upgrade \
        --target "$FC_PKGS" -r "$FC_REQ"
    /usr/bin/python3 -c "import sys; sys.path.insert(0, '$FC_PKGS'); import trimesh, networkx, cholespy"
    echo "$FC_SUM" > "$FC_STAMP"
else
    log "FreeCAD AdditionalPythonPackages: up to date"
fi

# 5. addon link -------------------------------------------------------------------------------
LINK="$FC_MOD/iMold"
mkdir -p "$FC_MOD"
if [ -L "$LINK" ]; then
    if [ "$(readlink -f "$LINK")" != "$REPO" ]; then
        log "re-pointing $LINK -> $REPO (was $(readlink "$LINK"))"
        ln -sfn "$REPO" "$LINK"
    else
        log "addon link: $LINK -> $REPO"
    fi
elif [ -e "$LINK" ]; then
    echo "install: $LINK exists and is not a link; move it away (it is not touched)" >&2
    exit 1
else
    ln -s "$REPO" "$LINK"
    log "linked $LINK -> $REPO"
fi

if (($#)); then
    exec make -C "$REPO" "$@"
fi
