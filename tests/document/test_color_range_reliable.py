"""The automatic colour range leaves out the setup's unreliable triangles (UnreliableFacets):
a sliver below the mesh resolution must not stretch the bar so far that the part is one colour."""

import numpy as np

from ImoldWorkbench.app import color_fields


def test_unreliable_outlier_left_out_of_the_range():
    v = np.array([1.1, 1.6, 2.4, 20.1, 1.3])           # 20.1: a sliver's areal stretch
    assert color_fields.auto_range(v, "Areal stretch") == (1.0, 20.1)
    assert color_fields.auto_range(v, "Areal stretch", ignore=[3]) == (1.0, 2.4)
    # the thinnest spot is the sliver's too: a thickness range from the reliable ones
    t = 0.75 / v
    lo, hi = color_fields.auto_range(t, "Thickness", ignore=[3])
    assert np.isclose(lo, 0.75 / 2.4) and np.isclose(hi, 0.75 / 1.1)


def test_ignore_all_or_out_of_range_indices_keeps_the_data_range():
    v = np.array([1.2, 3.0])
    assert color_fields.auto_range(v, "Areal stretch", ignore=[0, 1]) == (1.0, 3.0)
    assert color_fields.auto_range(v, "Areal stretch", ignore=[7, -1]) == (1.0, 3.0)
    assert color_fields.auto_range(v, "Areal stretch", ignore=[]) == (1.0, 3.0)


def test_ignored_values_get_the_end_colour():
    v = np.array([1.0, 2.0, 20.0])
    lo, hi = color_fields.auto_range(v, "Areal stretch", ignore=[2])
    rgb = color_fields.map_colors(v, lo, hi)
    assert np.allclose(rgb[2], rgb[1])                  # clipped to the top colour (red)
    assert np.allclose(rgb[1], [1.0, 0.0, 0.0])
