import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.threshold import (
    DEFAULT_THRESHOLD, LabThreshold, NeighbourhoodBoxThreshold, RGBBoxThreshold, accept_pixels, seed_reference,
    threshold_from_dict, threshold_to_dict,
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
