"""Shared pieces of the subcommands: the bad-input exception (exit 2, one line), exit codes,
option and output-path checks that run before any work, and FreeCAD's error echo muted."""

import argparse
import math
import os

from ImoldWorkbench.app.atomic_write import (STDOUT, WriteError, check_target, real_target,
                                             stdout_problem, target_kind)
from ImoldWorkbench.app.mold_import import one_line  # noqa: F401 (cli.common.one_line)

# Exit codes of every subcommand (README "Exit codes" has the same table).
EXIT_OK = 0              # done (check: every trace passes)
EXIT_DESIGN_FAILS = 1    # the design fails its checks (a trace FAILs); outputs were written
EXIT_BAD_INPUT = 2       # bad input: options, missing/corrupt/damaged files, impossible geometry
EXIT_WRITE_FAILED = 3    # an output file could not be written (disk full, read-only, ...)
EXIT_INTERNAL = 4        # unexpected failure (a bug: IMOLD_DEBUG=1 prints the traceback)
EXIT_INTERRUPTED = 130   # SIGINT (Ctrl-C) or SIGTERM: no partial outputs are left
EXIT_FAILURE = EXIT_INTERNAL   # (name used by 0.1.0 for "unexpected failure")


class InputError(Exception):
    """Bad user input: reported as one line, exit code 2."""


def _file_key(path):
    """Identity of a (possibly not yet existing) file: inode if it exists, else its real path."""
    try:
        st = os.stat(path)
        return ("inode", st.st_dev, st.st_ino)
    except OSError:
        return ("path", os.path.normcase(os.path.realpath(os.path.abspath(path))))


def check_outputs(outputs, inputs=(), stdout_ok=()):
    """Validate output paths before any work. outputs: (flag, path) pairs (path None or "" is
    skipped); inputs: input file paths; stdout_ok: the flags that may be "-" (standard output).
    Raises InputError for an output that is a directory, whose folder does not exist or is not
    writable, that exists read-only, whose name is too long, that names an input file, or that
    names the same file as another output (naming both options). Devices (e.g. /dev/null) are
    written into, symbolic links through to their target (see app.atomic_write)."""
    input_keys = {}
    for src in inputs:
        if src and os.path.exists(src):
            input_keys.setdefault(_file_key(src), src)
    seen = {}
    for flag, out in outputs:
        if out is None:
            continue
        if not out:
            raise InputError("%s needs a file name" % flag)
        if out == STDOUT:
            if flag not in stdout_ok:
                raise InputError("%s cannot be '-' (standard output); give a file name" % flag)
            if ("stdout", 0) in seen:
                raise InputError("%s and %s both write to standard output"
                                 % (seen[("stdout", 0)], flag))
            why = stdout_problem()
            if why:
                raise InputError("%s -: %s" % (flag, why))
            seen[("stdout", 0)] = flag
            continue
        if os.path.isdir(out):
            raise InputError("%s %s is a directory; give a file name" % (flag, out))
        if target_kind(out) == "device":      # e.g. /dev/null: written into, never replaced
            continue
        folder = os.path.dirname(os.path.abspath(out))
        if not os.path.isdir(folder):
            try:
                os.stat(folder)
            except FileNotFoundError:
                raise InputError("output folder does not exist: %s (%s %s)" % (folder, flag, out))
            except OSError:
                pass                          # too long, a loop: check_target says why
        key = _file_key(out)
        if key in input_keys:
            raise InputError("%s %s would overwrite the input %s" % (flag, out, input_keys[key]))
        try:
            check_target(out)
        except WriteError as exc:
            raise InputError("%s %s: %s" % (flag, out, exc.reason))
        if key in seen:
            raise InputError("%s and %s name the same file: %s" % (seen[key], flag, out))
        seen[key] = flag


def check_freecad_path(flag, path, output=False):
    """FreeCAD takes file names as UTF-8 only (it stops the process on a label that is not):
    refuse now a path that is not valid UTF-8 (a name given as raw bytes). For an output only
    its folder matters: the file is written under an ASCII temporary name, then renamed."""
    if not path or path == STDOUT or (output and target_kind(path) == "device"):
        return
    where = os.path.dirname(real_target(path)) if output else os.path.abspath(path)
    try:
        where.encode("utf-8")
    except UnicodeEncodeError:
        raise InputError("%s %s: FreeCAD cannot %s whose path is not valid UTF-8; rename it"
                         % (flag, path, "write into a folder" if output else "read a file"))


def utf8_text(text):
    """text with the bytes of a non-UTF-8 file name (surrogate escapes) shown as U+FFFD, for
    FreeCAD labels and messages."""
    return os.fsencode(text).decode("utf-8", "replace")


def is_finite(x):
    return x is not None and math.isfinite(x)


# The one rule for every size option of every subcommand (--mesh-size, --margin, --sheet,
# --thickness, --pitch, ...): a finite number > 0, refused with the same words, the value
# echoed as given.

def check_positive(flag, value, unit=" mm", given=None):
    """value must be a finite number > 0 (else InputError naming flag; ``given``: the text the
    user typed, echoed instead of the number)."""
    if isinstance(value, bool) or not (is_finite(value) and value > 0):
        raise InputError("%s must be a finite number > 0%s, got %s"
                         % (flag, unit, given if given is not None else number_text(value)))


def check_non_negative(flag, value, unit=" mm"):
    if isinstance(value, bool) or not (is_finite(value) and value >= 0):
        raise InputError("%s must be a finite number >= 0%s, got %s"
                         % (flag, unit, number_text(value)))


def check_finite(flag, value):
    if isinstance(value, bool) or not is_finite(value):
        raise InputError("%s must be a finite number, got %s" % (flag, number_text(value)))


# FreeCAD's App::PropertyInteger is 32 bits on some platforms.
INT32_MAX = 2 ** 31 - 1


def check_int_range(flag, value, lo, hi=INT32_MAX):
    """value must be an int in [lo, hi] (else InputError naming flag, echoing the value)."""
    if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
        raise InputError("%s must be an integer in [%d, %d], got %s"
                         % (flag, lo, hi, number_text(value)))


def check_direction(flag, values):
    """values (3 numbers) must be a finite non-zero vector."""
    if not (len(values) == 3 and all(is_finite(v) for v in values)
            and any(v != 0 for v in values)):
        raise InputError("%s must be a finite non-zero vector, got %s"
                         % (flag, " ".join(number_text(v) for v in values)))


class Number(float):
    """A float option's value that remembers the text given on the command line (.text)."""
    text = None
    from_preference = False


class PreferenceDefault(str):
    """An option's default taken from the iMold preferences (app/preferences.map_default) when
    the option is parsed without a value: argparse hands a string default to the option's type
    (``number``), so the preferences are read only by the subcommand that runs."""

    def __new__(cls, option):
        s = str.__new__(cls, "<iMold preference for %s>" % option)
        s.option = option
        return s


class PreferenceFlag:
    """A store_true option's default from the preferences, read on use: ``--uniform-mesh``
    is true when the AdaptiveMesh preference is off."""

    def __init__(self, option):
        self.option = option

    def __bool__(self):
        from ImoldWorkbench.app import preferences
        return not preferences.map_default(self.option)

    def __repr__(self):
        return "<iMold preference for %s>" % self.option


def number(text):
    """argparse type for float options: a Number, so errors echo the text as given. A
    PreferenceDefault gives the preference's value (its text says so; the option's own
    check refuses a bad one by name), NaN with the reason when it cannot be read."""
    if isinstance(text, PreferenceDefault):
        from ImoldWorkbench.app import preferences
        key = preferences.MAP_OPTIONS[text.option]
        try:
            value = Number(preferences.map_default(text.option))
            value.text = "%r (iMold preference %s)" % (float(value), key)
        except ValueError as exc:
            value = Number("nan")
            value.text = "unset (the iMold preference %s: %s)" % (key, one_line(exc))
        value.from_preference = True
        return value
    value = Number(text)
    value.text = text.strip()
    return value


def number_text(value):
    """A number as the user gave it: its command-line text, else repr, which keeps every
    digit (1.0000001, not %g's 1)."""
    if getattr(value, "text", None) is not None:
        return value.text
    if isinstance(value, float):
        return repr(float(value))
    if isinstance(value, int) and not isinstance(value, bool):
        return repr(int(value))
    return repr(value)


def check_sheet(flag, sheet):
    """A parsed --sheet (parse_sheet): both sizes finite numbers > 0 mm, like every size."""
    text = getattr(sheet, "text", None) or "x".join(number_text(s) for s in sheet)
    parts = getattr(sheet, "parts", None) or [number_text(s) for s in sheet]
    for what, value, raw in zip(("width", "height"), sheet, parts):
        check_positive("%s %s" % (flag, what), value, given="%s (in %s %s)" % (raw, flag, text))


def check_frame_options(args):
    """--margin/--sheet: only with --boundary clamped; each a finite number > 0 mm. A margin
    that is only the preference's default (PreferenceDefault) does not count as given."""
    given_margin = args.margin is not None and not getattr(args.margin, "from_preference", False)
    if args.boundary != "clamped" and (given_margin or args.sheet is not None):
        raise InputError("--sheet/--margin apply to --boundary clamped only")
    if args.margin is not None:
        check_positive("--margin", args.margin)
    if args.sheet is not None:
        check_sheet("--sheet", args.sheet)


class SheetSize(tuple):
    """(width, height) mm as parsed from --sheet, with the text as given (.text, .parts)."""
    text = None
    parts = None


def parse_sheet(text):
    """'240x200' -> SheetSize (240.0, 200.0) mm; raises argparse.ArgumentTypeError for text
    that is not WIDTHxHEIGHT. The sizes are checked by check_sheet (one rule for every size)."""
    t = text.lower().replace("*", "x").replace("mm", "")
    parts = [p.strip() for p in t.split("x")]
    try:
        w, h = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError("--sheet expects WIDTHxHEIGHT in mm, e.g. 240x200; got %r"
                                         % text) from None
    sheet = SheetSize((w, h))
    sheet.text, sheet.parts = text, parts
    return sheet


class quiet_freecad_errors:
    """Under freecadcmd FreeCAD echoes a failing recompute's traceback to stderr; the CLI
    reports the reason itself in one line, so FreeCAD's error channel is muted meanwhile."""

    def __init__(self, FreeCAD):
        self.console = FreeCAD.Console
        self.saved = None

    def __enter__(self):
        try:
            self.saved = self.console.GetStatus("Console", "Err")
            self.console.SetStatus("Console", "Err", False)
        except Exception:  # no console observer (library mode)
            self.saved = None
        return self

    def __exit__(self, *exc):
        if self.saved is not None:
            self.console.SetStatus("Console", "Err", bool(self.saved))
        return False


def check_design_path(path):
    """InputError unless path is an existing .FCStd file (not a folder)."""
    if os.path.isdir(path):
        raise InputError("design %s is a directory, not an .FCStd file" % path)
    if not os.path.isfile(path):
        raise InputError("design file not found: %s" % path)
    if not path.lower().endswith(".fcstd"):
        raise InputError("design must be a .FCStd file, got %s" % path)


def open_checked(path, prog, note=""):
    """(FreeCAD, doc): the design opened for reading after the path checks (InputError on bad
    input, a damaged file included); objects this interpreter cannot load are left out with a
    warning on stderr (``note`` appended to it)."""
    import sys
    check_design_path(path)
    check_freecad_path("design", path)
    from ImoldWorkbench.app.fcstd_reader import DamagedFileError, open_design
    from ImoldWorkbench.app.freecad_env import ensure_freecad
    FreeCAD = ensure_freecad()
    unavailable = []
    try:
        with quiet_freecad_errors(FreeCAD):   # no FreeCAD echo: InputError says it in one line
            doc = open_design(path, unavailable)
    except DamagedFileError as exc:
        raise InputError(str(exc))
    if unavailable:
        print("%s: warning: this interpreter cannot load %s; they are left out%s"
              % (prog, ", ".join(unavailable), note), file=sys.stderr)
    return FreeCAD, doc
