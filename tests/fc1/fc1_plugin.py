"""pytest plugin of the FreeCAD 1.0 tier (tools/fc1_tests.sh, ``-p fc1_plugin``): inside the
Debian 13 root only Debian's packages exist, so a test that needs a library the project's venv
gets from pip (libigl, cadquery, gerbonara, scikit-sparse, cholespy) is reported as skipped with
that reason instead of failing (at collection, a module-level import, or in the test itself)."""

import pytest

VENV_ONLY = {"igl": "libigl", "cadquery": "cadquery", "OCP": "cadquery (OCP)",
             "gerbonara": "gerbonara", "sksparse": "scikit-sparse", "cholespy": "cholespy"}


def _missing(excinfo):
    if excinfo is None or not excinfo.errisinstance(ImportError):
        return None
    name = (getattr(excinfo.value, "name", None) or "").split(".")[0]
    return VENV_ONLY.get(name)


def _reason(lib):
    return "needs %s, a pip package of the project venv (not in Debian 13): not run in the " \
           "FreeCAD 1.0 tier" % lib


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    outcome = yield
    rep = outcome.get_result()
    if rep.failed and getattr(rep, "longrepr", None) is not None:
        text = str(rep.longrepr)
        for mod, lib in VENV_ONLY.items():
            if "No module named '%s'" % mod in text:
                rep.outcome = "skipped"
                rep.longrepr = (str(collector.path), 0, "Skipped: " + _reason(lib))
                rep.result = []
                break


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    rep = outcome.get_result()
    lib = _missing(call.excinfo) if rep.failed else None
    if lib:
        rep.outcome = "skipped"
        rep.longrepr = (str(item.path), item.location[1] or 0, "Skipped: " + _reason(lib))
