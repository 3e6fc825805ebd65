"""A rough outline always goes around its seed."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.outline.raster import rasterize
from pipeline.outline.rough import RoughOutlineParams, rough_outline
from pipeline.outline.threshold import LabThreshold, RGBBoxThreshold

DARK, PALE = (40, 25, 20), (210, 200, 190)
BOX = RoughOutlineParams(threshold=RGBBoxThreshold((0, 0, 0), (60, 60, 60)))


def ring_with_an_island() -> np.ndarray:
    """A dark ring (the muscle) around a pale hole holding a small dark island above the seed."""
    yy, xx = np.mgrid[:120, :120]
    r = np.hypot(xx - 60, yy - 60)
    image = np.empty((120, 120, 3), np.uint8)
    image[:] = PALE
    image[(r > 20) & (r < 45)] = DARK
    image[(np.abs(xx - 60) <= 3) & (np.abs(yy - 55) <= 3)] = DARK  # the island, inside the hole
    return image


def test_the_border_taken_is_the_one_around_the_seed_not_an_island_on_the_ray():
    image = ring_with_an_island()
    seed = (60, 95)  # in the ring, below the hole: the anterior ray crosses the hole and the island
    found = rough_outline(image, seed, params=BOX)
    mask = rasterize(found.outline, image.shape[:2])
    assert mask[seed[1], seed[0]]
    ring = (image == DARK).all(axis=2)
    assert mask[ring].mean() > 0.95 and found.outline.area_px > 4000


@pytest.mark.slow
def test_the_real_slice_at_a_loose_distance_keeps_the_seed_inside(real_slice_path):
    from pipeline.io.images import load_image

    image = load_image(real_slice_path)
    seed = (390, 275)  # the arm's muscle
    for distance in (40.0, 42.5):
        try:
            found = rough_outline(image, seed, params=RoughOutlineParams(threshold=LabThreshold(distance=distance)))
        except MuscleBenchError:
            continue
        assert rasterize(found.outline, image.shape[:2])[seed[1], seed[0]], distance
    with pytest.raises(MuscleBenchError):
        rough_outline(image, seed, params=RoughOutlineParams(threshold=LabThreshold(distance=60.0)))
