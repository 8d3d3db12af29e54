"""The export formats of ``export`` (objects/export.py) and the `export` CLI, in a module light
enough for the command line's option parser (it imports nothing)."""

FORMATS = ("dxf", "gbr", "svg", "pdf", "pos", "dispense", "step")
