"""gui.selection.object_error: the short error a GUI command reports for a failed setup drops
the status prefix (objects/setup_errors.status_text writes "ERROR: " or "CANCELLED: "; older
files "Failed: "), keeping the reason itself. Truth: the StatusMessage FreeCAD stored."""

import pytest


@pytest.fixture
def failed_setup(fc_doc):
    import ImoldWorkbench.api as imold
    from fc_molds import add_mold, hemisphere
    s = imold.make_forming_setup(fc_doc, add_mold(fc_doc, hemisphere(30.0)), mesh_size=6.0)
    fc_doc.recompute()
    assert s.State == ["Up-to-date"], s.StatusMessage
    s.Margin = 0            # a user error: the recompute fails with a reason
    fc_doc.recompute()
    assert "Invalid" in s.State or "Error" in s.State, s.State
    return s


def test_error_prefix_is_stripped(failed_setup):
    from ImoldWorkbench.gui.selection import object_error
    s = failed_setup
    assert s.StatusMessage.startswith("ERROR: "), s.StatusMessage
    assert object_error(s) == s.StatusMessage[len("ERROR: "):]
    assert "argin" in object_error(s)          # the reason names the bad property


@pytest.mark.parametrize("prefix", ["CANCELLED: ", "Failed: ", "error:"])
def test_other_prefixes_are_stripped_once(failed_setup, prefix):
    from ImoldWorkbench.gui.selection import object_error
    s = failed_setup
    s.StatusMessage = prefix + "ERROR: kept"   # only the first prefix goes
    assert object_error(s) == "ERROR: kept"


def test_an_object_without_error_has_none(fc_doc):
    from ImoldWorkbench.gui.selection import object_error
    from fc_molds import add_mold, hemisphere
    assert object_error(add_mold(fc_doc, hemisphere(30.0))) is None
