"""DXF (R2010, 1:1, mm) of the print layers, written with ezdxf (0.18 in FreeCAD's interpreter,
1.x in the venv: only the API common to both).

One DXF layer per process layer (named as in print_geometry.LAYER_NAMES, coloured as in
LAYER_STYLE; every layer is in the table even when it holds nothing). Each polygon becomes
closed LWPOLYLINEs (its exterior, and each hole as its own closed polyline) plus, for every layer
but the outline, a solid HATCH whose boundary paths are the same rings (exterior flagged
external, holes as inner paths, odd-parity fill), so CAM software that fills hatches and software
that reads polylines see the same area. Header: $INSUNITS = 4 (mm), $MEASUREMENT = 1 (metric),
$EXTMIN/$EXTMAX = the bounds of all layers. The file is written atomically (app.atomic_write).
"""

from ImoldWorkbench.app import atomic_write
from ImoldWorkbench.app.print_geometry import LAYER_NAMES, LAYER_STYLE

UNFILLED = ("outline",)        # drawn as a line only


def _ezdxf():
    try:
        import ezdxf
    except ImportError as exc:
        raise ImportError("the DXF export needs ezdxf (pip install ezdxf; in FreeCAD's "
                          "interpreter: apt-get install python3-ezdxf): %s" % exc)
    return ezdxf


def dxf_document(layers, hatch=True):
    """An ezdxf document of a PrintLayers (not written)."""
    ezdxf = _ezdxf()
    doc = ezdxf.new("R2010")
    doc.header["$INSUNITS"] = 4
    doc.header["$MEASUREMENT"] = 1
    msp = doc.modelspace()
    bounds = layers.bounds()
    if bounds is not None:        # ezdxf copies the modelspace's extents into the header on save
        lo, hi = (bounds[0], bounds[1], 0.0), (bounds[2], bounds[3], 0.0)
        msp.reset_extents(lo, hi)
        doc.header["$EXTMIN"], doc.header["$EXTMAX"] = lo, hi
    for name in LAYER_NAMES:
        aci = LAYER_STYLE[name]["aci"]
        doc.layers.add(name, color=aci)
        attribs = {"layer": name}
        for exterior, holes in layers[name]:
            for ring in [exterior] + list(holes):
                msp.add_lwpolyline([(float(x), float(y)) for x, y in ring], close=True,
                                   dxfattribs=attribs)
            if hatch and name not in UNFILLED:
                h = msp.add_hatch(color=aci, dxfattribs=attribs)
                h.dxf.hatch_style = 0                    # normal: odd parity
                h.paths.add_polyline_path([(float(x), float(y)) for x, y in exterior],
                                          is_closed=True, flags=1)     # external
                for ring in holes:
                    h.paths.add_polyline_path([(float(x), float(y)) for x, y in ring],
                                              is_closed=True, flags=0)
    return doc


def stage_dxf(out, layers, path, hatch=True):
    """Stage the DXF in an atomic_write.StagedOutputs (written when out commits)."""
    doc = dxf_document(layers, hatch=hatch)
    return out.stage(path, doc.saveas, suffix=".dxf")


def write_dxf(layers, path, hatch=True):
    """Write the DXF atomically; returns path (WriteError names the file and why)."""
    doc = dxf_document(layers, hatch=hatch)
    return atomic_write.write_with(path, doc.saveas, suffix=".dxf")
