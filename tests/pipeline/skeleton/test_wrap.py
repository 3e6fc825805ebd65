"""Depth of points inside OpenSim's wrap solids, against hand values."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.skeleton.wrap import WrapObject, wrap_depth


def placed(rotvec=(0, 0, 0), at=(0, 0, 0)):
    t = np.eye(4)
    t[:3, :3] = Rotation.from_rotvec(rotvec).as_matrix()
    t[:3, 3] = at
    return t


def test_cylinder_depth_is_to_the_side_or_the_nearer_end():
    wrap = WrapObject("c", "cylinder", "b", np.eye(4), {"radius": 10.0, "length": 40.0})
    # the cylinder's axis (local z) turned onto world x, centred at (5, 0, 0)
    ground = placed((0, np.pi / 2, 0), (5, 0, 0))
    points = [[5, 7, 0], [5, 12, 0], [22, 0, 0], [5, 0, 0]]
    depth, normal = wrap_depth(points, wrap, ground)
    np.testing.assert_allclose(depth, [3, 0, 3, 10], atol=1e-12)
    np.testing.assert_allclose(normal[0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(normal[2], [1, 0, 0], atol=1e-12)


def test_sphere_and_torus_depths():
    sphere = WrapObject("s", "sphere", "b", np.eye(4), {"radius": 20.0})
    depth, normal = wrap_depth([[0, 0, 15], [0, 0, 25]], sphere, placed())
    np.testing.assert_allclose(depth, [5, 0])
    np.testing.assert_allclose(normal[0], [0, 0, 1])
    torus = WrapObject("t", "torus", "b", np.eye(4), {"inner_radius": 5.0, "outer_radius": 30.0})
    depth, normal = wrap_depth([[28, 0, 0], [0, 30, 4], [30, 0, 6], [0, 0, 0]], torus, placed())
    np.testing.assert_allclose(depth, [3, 1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(normal[0], [-1, 0, 0], atol=1e-12)


def test_ellipsoid_depth_is_exact_along_its_axes():
    wrap = WrapObject("e", "ellipsoid", "b", np.eye(4), {"radii": [30.0, 20.0, 10.0]})
    ground = placed((0, 0, np.pi / 2), (0, 0, 100))  # local x onto world y
    depth, normal = wrap_depth([[0, 25, 100], [15, 0, 100], [0, 0, 107], [0, 0, 111]], wrap, ground)
    np.testing.assert_allclose(depth, [5, 5, 3, 0], atol=1e-9)
    np.testing.assert_allclose(normal[0], [0, 1, 0], atol=1e-12)


def test_unknown_kind_is_named():
    with pytest.raises(MuscleBenchError, match="cone"):
        WrapObject("x", "cone", "b", np.eye(4))
