"""Coin3D (FreeCAD's 3D view, 0.20.2 and 1.0) renders 3D text with FreeType only if it can dlopen
FreeType and fontconfig by their unversioned names, ``libfreetype.so`` and ``libfontconfig.so``
(strings in libCoin; only Debian's -dev packages provide those links). Without them the colour
legend's labels fall back to Coin's bitmap font, whose wide screen-space bounding box makes View
fit zoom out: on FreeCAD 1.0 in a Debian 13 root the meshes then covered 3.8 % of the workbench
screenshot instead of 6.5 % (tests/gui/test_gui_workbench.py::test_screenshot_not_blank).
tools/install.sh and tools/fc1_root.sh install libfreetype-dev and libfontconfig-dev for this."""

import ctypes
import glob

import pytest

COIN_LIBS = sorted(glob.glob("/usr/lib/*/libCoin.so*") + glob.glob("/usr/lib/libCoin.so*"))


def _coin_asks_for(name):
    """True when a libCoin binary on this machine names `name` (the dlopen string)."""
    for path in COIN_LIBS:
        with open(path, "rb") as fh:
            if name.encode() + b"\0" in fh.read():
                return True
    return False


@pytest.mark.skipif(not COIN_LIBS, reason="no libCoin on this machine (FreeCAD not installed)")
@pytest.mark.parametrize("name", ["libfreetype.so", "libfontconfig.so"])
def test_coin_finds_its_font_libraries(name):
    # the premise: Coin really asks for the unversioned name (so the -dev link is what matters)
    assert _coin_asks_for(name), "libCoin no longer names %s: revisit this test" % name
    try:
        ctypes.CDLL(name)
    except OSError as err:
        pytest.fail("Coin3D cannot load %s (3D text falls back to a bitmap font): install "
                    "libfreetype-dev and libfontconfig-dev (tools/install.sh does): %s"
                    % (name, err))
