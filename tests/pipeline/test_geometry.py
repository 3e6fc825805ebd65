import numpy as np
import pytest

from pipeline.geometry import (
    cardinal_segments,
    cardinal_weights,
    loop_moments,
    point_in_ring,
    ring_signed_area,
    self_intersection,
    signed_distance,
)

SQUARE = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]])  # clockwise on screen (y down)


def test_ring_area_is_signed_by_orientation():
    assert ring_signed_area(SQUARE) == pytest.approx(12.0)
    assert ring_signed_area(SQUARE[::-1]) == pytest.approx(-12.0)


def test_point_in_ring_counts_edges_as_inside():
    assert point_in_ring(np.array([2.0, 1.5]), SQUARE)
    assert point_in_ring(np.array([4.0, 1.0]), SQUARE)
    assert not point_in_ring(np.array([5.0, 1.0]), SQUARE)


def test_self_intersection_names_the_crossing_edges():
    bowtie = np.array([[0.0, 0.0], [4.0, 3.0], [4.0, 0.0], [0.0, 3.0]])
    assert self_intersection(bowtie) == (0, 2)
    assert self_intersection(SQUARE) is None


def test_signed_distance_is_negative_inside_and_edge_shift_is_half_a_pixel():
    mask = np.zeros((9, 9), bool)
    mask[2:7, 2:7] = True
    d = signed_distance(mask)
    assert d[4, 4] == -3.0 and d[4, 0] == 2.0
    assert signed_distance(mask, at_pixel_edges=True)[4, 0] == 1.5
    assert signed_distance(mask, sampling=(2.0, 1.0))[0, 4] == 4.0
    assert np.isinf(signed_distance(np.zeros((3, 3), bool))).all()


def test_catmull_rom_weights_sum_to_one_and_pass_through_the_points():
    t = np.linspace(0, 1, 11, dtype=np.float32)
    w = cardinal_weights(t)
    assert w.dtype == np.float32
    np.testing.assert_allclose(w.sum(axis=-1), 1.0, atol=1e-6)
    np.testing.assert_allclose(w[0], [0, 1, 0, 0], atol=1e-7)
    np.testing.assert_allclose(w[-1], [0, 0, 1, 0], atol=1e-7)
    # on equally spaced collinear points the Catmull-Rom spline is the straight line, evenly
    p = [np.array([[float(i), 2.0 * i]]) for i in range(4)]
    out = cardinal_segments(*p, t.astype(float)[:, None])
    np.testing.assert_allclose(out[:, 0], np.column_stack([1 + t, 2 + 2 * t]), atol=1e-6)


def test_loop_moments_give_the_area_and_centroid_of_a_non_convex_loop():
    # an L of three unit squares in the plane z = 2, anticlockwise seen from +z
    xy = np.array([[0, 0], [2, 0], [2, 1], [1, 1], [1, 2], [0, 2]], float)
    loop = np.column_stack([xy, np.full(len(xy), 2.0)])
    area, centroid, offset = loop_moments(loop, np.array([0.0, 0.0, 1.0]))
    assert area == pytest.approx(3.0)
    np.testing.assert_allclose(centroid, [5 / 6, 5 / 6, 2.0])
    np.testing.assert_allclose(offset, loop.mean(axis=0))
    assert loop_moments(loop, np.array([0.0, 0.0, -1.0]))[0] == pytest.approx(-3.0)


@pytest.mark.slow
def test_self_intersection_of_a_large_ring_in_bounded_blocks(monkeypatch):
    import pipeline.geometry as geometry

    t = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    circle = np.column_stack([np.cos(t), np.sin(t)])
    monkeypatch.setattr(geometry, "_PAIRS_PER_BLOCK", 200_000)
    assert geometry.self_intersection(circle) is None
    bow = circle.copy()
    bow[2500:2600] = bow[2500:2600][::-1] * [1, -1]
    hit = geometry.self_intersection(bow)
    assert hit is not None
    i, j = hit
    assert geometry.segments_cross(bow[i], bow[(i + 1) % 5000], bow[j], bow[(j + 1) % 5000])
