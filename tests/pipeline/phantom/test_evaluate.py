import numpy as np
import pytest

from pipeline.phantom.evaluate import dice, mean_contour_distance


def test_dice_and_distance_of_shifted_squares():
    a = np.zeros((20, 20), bool)
    a[5:15, 5:15] = True
    b = np.roll(a, 2, axis=1)
    assert dice(a, b) == pytest.approx(0.8)
    assert dice(a, a) == 1.0
    assert 0.25 < mean_contour_distance(a, b, pixel_mm=0.5) < 1.0
    assert mean_contour_distance(a, np.zeros_like(a)) == float("inf")
