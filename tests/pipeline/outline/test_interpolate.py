"""Shape-based interpolation between two outlined slices."""

import numpy as np

from pipeline.io.outlines import MuscleOutlines
from pipeline.outline.interpolate import interpolate_outlines
from pipeline.outline.raster import outline_from_mask, rasterize
from pipeline.phantom.evaluate import dice


def _ellipse(shape, cx, cy, a, b):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return ((xx - cx) / a) ** 2 + ((yy - cy) / b) ** 2 < 1


def test_interpolation_between_two_edited_slices():
    shape = (60, 60)
    a, b = _ellipse(shape, 30, 30, 10, 10), _ellipse(shape, 30, 30, 20, 20)
    o = MuscleOutlines("m", {0: outline_from_mask(a), 2: outline_from_mask(b)})
    filled, reports = interpolate_outlines(o, shape)
    assert [r["slice"] for r in reports] == [1]
    assert dice(rasterize(filled.slices[1], shape), _ellipse(shape, 30, 30, 15, 15)) > 0.95
