"""The shared surfaces of the surface tests."""

import numpy as np
import pytest
import pyvista as pv


@pytest.fixture(scope="module")
def ellipsoid():
    sphere = pv.Sphere(radius=1.0, theta_resolution=120, phi_resolution=120).triangulate().clean()
    sphere.points = sphere.points * np.array([20.0, 12.0, 40.0])
    return sphere
