"""The thesis tracer and the rough outline."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import rgb_to_lab
from pipeline.outline.raster import rasterize
from pipeline.outline.rough import (
    RoughOutlineParams,
    ray_starts,
    rough_outline,
    trace_border,
)
from pipeline.outline.threshold import THESIS_THRESHOLD


def test_tracer_starts_above_seed_and_runs_clockwise():
    mask = np.zeros((10, 10), bool)
    mask[3:7, 2:8] = True
    (start,) = ray_starts(mask, (5, 4))
    assert start == 3
    ring = trace_border(mask, (start, 4))
    assert tuple(ring[0]) == (4.0, 2.5)  # midpoint of the top edge of the first accepted pixel
    assert ring[1][0] > ring[0][0]  # heads to the right
    assert 0.5 * np.sum(ring[:, 0] * np.roll(ring[:, 1], -1) - np.roll(ring[:, 0], -1) * ring[:, 1]) == pytest.approx(
        24 - 0.5
    )


def test_ray_past_a_hole_finds_outer_border():
    image = np.full((30, 30, 3), 200, np.uint8)
    image[5:25, 5:25] = 20
    image[12:14, 14:17] = 200  # a rejected island above the seed
    r = rough_outline(image, (15, 20), params=RoughOutlineParams(threshold=THESIS_THRESHOLD, fill_holes_px=0))
    assert r.start == (15.0, 4.0)
    assert r.outline.regions[0].holes and rasterize(r.outline, (30, 30)).sum() == 400 - 6


def test_bad_seeds_and_threshold_accepting_everything():
    image = np.full((30, 30, 3), 20, np.uint8)
    image[0:3] = 200
    with pytest.raises(MuscleBenchError, match="outside"):
        rough_outline(image, (40, 3))
    with pytest.raises(MuscleBenchError, match="rejects"):
        rough_outline(image, (5, 1), params=RoughOutlineParams(threshold=THESIS_THRESHOLD))
    with pytest.raises(MuscleBenchError, match="nearly everything"):
        rough_outline(image, (15, 15), params=RoughOutlineParams(threshold=THESIS_THRESHOLD))


def test_real_arm_outline_stays_in_muscle(tmp_path, real_slice_path):
    import cv2

    from pipeline.io.images import load_image, save_png
    from pipeline.io.study import Study

    study = Study.create(tmp_path / "real", "real", [load_image(real_slice_path)], pixel_mm=0.33, slice_spacing_mm=1.0)
    image = study.image(0)
    r = rough_outline(image, (390, 275))
    mask = rasterize(r.outline, study.shape)
    pixels = image[mask].astype(float)
    assert 20000 < mask.sum() < 40000
    assert np.all(np.abs(pixels.mean(axis=0) - (62, 37, 27)) < 12)
    lab = rgb_to_lab(image[mask].reshape(-1, 1, 3)).reshape(-1, 3)
    assert (lab[:, 0] > 40).mean() < 0.01  # fat, gelatin-lit and bone pixels are light
    assert (lab[:, 2] < -10).mean() < 0.01  # gelatin is blue
    crop = image[160:580, 270:570].copy()
    for ring in r.outline.regions[0].rings:
        cv2.polylines(crop, [np.round(ring - (270, 160)).astype(np.int32).reshape(-1, 1, 2)], True, (0, 255, 0), 1)
    save_png(tmp_path / "real_outline.png", cv2.resize(crop, (600, 840), interpolation=cv2.INTER_NEAREST))
