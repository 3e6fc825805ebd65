"""The tendon fraction of each cross-section from mask volumes."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.slicing.planes import slice_mesh
from pipeline.slicing.tendon import tendon_fractions


def test_tendon_fractions_half_tendon_cylinder():
    pixel, spacing = 0.5, 1.0
    affine = np.array([[pixel, 0, 0, 0], [0, pixel, 0, 0], [0, 0, -spacing, 0], [0, 0, 0, 1]], float)
    K, H, W = 21, 40, 40
    k, row, col = np.meshgrid(np.arange(K), np.arange(H), np.arange(W), indexing="ij")
    x, y = col * pixel, row * pixel
    c = 10.25  # on a voxel border, so the half-disk is exact in voxels
    muscle = (x - c) ** 2 + (y - c) ** 2 <= 16
    tendon = muscle & (x < c)
    mesh = (
        pv.Cylinder(center=(c, c, -10), direction=(0, 0, 1), radius=4.0, height=16, resolution=96).triangulate().clean()
    )
    slices = [slice_mesh(mesh, (c, c, z), (0, 0.2, 1)) for z in (-6.0, -10.0, -14.0)]
    fractions = tendon_fractions(slices, tendon, muscle, affine)
    np.testing.assert_allclose(fractions, 0.5, atol=0.03)
    quarter = tendon_fractions(slices, muscle & (x < c) & (y < c), muscle, affine)
    np.testing.assert_allclose(quarter, 0.25, atol=0.03)
    np.testing.assert_array_equal(tendon_fractions(slices, np.zeros_like(muscle), muscle, affine), 0.0)
    with pytest.raises(MuscleBenchError, match="one shape"):
        tendon_fractions(slices, tendon[:-1], muscle, affine)
    with pytest.raises(MuscleBenchError, match="invertible"):
        tendon_fractions(slices, tendon, muscle, np.zeros((4, 4)))


# --- bad input ---------------------------------------------------------------
