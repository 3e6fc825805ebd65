"""Propagation and interpolation on a hand-made moving ellipse."""

import numpy as np

from pipeline.outline.propagate import propagate_outline
from pipeline.outline.raster import outline_from_mask, rasterize
from pipeline.phantom.evaluate import dice


def _ellipse(shape, cx, cy, a, b):
    yy, xx = np.mgrid[: shape[0], : shape[1]]
    return ((xx - cx) / a) ** 2 + ((yy - cy) / b) ** 2 < 1


def _image(mask):
    img = np.empty((*mask.shape, 3), np.uint8)
    img[:] = (168, 146, 95)
    img[mask] = (62, 37, 27)
    return img


def test_propagation_follows_a_moving_muscle_and_stops_when_it_ends():
    shape = (80, 100)
    m0, m1 = _ellipse(shape, 40, 40, 20, 14), _ellipse(shape, 43, 41, 21, 13)
    step = propagate_outline(_image(m1), outline_from_mask(m0), previous_image=_image(m0))
    assert step.ok and dice(rasterize(step.outline, shape), m1) > 0.97
    assert step.outline.status == "propagated"
    gone = propagate_outline(_image(np.zeros(shape, bool)), outline_from_mask(m0), previous_image=_image(m0))
    assert not gone.ok and "stopped" in gone.message


def test_an_ending_muscle_keeps_its_tip_not_the_neighbour_spreading_into_its_place():
    shape = (90, 90)
    prev = _ellipse(shape, 40, 40, 16, 16)
    neighbour_before = _ellipse(shape, 40, 75, 30, 16) & ~_ellipse(shape, 40, 40, 19, 19)
    tip = _ellipse(shape, 38, 30, 2.5, 2.5)
    neighbour_after = _ellipse(shape, 40, 70, 32, 20) & ~_ellipse(shape, 40, 30, 6, 6)  # has moved up into the gap
    step = propagate_outline(
        _image(tip | neighbour_after), outline_from_mask(prev), previous_image=_image(prev | neighbour_before)
    )
    assert (neighbour_after & prev).sum() > 2 * tip.sum()  # the strip overlaps the previous outline more
    assert step.ok, step.message
    assert np.array_equal(rasterize(step.outline, shape), tip)
