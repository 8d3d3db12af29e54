"""The error of a mold that cannot be meshed, without FreeCAD: app.gmsh_process raises it and
is imported before FreeCAD is (the command line starts its meshing children first)."""


class TessellationError(ValueError):
    """The mold cannot be turned into a formed surface; the message names the problem."""
