import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.outline.colour import seed_reference
from pipeline.outline.threshold import (
    DEFAULT_THRESHOLD,
    LabThreshold,
    NeighbourhoodBoxThreshold,
    RGBBoxThreshold,
    accept_pixels,
    threshold_from_dict,
    threshold_to_dict,
)


def test_round_trip_and_validation():
    for th in (RGBBoxThreshold(), NeighbourhoodBoxThreshold(k=2.0), LabThreshold(distance=10, prefilter="median")):
        assert threshold_from_dict(threshold_to_dict(th)) == th
    with pytest.raises(MuscleBenchError, match="pre-filter"):
        LabThreshold(prefilter="gauss")
    with pytest.raises(MuscleBenchError, match="lo"):
        RGBBoxThreshold(lo=(60, 0, 0))
    with pytest.raises(MuscleBenchError, match="kind"):
        threshold_from_dict({"kind": "magic"})


def test_lab_separates_muscle_from_fat():
    image = np.zeros((10, 20, 3), np.uint8)
    image[:, :10] = (62, 37, 27)
    image[:, 10:] = (168, 146, 95)
    ref = seed_reference(image, (5, 3), 2)
    acc = accept_pixels(image, DEFAULT_THRESHOLD, ref)
    assert acc[:, :10].all() and not acc[:, 10:].any()
    assert not accept_pixels(image, RGBBoxThreshold(), None)[:, :10].any()  # the thesis box misses this muscle


def test_seed_reference_on_a_thin_rim_keeps_the_seed_colour():
    # a 3 px stripe of muscle between light tendon (left) and fat (right): the plain mean of the
    # 11 x 11 patch mixes the three and rejects the very pixel clicked; the mean shift does not
    image = np.zeros((20, 20, 3), np.uint8)
    image[:, :9] = (190, 185, 200)
    image[:, 9:12] = (62, 37, 27)
    image[:, 12:] = (168, 146, 95)
    plain = seed_reference(image, (10, 10), 5)
    assert not accept_pixels(image, DEFAULT_THRESHOLD, plain)[10, 10]
    shifted = seed_reference(image, (10, 10), 5, within=DEFAULT_THRESHOLD.distance)
    assert shifted.n_pixels == 33
    assert np.allclose(shifted.mean_rgb, (62, 37, 27))
    acc = accept_pixels(image, DEFAULT_THRESHOLD, shifted)
    assert acc[:, 9:12].all() and acc.sum() == 60
    uniform = np.full((20, 20, 3), (62, 37, 27), np.uint8)
    assert seed_reference(uniform, (10, 10), 5, within=18.0) == seed_reference(uniform, (10, 10), 5)
