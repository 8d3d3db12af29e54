"""Faults injected into real runs of the command line (fresh processes, as a user runs them):
a file-size limit (RLIMIT_FSIZE, what `ulimit -f` sets), a full small file system (a tmpfs, when
this user may mount one), read-only, symbolic-link and device targets, "-" for standard output,
and SIGINT / SIGTERM / SIGKILL at several moments of a `map`.

Every case asserts the exit code and the one-line message, that the inputs are unchanged, that
no partial output and no temporary is left, and that an output that existed before is
byte-identical afterwards (or, where the run may legitimately finish first, a complete file).
Damaged FCStd inputs are in test_damaged_fcstd.py.
"""

import hashlib
import json
import os
import resource
import shutil
import signal
import stat
import subprocess
import time
import zipfile

import pytest

from conftest import REPO, VENV_PYTHON

FREECADCMD_RUNNER = os.path.join(REPO, "ImoldWorkbench", "imold_freecadcmd.py")
EXIT_OK, EXIT_FAILS, EXIT_BAD_INPUT, EXIT_WRITE, EXIT_INTERRUPTED = 0, 1, 2, 3, 130


def sha(path):
    with open(path, "rb") as fh:
        return hashlib.sha256(fh.read()).hexdigest()


def listing(folder):
    """Everything in folder, hidden files included (temporaries are hidden)."""
    return sorted(os.listdir(folder))


def temporaries(folder):
    return [n for n in listing(folder) if n.startswith(".imold-") or ".tmp" in n]


def run_cli(args, fsize=None, timeout=300):
    """`python -m ImoldWorkbench *args` in a fresh venv process, optionally with a file-size
    limit (bytes) on everything it writes."""
    def limit():
        if fsize is not None:
            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))
    return subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench"] + list(args), cwd=REPO,
                          capture_output=True, text=True, timeout=timeout, preexec_fn=limit)


def one_error(proc, prog):
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip()]
    assert lines and lines[-1].startswith(prog + ": "), proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    return lines[-1]


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, freecad):
    """A hemisphere mold (STEP), a checked design (FCStd) and a calibration case (the kit's
    hemisphere mold, its 4 mm grid and the nodes' formed positions), all read-only."""
    import numpy as np
    import Part
    from ImoldWorkbench import api_calibration as cal
    from ImoldWorkbench.app.calibration_io import write_nodes_csv
    from ImoldWorkbench.Solver import solve_forming_map
    d = tmp_path_factory.mktemp("inputs")
    step = str(d / "hemi.step")
    Part.makeSphere(40.0, freecad.Vector(0, 0, 0), freecad.Vector(0, 0, 1), 0, 90).exportStep(step)
    design = os.path.join(REPO, "tests", "fixtures", "v0_1_0", "demo.FCStd")
    shutil.copyfile(design, str(d / "demo.FCStd"))
    mold = cal.make_calibration_mold("hemisphere", radius=35.0, plate=140.0)
    kit_step = str(d / "dome.step")
    mold.export_step(kit_step)
    pat = cal.make_print_pattern(mold, pitch=4.0, sheet=(200.0, 200.0))
    # every node: the fit's JSON (about 1 MB) is then far larger than any temporary it needs
    ids, xy = list(pat.ids), pat.xy
    surf = cal.formed_surface(kit_step, mesh_size=8.0, sheet=(200.0, 200.0))
    fm = solve_forming_map(surf.vertices, surf.faces, alpha=0.3, tol=1e-10)
    before = str(d / "before.csv")
    with open(before, "w") as fh:
        fh.write("id,x,y\n" + "".join("%s,%.9f,%.9f\n" % (i, x, y) for i, (x, y) in zip(ids, xy)))
    after = write_nodes_csv(str(d / "after.csv"), ids, fm.to_3d(xy))
    files = {"step": step, "design": str(d / "demo.FCStd"), "kit_step": kit_step,
             "before": before, "after": after}
    for p in files.values():
        os.chmod(p, 0o444)
    assert np.all(np.isfinite(fm.to_3d(xy)))
    files["sha"] = {k: sha(v) for k, v in files.items()}
    return files


@pytest.fixture
def unchanged(inputs):
    yield
    assert {k: sha(v) for k, v in inputs.items() if k != "sha"} == inputs["sha"], \
        "an input file was modified"


def map_args(inputs, out, *extra):
    # uniform: the file sizes the limits below are chosen for
    return ["map", inputs["step"], "--out", out, "--mesh-size", "4", "--uniform-mesh"] + \
        list(extra)


def calibrate_args(inputs, *extra):
    return ["calibrate", "--mold", inputs["kit_step"], "--before", inputs["before"], "--after",
            inputs["after"], "--sheet", "200x200", "--mesh-size", "8"] + list(extra)


# ------------------------------------------------------------------------ writes cut short

def test_map_cut_short_keeps_the_previous_design(inputs, unchanged, tmp_path):
    out, js = str(tmp_path / "d.FCStd"), str(tmp_path / "d.json")
    good = run_cli(map_args(inputs, out, "--json", js))
    assert good.returncode == EXIT_OK, good.stderr
    before = {out: sha(out), js: sha(js)}
    cut = run_cli(map_args(inputs, out, "--json", js, "--mesh-size", "2"), fsize=150_000)
    assert cut.returncode == EXIT_WRITE, cut.stderr
    line = one_error(cut, "imold map")
    assert "cannot write %s" % out in line and ("zip" in line or "File too large" in line)
    assert {p: sha(p) for p in before} == before          # the good design is untouched
    assert temporaries(str(tmp_path)) == []


def test_check_report_cut_short(inputs, unchanged, tmp_path):
    js = str(tmp_path / "r.json")
    r = run_cli(["check", inputs["design"], "--json", js], fsize=1000)
    assert r.returncode == EXIT_WRITE, r.stderr
    assert "cannot write %s" % js in one_error(r, "imold check")
    assert listing(str(tmp_path)) == []


def test_calibration_kit_step_cut_short(inputs, unchanged, tmp_path):
    step, dxf = str(tmp_path / "k.step"), str(tmp_path / "k.dxf")
    r = run_cli(["calibration-kit", "--kind", "pyramid", "--step", step, "--pattern-dxf", dxf],
                fsize=20_000)
    assert r.returncode == EXIT_WRITE, r.stderr
    assert "cannot write" in one_error(r, "imold calibration-kit")
    assert listing(str(tmp_path)) == []


def test_calibrate_json_cut_short_saves_no_material(inputs, unchanged, tmp_path):
    js = str(tmp_path / "cal.json")
    mats = str(tmp_path / "materials.json")
    env_keep = os.environ.get("IMOLD_MATERIALS_FILE")
    os.environ["IMOLD_MATERIALS_FILE"] = mats
    try:
        r = run_cli(calibrate_args(inputs, "--json", js, "--save-material", "CutShort"),
                    fsize=300_000)
    finally:
        if env_keep is None:
            del os.environ["IMOLD_MATERIALS_FILE"]
        else:
            os.environ["IMOLD_MATERIALS_FILE"] = env_keep
    assert r.returncode == EXIT_WRITE, r.stderr
    assert "cannot write %s" % js in one_error(r, "imold calibrate")
    assert listing(str(tmp_path)) == []                   # no JSON, no material file


@pytest.fixture
def small_fs(tmp_path):
    """A 300 KB tmpfs (needs the right to mount, e.g. root); skipped with the reason if not."""
    mnt = tmp_path / "small"
    mnt.mkdir()
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                       capture_output=True, text=True)
    if r.returncode != 0:
        pytest.skip("cannot mount a small tmpfs here: %s" % r.stderr.strip())
    try:
        yield str(mnt)
    finally:
        subprocess.run(["umount", str(mnt)], check=False)


def test_full_file_system(inputs, unchanged, small_fs):
    out = os.path.join(small_fs, "full.FCStd")
    with open(out, "wb") as fh:          # a previous, good-looking output, byte for byte
        fh.write(b"previous")
    r = run_cli(map_args(inputs, out, "--mesh-size", "2"))
    assert r.returncode == EXIT_WRITE, r.stderr
    line = one_error(r, "imold map")
    assert "cannot write %s" % out in line
    assert open(out, "rb").read() == b"previous"
    assert listing(small_fs) == ["full.FCStd"]


# ------------------------------------------------------------------------ targets

def test_read_only_target_is_refused_before_the_work(inputs, unchanged, tmp_path):
    out = str(tmp_path / "ro.FCStd")
    with open(out, "wb") as fh:
        fh.write(b"keep me")
    os.chmod(out, 0o444)
    t0 = time.perf_counter()
    r = run_cli(map_args(inputs, out, "--mesh-size", "1"))
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    line = one_error(r, "imold map")
    assert "read-only" in line and out in line and "{" not in line    # no FreeCAD dict
    assert "triangles" not in r.stdout                     # refused before meshing
    assert time.perf_counter() - t0 < 60
    assert open(out, "rb").read() == b"keep me" and listing(str(tmp_path)) == ["ro.FCStd"]


def test_name_too_long_is_refused_before_the_work(inputs, unchanged, tmp_path):
    out = str(tmp_path / ("n" * 250 + ".FCStd"))
    r = run_cli(map_args(inputs, out))
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "name is too long" in one_error(r, "imold map")
    assert listing(str(tmp_path)) == []
    ok = str(tmp_path / ("n" * 240 + ".FCStd"))           # long, but fits with any temporary
    assert run_cli(map_args(inputs, ok)).returncode == EXIT_OK
    assert listing(str(tmp_path)) == [os.path.basename(ok)]


def test_symlink_target_is_written_through(inputs, unchanged, tmp_path):
    real = tmp_path / "real"
    real.mkdir()
    target = str(real / "design.FCStd")
    link = str(tmp_path / "link.FCStd")
    os.symlink(target, link)                               # dangling until the first write
    for _ in range(2):
        r = run_cli(map_args(inputs, link))
        assert r.returncode == EXIT_OK, r.stderr
        assert os.path.islink(link) and os.readlink(link) == target
        with zipfile.ZipFile(target) as z:
            assert z.testzip() is None and "Document.xml" in z.namelist()
    assert listing(str(tmp_path)) == ["link.FCStd", "real"] and listing(str(real)) == \
        ["design.FCStd"]


def test_device_and_stdout_targets(inputs, unchanged, tmp_path):
    out = str(tmp_path / "d.FCStd")
    r = run_cli(map_args(inputs, out, "--json", os.devnull))
    assert r.returncode == EXIT_OK, r.stderr
    assert stat.S_ISCHR(os.stat(os.devnull).st_mode)      # still the device
    r = run_cli(["check", inputs["design"], "--json", "-"])
    assert r.returncode == EXIT_FAILS, r.stderr            # one trace fails by design
    report = json.loads(r.stdout)                          # stdout holds the JSON alone
    assert report["summary"]["fail"] == 1 and "imold check:" in r.stderr
    assert not os.path.exists(os.path.join(REPO, "-"))
    r = run_cli(map_args(inputs, "-"))
    assert r.returncode == EXIT_BAD_INPUT and not os.path.exists(os.path.join(REPO, "-"))


# ------------------------------------------------------------------------ signals

def _map_until(inputs, out, when, sig, tmp_path, mesh_size="0.8"):
    """Start a map, send sig once when(proc) is true (polled), return (proc, stdout, stderr)."""
    proc = subprocess.Popen([VENV_PYTHON, "-m", "ImoldWorkbench"] +
                            map_args(inputs, out, "--mesh-size", mesh_size, "--json",
                                     out + ".json"),
                            cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TMPDIR=str(tmp_path / "tmp")))
    deadline = time.time() + 240
    while proc.poll() is None and not when(proc) and time.time() < deadline:
        time.sleep(0.02)
    if proc.poll() is None:
        proc.send_signal(sig)
    o, e = proc.communicate(timeout=240)
    return proc, o, e


def _meshing(tmp_path):
    tmp = str(tmp_path / "tmp")
    return lambda proc: any(n.startswith("imold_tess_") for n in os.listdir(tmp))


def _saving(folder):
    return lambda proc: bool(temporaries(folder))


@pytest.mark.parametrize("moment,sig", [("start", signal.SIGINT), ("meshing", signal.SIGINT),
                                        ("meshing", signal.SIGTERM), ("solving", signal.SIGTERM),
                                        ("saving", signal.SIGINT)])
def test_interrupted_map_leaves_nothing(inputs, unchanged, tmp_path, moment, sig):
    (tmp_path / "tmp").mkdir()
    outdir = tmp_path / "out"
    outdir.mkdir()
    out = str(outdir / "d.FCStd")
    with open(out, "wb") as fh:
        fh.write(b"previous design")
    t0 = time.time()
    when = {"start": lambda p: time.time() - t0 > 0.3,
            "meshing": _meshing(tmp_path),
            # the mesh's temporary folder is gone again once gmsh is done: solving follows
            "solving": (lambda seen: lambda p: seen.append(_meshing(tmp_path)(p)) or
                        (any(seen) and not seen[-1]))([]),
            "saving": _saving(str(outdir))}[moment]
    proc, o, e = _map_until(inputs, out, when, sig, tmp_path)
    assert proc.returncode == EXIT_INTERRUPTED, (moment, proc.returncode, e[-2000:])
    assert e.strip().splitlines()[-1].startswith("imold map: interrupted"), e
    assert "Traceback" not in e
    assert open(out, "rb").read() == b"previous design"
    assert listing(str(outdir)) == ["d.FCStd"]             # no JSON, no temporaries
    assert listing(str(tmp_path / "tmp")) == []            # gmsh's folder removed too


def test_killed_run_leaves_a_temporary_the_next_run_removes(inputs, unchanged, tmp_path):
    (tmp_path / "tmp").mkdir()
    outdir = tmp_path / "out"
    outdir.mkdir()
    out = str(outdir / "d.FCStd")
    proc, _, _ = _map_until(inputs, out, _saving(str(outdir)), signal.SIGKILL, tmp_path)
    assert proc.returncode == -signal.SIGKILL
    stale = temporaries(str(outdir))
    assert stale, "SIGKILL during the save should leave its temporary behind"
    r = run_cli(map_args(inputs, out))
    assert r.returncode == EXIT_OK, r.stderr
    assert listing(str(outdir)) == ["d.FCStd"]             # the stale temporary is gone


def test_interrupt_under_freecadcmd(inputs, unchanged, tmp_path):
    (tmp_path / "tmp").mkdir()
    outdir = tmp_path / "out"
    outdir.mkdir()
    out = str(outdir / "d.FCStd")
    exe = shutil.which("freecadcmd")
    proc = subprocess.Popen([exe, FREECADCMD_RUNNER, "--"] +
                            map_args(inputs, out, "--mesh-size", "0.8"), cwd=REPO,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ, TMPDIR=str(tmp_path / "tmp")))
    # SIGTERM while gmsh meshes (its temporary folder exists): mid-run however fast the run is
    meshing = _meshing(tmp_path)
    deadline = time.time() + 240
    while proc.poll() is None and not meshing(proc) and time.time() < deadline:
        time.sleep(0.02)
    assert proc.poll() is None, "the map ended before meshing was seen: %r" % proc.returncode
    proc.send_signal(signal.SIGTERM)
    o, e = proc.communicate(timeout=240)
    assert proc.returncode == EXIT_INTERRUPTED, (proc.returncode, o[-1500:], e[-1500:])
    assert "imold map: interrupted" in e and "Traceback" not in o + e
    assert listing(str(outdir)) == []


def test_write_cut_short_under_freecadcmd(inputs, unchanged, tmp_path):
    out = str(tmp_path / "d.FCStd")

    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (150_000, 150_000))
    proc = subprocess.run([shutil.which("freecadcmd"), FREECADCMD_RUNNER, "--"] +
                          map_args(inputs, out, "--mesh-size", "2"), cwd=REPO,
                          capture_output=True, text=True, timeout=300, preexec_fn=limit)
    assert proc.returncode == EXIT_WRITE, (proc.stdout[-1500:], proc.stderr[-1500:])
    assert "cannot write %s" % out in proc.stderr and "Traceback" not in proc.stdout + proc.stderr
    assert listing(str(tmp_path)) == []


def test_unique_temporary_names():
    from ImoldWorkbench.app.atomic_write import TEMP_PATTERN, temp_path
    names = {os.path.basename(temp_path("/x/" + "n" * 250 + ".FCStd", ".FCStd"))
             for _ in range(100)}
    assert len(names) == 100 and all(TEMP_PATTERN.match(n) and len(n) < 50 for n in names)
    assert all(n.startswith(".imold-%d-" % os.getpid()) for n in names)   # the pid, for clean-up


# ------------------------------------------------------------------------ every subcommand

def _subcommands(inputs, out_dir):
    """(name, argv, output path) of each subcommand with one output in out_dir."""
    o = str(out_dir)
    return [("map", map_args(inputs, os.path.join(o, "m.FCStd")), os.path.join(o, "m.FCStd")),
            ("check", ["check", inputs["design"], "--json", os.path.join(o, "c.json")],
             os.path.join(o, "c.json")),
            ("calibrate", calibrate_args(inputs, "--json", os.path.join(o, "k.json")),
             os.path.join(o, "k.json")),
            ("calibration-kit", ["calibration-kit", "--kind", "pyramid", "--step",
                                 os.path.join(o, "p.step")], os.path.join(o, "p.step"))]


@pytest.mark.parametrize("which", ["map", "check", "calibrate", "calibration-kit"])
def test_every_subcommand_refuses_a_read_only_target_first(inputs, unchanged, tmp_path, which):
    name, argv, out = [c for c in _subcommands(inputs, tmp_path) if c[0] == which][0]
    with open(out, "wb") as fh:
        fh.write(b"keep")
    os.chmod(out, 0o444)
    r = run_cli(argv)
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "read-only" in one_error(r, "imold " + name)
    assert open(out, "rb").read() == b"keep" and listing(str(tmp_path)) == [os.path.basename(out)]


@pytest.mark.parametrize("which", ["map", "check", "calibrate", "calibration-kit"])
def test_every_subcommand_writes_through_a_symlink(inputs, unchanged, tmp_path, which):
    name, argv, out = [c for c in _subcommands(inputs, tmp_path) if c[0] == which][0]
    (tmp_path / "real").mkdir()
    target = str(tmp_path / "real" / os.path.basename(out))
    os.symlink(target, out)
    r = run_cli(argv)
    assert r.returncode in (EXIT_OK, EXIT_FAILS), r.stderr       # check: one trace fails
    assert os.path.islink(out) and os.path.getsize(target) > 0
    assert temporaries(str(tmp_path)) == [] and temporaries(str(tmp_path / "real")) == []


@pytest.mark.parametrize("which", ["check", "calibrate", "calibration-kit"])
@pytest.mark.parametrize("moment", ["early", "saving"])
def test_every_subcommand_interrupted(inputs, unchanged, tmp_path, which, moment):
    name, argv, out = [c for c in _subcommands(inputs, tmp_path) if c[0] == which][0]
    # "early": 0.6 s in; a run that is over by then (calibration-kit under Python 3.13) is tried
    # again with the signal sooner, where it may also land before the CLI's handlers exist
    # (death by SIGTERM: then too nothing may be left behind)
    for delay in ((0.6, 0.35, 0.2) if moment == "early" else (None,)):
        proc = subprocess.Popen([VENV_PYTHON, "-m", "ImoldWorkbench"] + argv, cwd=REPO,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        t0, sent = time.time(), False
        while proc.poll() is None and time.time() - t0 < 120:
            if (moment == "early" and time.time() - t0 > delay) or \
                    (moment == "saving" and temporaries(str(tmp_path))):
                proc.send_signal(signal.SIGTERM)
                sent = True
                break
            time.sleep(0.005)
        o, e = proc.communicate(timeout=240)
        if moment == "saving" or sent:
            break
        assert proc.returncode in (EXIT_OK, EXIT_FAILS), e       # done before the signal
        for n in listing(str(tmp_path)):
            os.remove(os.path.join(str(tmp_path), n))
    else:
        pytest.fail("%s always finished before %.2f s: no interrupt was tried" % (which, delay))
    if moment == "early" and delay < 0.6 and proc.returncode == -signal.SIGTERM:
        assert listing(str(tmp_path)) == []
        return
    if proc.returncode != EXIT_INTERRUPTED and moment == "saving":
        # the save may finish between the temporary's appearance and the signal: then the
        # output must be complete and alone
        assert proc.returncode in (EXIT_OK, EXIT_FAILS), e
        assert listing(str(tmp_path)) == [os.path.basename(out)]
        return
    assert proc.returncode == EXIT_INTERRUPTED, (proc.returncode, e[-1500:])
    assert "interrupted" in e.strip().splitlines()[-1] and "Traceback" not in e
    assert listing(str(tmp_path)) == []


# ------------------------------------------------------------------------ hostile targets

def run_cli_with(args, timeout=300, **popen):
    """run_cli with other process settings (stdout, env, preexec_fn)."""
    popen.setdefault("stderr", subprocess.PIPE)
    popen.setdefault("stdout", subprocess.PIPE)
    r = subprocess.run([VENV_PYTHON, "-m", "ImoldWorkbench"] + list(args), cwd=REPO,
                       text=True, errors="surrogateescape", timeout=timeout, **popen)
    r.stdout = r.stdout or ""
    return r


def test_symlink_loop_is_refused_not_replaced(inputs, unchanged, tmp_path):
    """A link that loops names no file: refused before the work, the links stay links."""
    os.symlink("b.FCStd", str(tmp_path / "a.FCStd"))
    os.symlink("a.FCStd", str(tmp_path / "b.FCStd"))
    os.symlink("self.json", str(tmp_path / "self.json"))
    before = {n: os.readlink(str(tmp_path / n)) for n in listing(str(tmp_path))}
    r = run_cli(map_args(inputs, str(tmp_path / "a.FCStd")))
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "symbolic link that loops" in one_error(r, "imold map") and "triangles" not in r.stdout
    r = run_cli(["check", inputs["design"], "--json", str(tmp_path / "self.json")])
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "symbolic link that loops" in one_error(r, "imold check")
    assert {n: os.readlink(str(tmp_path / n)) for n in listing(str(tmp_path))} == before


def test_failing_device_or_stdout_leaves_the_design_untouched(inputs, unchanged, tmp_path):
    """The FCStd is renamed into place only after the device / standard output took the JSON:
    a full device is exit 3 with the previous design byte-identical."""
    out = str(tmp_path / "d.FCStd")
    with open(out, "wb") as fh:
        fh.write(b"previous design")
    r = run_cli(map_args(inputs, out, "--json", "/dev/full"))
    assert r.returncode == EXIT_WRITE, r.stderr
    assert "cannot write /dev/full: No space left on device" in one_error(r, "imold map")
    with open("/dev/full", "w") as full:
        r = run_cli_with(map_args(inputs, out, "--json", "-"), stdout=full)
    assert r.returncode == EXIT_WRITE, r.stderr
    assert "cannot write -: No space left on device" in one_error(r, "imold map")
    assert open(out, "rb").read() == b"previous design" and listing(str(tmp_path)) == ["d.FCStd"]


def test_closed_stdout_is_refused_before_the_work(inputs, unchanged, tmp_path):
    out = str(tmp_path / "d.FCStd")
    with open(out, "wb") as fh:
        fh.write(b"previous design")
    r = run_cli_with(map_args(inputs, out, "--json", "-"), stdout=None,
                     preexec_fn=lambda: os.close(1))
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "--json -: standard output is closed" in one_error(r, "imold map")
    assert open(out, "rb").read() == b"previous design" and listing(str(tmp_path)) == ["d.FCStd"]


def test_trailing_slash_names_a_folder(inputs, unchanged, tmp_path):
    """'report.json/' names a folder: the file report.json is not replaced by it."""
    js = str(tmp_path / "report.json")
    with open(js, "w") as fh:
        fh.write("previous")
    r = run_cli(["check", inputs["design"], "--json", js + "/"])
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "ends with '/'" in one_error(r, "imold check")
    assert open(js).read() == "previous" and listing(str(tmp_path)) == ["report.json"]


def test_replacement_keeps_the_permissions(inputs, unchanged, tmp_path):
    """A private (0600) report stays private when a run replaces it."""
    js = str(tmp_path / "private.json")
    with open(js, "w") as fh:
        fh.write("previous")
    os.chmod(js, 0o600)
    r = run_cli(["check", inputs["design"], "--json", js])
    assert r.returncode == EXIT_FAILS, r.stderr
    assert json.load(open(js))["summary"]["fail"] == 1
    assert stat.S_IMODE(os.stat(js).st_mode) == 0o600 and listing(str(tmp_path)) == \
        ["private.json"]


def test_materials_file_is_an_output_checked_first(inputs, unchanged, tmp_path):
    """--save-material writes the user materials file: the same output checks, before the fit
    (naming it with --json lost the material; a read-only one was replaced)."""
    mats = str(tmp_path / "materials.json")
    env = dict(os.environ, IMOLD_MATERIALS_FILE=mats)
    r = run_cli_with(calibrate_args(inputs, "--json", mats, "--save-material", "Same"), env=env)
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "--json and the user materials file name the same file" in \
        one_error(r, "imold calibrate")
    assert listing(str(tmp_path)) == []
    with open(mats, "w") as fh:
        fh.write('{"format": "imold-materials", "version": 1, "materials": []}\n')
    os.chmod(mats, 0o444)
    before = sha(mats)
    js = str(tmp_path / "cal.json")
    r = run_cli_with(calibrate_args(inputs, "--json", js, "--save-material", "RO"), env=env)
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    line = one_error(r, "imold calibrate")
    assert "user materials file %s: it exists and is read-only" % mats in line
    assert "alpha =" not in r.stdout                       # refused before the fit
    assert sha(mats) == before and listing(str(tmp_path)) == ["materials.json"]


def test_calibrate_json_to_stdout(inputs, unchanged, tmp_path):
    """--json - (README): the JSON alone on standard output, the summary on stderr."""
    r = run_cli(calibrate_args(inputs, "--json", "-"))
    assert r.returncode == EXIT_OK, r.stderr
    assert json.loads(r.stdout)["alpha"] == pytest.approx(0.3, abs=1e-3)
    assert "imold calibrate: alpha =" in r.stderr and "Traceback" not in r.stderr
    assert not os.path.exists(os.path.join(REPO, "-"))


def test_file_names_that_are_not_utf8(inputs, unchanged, tmp_path):
    """FreeCAD takes UTF-8 names only (a label that is not ends the process with exit 1 and no
    word): a folder it cannot write into is refused before the work; a file name that is not
    UTF-8 is written (the temporary is ASCII, then renamed)."""
    bad_dir = os.path.join(str(tmp_path), os.fsdecode(b"dir\xff"))
    os.mkdir(bad_dir)
    r = run_cli_with(map_args(inputs, os.path.join(bad_dir, "d.FCStd")))
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "not valid UTF-8" in one_error(r, "imold map") and os.listdir(bad_dir) == []
    out = os.path.join(str(tmp_path), os.fsdecode(b"design\xfe.FCStd"))
    r = run_cli_with(map_args(inputs, out))
    assert r.returncode == EXIT_OK, r.stderr
    with zipfile.ZipFile(out) as z:
        assert z.testzip() is None and "Document.xml" in z.namelist()
    design = os.path.join(str(tmp_path), os.fsdecode(b"copy\xfe.FCStd"))
    shutil.copyfile(inputs["design"], design)
    r = run_cli_with(["check", design])
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "not valid UTF-8" in one_error(r, "imold check")
    assert temporaries(str(tmp_path)) == [] and sorted(os.listdir(str(tmp_path))) == \
        sorted([os.path.basename(p) for p in (bad_dir, out, design)])


def test_object_data_entry_without_a_name_is_damage(inputs, unchanged, tmp_path):
    """A nameless <ObjectData> entry was a TypeError (exit 4)."""
    import re
    with zipfile.ZipFile(inputs["design"]) as z:
        members = [(n, z.read(n)) for n in z.namelist()]
    doc = dict(members)["Document.xml"].decode("utf-8")
    m = re.search(r'<ObjectData Count="(\d+)">', doc)
    doc = doc[:m.start()] + '<ObjectData Count="%d"><Object></Object>' % (int(m.group(1)) + 1) \
        + doc[m.end():]
    bad = str(tmp_path / "nameless.FCStd")
    with zipfile.ZipFile(bad, "w", zipfile.ZIP_DEFLATED) as z:
        for n, data in members:
            z.writestr(n, doc.encode("utf-8") if n == "Document.xml" else data)
    js = str(tmp_path / "r.json")
    with open(js, "w") as fh:
        fh.write("previous")
    r = run_cli(["check", bad, "--json", js])
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "damaged/unreadable FCStd: object entry 1 in Document.xml's <ObjectData> has no " \
           "name" in one_error(r, "imold check")
    assert open(js).read() == "previous" and listing(str(tmp_path)) == ["nameless.FCStd", "r.json"]


def test_kit_registration_switch_is_echoed(unchanged, tmp_path):
    """--size registration=maybe turned the bumps off without a word."""
    step = str(tmp_path / "k.step")
    r = run_cli(["calibration-kit", "--step", step, "--size", "registration=maybe"])
    assert r.returncode == EXIT_BAD_INPUT, r.stderr
    assert "--size registration must be true or false" in one_error(r, "imold calibration-kit")
    assert "'maybe'" in r.stderr and listing(str(tmp_path)) == []


# ------------------------------------------------------------------------ interrupts, exactly

def test_interrupt_between_two_renames_does_not_split_the_outputs(tmp_path, monkeypatch):
    """A signal while the outputs are moved into place is noted, not raised: both land (before:
    the first was replaced, the second not, exit 130)."""
    from ImoldWorkbench.app import interrupts
    from ImoldWorkbench.app.atomic_write import StagedOutputs
    from ImoldWorkbench.cli import _Interruptible
    a, b = str(tmp_path / "a.json"), str(tmp_path / "b.json")
    for p in (a, b):
        with open(p, "w") as fh:
            fh.write("previous")
    real_replace = os.replace

    def replace(src, dst):
        real_replace(src, dst)
        os.kill(os.getpid(), signal.SIGINT)      # handled before the next rename
    monkeypatch.setattr(os, "replace", replace)
    with _Interruptible():
        with StagedOutputs() as out:
            out.stage_json(a, {"a": 1})
            out.stage_json(b, {"b": 2})
            out.commit()
        assert interrupts.requested() == "SIGINT" and interrupts.placed()
    assert json.load(open(a)) == {"a": 1} and json.load(open(b)) == {"b": 2}
    assert listing(str(tmp_path)) == ["a.json", "b.json"]


def test_second_signal_does_not_cut_the_clean_up_short():
    from ImoldWorkbench.app import interrupts
    from ImoldWorkbench.cli import _Interruptible
    with _Interruptible():
        with pytest.raises(KeyboardInterrupt):
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(1)
        os.kill(os.getpid(), signal.SIGTERM)     # during the clean-up: noted only
        time.sleep(0.05)
        assert interrupts.requested() == "SIGINT"


def _fake_check(monkeypatch, run):
    from ImoldWorkbench.cli import check_command
    monkeypatch.setattr(check_command, "run", run)


def test_swallowed_interrupt_is_reported_as_such(tmp_path, monkeypatch, capsys):
    """An interrupt FreeCAD swallowed makes the run fail later (objects not restored: "damaged
    FCStd"): the run reports the interrupt (130), not the damage (2)."""
    from ImoldWorkbench import cli
    from ImoldWorkbench.app import interrupts

    def run(args):
        interrupts.note("SIGINT")                # as the handler does where C++ swallows it
        raise cli.InputError("damaged/unreadable FCStd: missing objects")
    _fake_check(monkeypatch, run)
    assert cli.main(["check", "x.FCStd"]) == EXIT_INTERRUPTED
    err = capsys.readouterr().err
    assert "imold check: interrupted by SIGINT" in err and "damaged" not in err


def test_signal_after_the_outputs_are_placed_keeps_the_result(tmp_path, monkeypatch, capsys):
    """130 means nothing was written: a signal after the report landed leaves the run's own
    exit code (before: 130 with the report written)."""
    from ImoldWorkbench import cli
    from ImoldWorkbench.app.atomic_write import write_json
    js = str(tmp_path / "r.json")

    def run(args):
        write_json(js, {"done": True})
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        return EXIT_FAILS
    _fake_check(monkeypatch, run)
    assert cli.main(["check", "x.FCStd"]) == EXIT_FAILS
    assert "interrupted" not in capsys.readouterr().err
    assert json.load(open(js)) == {"done": True} and listing(str(tmp_path)) == ["r.json"]


def test_gmsh_import_cannot_be_killed_by_ctrl_c():
    """gmsh's import sets SIGINT to SIG_DFL while it loads (a Ctrl-C then killed the process,
    its temporary folder left): app.interrupts.import_uninterrupted holds the signal and hands
    it to the handler in place afterwards."""
    code = (
        "import importlib, os, signal\n"
        "got = []\n"
        "signal.signal(signal.SIGINT, lambda s, f: got.append(s))\n"
        "real = importlib.import_module\n"
        "def loading(name):\n"
        "    m = real(name)\n"
        "    os.kill(os.getpid(), signal.SIGINT)   # gmsh has set SIG_DFL by now\n"
        "    return m\n"
        "importlib.import_module = loading\n"
        "from ImoldWorkbench.app.interrupts import import_uninterrupted\n"
        "import_uninterrupted('gmsh')\n"
        "importlib.import_module = real\n"
        "assert got == [signal.SIGINT], got\n"
        "assert signal.getsignal(signal.SIGINT) not in (signal.SIG_DFL, signal.SIG_IGN)\n"
        "print('delivered')\n")
    r = subprocess.run([VENV_PYTHON, "-c", code], cwd=REPO, capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "delivered", (r.returncode, r.stderr)
