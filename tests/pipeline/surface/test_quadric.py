"""The quadric collapse machinery: replayed prefixes, flaps, distance bounds, the search's next count."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.surface.mesh import (
    SurfaceDistance,
    mesh_topology,
    polydata,
    triangles_of,
)
from pipeline.surface.quadric import QuadricSequence, local_distance_bound, remove_flaps


def test_replayed_prefix_equals_a_direct_reduction_and_flaps_are_removed(ellipsoid):
    import fast_simplification

    seq = QuadricSequence(ellipsoid, floor=200)
    p, f = seq.reduce(2000)
    q, g = fast_simplification.simplify(np.asarray(ellipsoid.points), triangles_of(ellipsoid), target_count=2000)
    q, g = remove_flaps(q, g)
    np.testing.assert_allclose(p, q, atol=1e-3)  # the replay keeps float32 positions
    np.testing.assert_array_equal(f, g)
    # a flap: triangle (0, 1, 3) twice, hanging from edge 0-1 of a tetrahedron
    tet = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [0.5, -1, 0]], float)
    faces = np.array([[0, 2, 1], [0, 1, 3], [1, 2, 3], [0, 3, 2], [0, 1, 4], [1, 0, 4]])
    points, kept = remove_flaps(tet, faces)
    assert kept.shape == (4, 3) and points.shape == (4, 3)
    topo = mesh_topology(polydata(points, kept))
    assert topo["closed"] and topo["manifold"] and topo["euler"] == 2


def test_local_distance_bound_is_exact_near_the_surface_and_never_below_the_distance(ellipsoid):
    rng = np.random.default_rng(3)
    surface_points = np.asarray(ellipsoid.points)[rng.choice(ellipsoid.n_points, 200, replace=False)]
    near = surface_points + rng.normal(scale=0.05, size=surface_points.shape)
    far = surface_points * 1.8
    exact = SurfaceDistance(ellipsoid)(np.vstack([near, far]))
    bound = local_distance_bound(ellipsoid, np.vstack([near, far]), reach_mm=1.0)
    np.testing.assert_allclose(bound[:200], exact[:200], atol=1e-9)
    assert np.all(bound >= exact - 1e-9)
    with pytest.raises(MuscleBenchError, match="reach"):
        local_distance_bound(ellipsoid, near, reach_mm=0.0)


def test_next_count_takes_the_slope_from_another_sets_trials():
    from pipeline.surface.quadric import next_count

    first = [{"triangles": 1000, "distance_mm": 0.2}]
    # alone: distance ~ 1/count, aimed at 0.9 of the tolerance
    assert next_count(first, 0.1, 1000, 10**6) == pytest.approx(1000 * 0.2 / 0.09, abs=1)
    # the low set measured 0.4 mm at 250 triangles: distance ~ count^-0.5 there
    prior = [{"triangles": 250, "distance_mm": 0.4}, {"triangles": 4000, "distance_mm": 0.05}]
    assert next_count(first, 0.1, 1000, 10**6, prior=prior) == pytest.approx(1000 * (0.2 / 0.09) ** 2, abs=1)
