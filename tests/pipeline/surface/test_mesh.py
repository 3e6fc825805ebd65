"""Measures of a triangle mesh: faces, volume, topology, area samples and distances."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.surface.mesh import SurfaceDistance, mesh_topology, mesh_volume, polydata, sample_surface, triangles_of


def test_faces_round_trip_and_non_triangles_are_refused():
    sphere = pv.Sphere(radius=3.0)
    faces = triangles_of(sphere)
    again = polydata(sphere.points, faces)
    np.testing.assert_array_equal(triangles_of(again), faces)
    assert mesh_volume(again) == pytest.approx(4 / 3 * np.pi * 27, rel=0.02)
    topo = mesh_topology(again)
    assert topo["closed"] and topo["manifold"] and topo["components"] == 1 and topo["euler"] == 2
    assert triangles_of(pv.PolyData(np.zeros((3, 3)))).shape == (0, 3)
    with pytest.raises(MuscleBenchError, match="triangles only"):
        triangles_of(pv.Plane())


def test_surface_distance_is_exact_on_a_sphere():
    sphere = pv.Sphere(radius=10.0, theta_resolution=120, phi_resolution=120).triangulate()
    rng = np.random.default_rng(3)
    v = rng.normal(size=(2000, 3))
    v /= np.linalg.norm(v, axis=1, keepdims=True)
    offsets = rng.uniform(-2.0, 2.0, size=(2000, 1))
    d = SurfaceDistance(sphere)(v * (10.0 + offsets))
    np.testing.assert_allclose(d, np.abs(offsets[:, 0]), atol=0.01)


def test_area_samples_lie_on_the_surface_and_spread_by_area():
    box = pv.Box(bounds=(0, 4, 0, 1, 0, 1)).triangulate()
    pts = sample_surface(box, 20000, seed=1)
    on_big_faces = (
        np.isclose(pts[:, 1], 0) | np.isclose(pts[:, 1], 1) | np.isclose(pts[:, 2], 0) | np.isclose(pts[:, 2], 1)
    )
    # 4 faces of 4 mm^2 and 2 of 1 mm^2: 16/18 of the samples on the long faces
    assert on_big_faces.mean() == pytest.approx(16 / 18, abs=0.02)
