"""The slicing benchmark's accuracy figures on a muscle with a tunnel through
it: the slices are the filled outer loops, and the hole volume tells the
filled muscle's error from the model's."""

import numpy as np
import pytest
import pyvista as pv

from app.bench.slice import hole_area_mm2, slicing_accuracy

R, L = 10.0, 80.0
r, LENGTH = 3.0, 60.0


@pytest.fixture(scope="module")
def tunnelled():
    """A cylinder (radius 10, length 80 along z) with a closed tunnel
    (radius 3, length 60) through its middle, on its axis."""
    outer = pv.Cylinder(radius=R, height=L, direction=(0, 0, 1), resolution=120).triangulate().subdivide(2)
    tunnel = pv.Cylinder(radius=r, height=LENGTH, direction=(0, 0, 1), resolution=60).triangulate().subdivide(2)
    return (outer + tunnel.flip_faces()).clean()


def test_hole_area_is_the_loops_turning_against_the_largest():
    assert hole_area_mm2((-314.0,)) == 0.0
    assert hole_area_mm2((-314.0, 28.0, -5.0)) == pytest.approx(28.0)
    assert hole_area_mm2((20.0, -300.0)) == pytest.approx(20.0)


def test_a_tunnelled_muscle_is_sliced_filled_and_the_hole_accounted(tunnelled):
    line = np.column_stack([np.zeros(50), np.zeros(50), np.linspace(-L / 2, L / 2, 50)])
    volume = np.pi * (R * R * L - r * r * LENGTH)
    assert abs(tunnelled.volume) == pytest.approx(volume, rel=2e-3)
    row = slicing_accuracy(tunnelled, line, volume, n_planes=12)
    # every slice is the outer loop, even where the line runs through the tunnel
    assert row["max_area_error_pct"] < 0.2
    # the model fills the tunnel: over by its share, which the hole volume accounts for
    share = 100.0 * r * r * LENGTH / (R * R * L - r * r * LENGTH)
    assert row["volume_error_pct"] == pytest.approx(share, abs=1.0)
    assert row["hole_volume_mm3"] == pytest.approx(np.pi * r * r * LENGTH, rel=0.1)
    assert abs(row["filled_volume_error_pct"]) < 1.0
