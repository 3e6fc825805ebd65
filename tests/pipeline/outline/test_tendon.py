import math

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.outline.annotations import muscle_lightness
from pipeline.outline.tendon import TENDON_CONTRAST, TENDON_LIGHTNESS, judge_tendon_sample
from pipeline.outline.threshold import sample_tendon_colour


def test_sample_must_be_lighter_than_the_muscle_by_the_contrast():
    assert judge_tendon_sample(40.0 + TENDON_CONTRAST, 40.0) == "accepted"
    assert judge_tendon_sample(40.0 + TENDON_CONTRAST - 0.01, 40.0) == "not lighter than the muscle"
    assert judge_tendon_sample(30.0, 40.0) == "not lighter than the muscle"
    assert judge_tendon_sample(45.0, 40.0, contrast=5.0) == "accepted"


def test_without_the_muscle_the_sample_must_reach_tendon_lightness():
    assert TENDON_LIGHTNESS > 0
    assert judge_tendon_sample(TENDON_LIGHTNESS, None) == "accepted"
    assert judge_tendon_sample(TENDON_LIGHTNESS - 0.5, None) == "darker than tendon"
    assert judge_tendon_sample(20.0, None, min_lightness=15.0) == "accepted"


@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_non_finite_lightness_is_bad_input(bad):
    with pytest.raises(MuscleBenchError, match="sample_lightness"):
        judge_tendon_sample(bad, 40.0)
    with pytest.raises(MuscleBenchError, match="muscle_lightness"):
        judge_tendon_sample(60.0, bad)


def test_sampled_colours_of_a_light_band_and_a_dark_muscle():
    """A light band beside a dark red muscle: the band's sample is tendon, the muscle's is not."""
    image = np.zeros((40, 60, 3), np.uint8)
    image[:, :30] = (120, 30, 30)
    image[:, 30:] = (225, 215, 205)
    muscle_l = muscle_lightness(image, None, (10.0, 20.0))
    light = sample_tendon_colour(image, (45, 20), prefilter="none").mean_lab[0]
    dark = sample_tendon_colour(image, (10, 20), prefilter="none").mean_lab[0]
    assert muscle_l == pytest.approx(dark, abs=1.0)
    assert judge_tendon_sample(light, muscle_l) == "accepted"
    assert judge_tendon_sample(dark, muscle_l) == "not lighter than the muscle"
