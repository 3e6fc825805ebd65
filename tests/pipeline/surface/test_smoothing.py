"""The thesis' polynomial patch smoothing and the windowed-sinc alternative."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface.extract import SurfaceParams, extract_surface
from pipeline.surface.mesh import mesh_volume, signed_volume, triangles_of
from pipeline.surface.smoothing import (
    SmoothingParams,
    polynomial_patch_smooth,
    smooth_mesh,
)
from pipeline.surface.volume import crop_mask_stack

PX, SPACING, Z0 = 0.66, 4.0, 60.0
CENTRE, RADIUS, HALF = np.array([26.0, 26.0, 2.0]), 12.0, 20.0


def capsule_distance(points):
    """Signed distance to a capsule along z (radius 12 mm, cylinder 40 mm long)."""
    p = np.asarray(points, float)
    dz = np.clip(np.abs(p[:, 2] - CENTRE[2]) - HALF, 0, None)
    return np.sqrt((p[:, 0] - CENTRE[0]) ** 2 + (p[:, 1] - CENTRE[1]) ** 2 + dz**2) - RADIUS


@pytest.fixture(scope="module")
def raw_capsule():
    k = np.arange(30)
    rows, cols = np.mgrid[0:80, 0:80]
    z = (Z0 - k * SPACING)[:, None, None]
    pts = np.stack(np.broadcast_arrays(cols[None] * PX, rows[None] * PX, z), axis=-1).reshape(-1, 3)
    mask = (capsule_distance(pts) <= 0).reshape(30, 80, 80)
    affine = np.array([[PX, 0, 0, 0], [0, PX, 0, 0], [0, 0, -SPACING, Z0], [0, 0, 0, 1]])
    return extract_surface(crop_mask_stack(mask, affine), params=SurfaceParams(method="flying-edges")).mesh


@pytest.mark.parametrize("patch_points", [None, 40])
def test_patch_fit_is_a_jacobi_step_independent_of_vertex_order(raw_capsule, patch_points):
    p = np.asarray(raw_capsule.points)
    f = triangles_of(raw_capsule)
    perm = np.random.default_rng(7).permutation(p.shape[0])
    inverse = np.argsort(perm)
    direct = polynomial_patch_smooth(p, f, radius=3.5, patch_points=patch_points)
    shuffled = polynomial_patch_smooth(p[perm], inverse[f], radius=3.5, patch_points=patch_points)
    np.testing.assert_allclose(shuffled[inverse], direct, atol=1e-8)
    assert np.max(np.linalg.norm(direct - p, axis=1)) > 0.2  # it did move the staircase


@pytest.mark.slow
def test_patch_fit_keeps_a_smooth_sphere_in_place():
    sphere = pv.Sphere(radius=30.0, theta_resolution=150, phi_resolution=150).triangulate().clean()
    p = np.asarray(sphere.points)
    new = polynomial_patch_smooth(p, triangles_of(sphere), radius=4.0)
    # a quadratic fits a 30 mm sphere over a 4 mm patch to r^4 / (8 R^3) ~ 1e-3 mm
    assert np.max(np.abs(np.linalg.norm(new, axis=1) - 30.0)) < 0.01


@pytest.mark.parametrize("patch_points", [None, 40])
def test_thesis_smoothing_brings_the_staircase_closer_to_the_true_surface(raw_capsule, patch_points):
    result = smooth_mesh(raw_capsule, params=SmoothingParams(patch_points=patch_points))
    rms_raw = np.sqrt(np.mean(capsule_distance(raw_capsule.points) ** 2))
    rms_smooth = np.sqrt(np.mean(capsule_distance(result.mesh.points) ** 2))
    assert rms_smooth < 0.7 * rms_raw
    assert [p["radius_mm"] for p in result.passes] == [3.0, 3.5, 4.0]
    true_volume = np.pi * RADIUS**2 * 2 * HALF + 4 / 3 * np.pi * RADIUS**3
    assert mesh_volume(result.mesh) == pytest.approx(true_volume, rel=0.01)
    # the reported changes chain up to the total change
    total = np.prod([1 + p["volume_change_pct"] / 100 for p in result.passes])
    assert total == pytest.approx(mesh_volume(result.mesh) / mesh_volume(raw_capsule), rel=1e-9)
    moved = np.linalg.norm(result.mesh.points - raw_capsule.points, axis=1).max()
    assert max(p["max_displacement_mm"] for p in result.passes) <= moved + 1e-9


def test_sinc_and_none(raw_capsule):
    sinc = smooth_mesh(raw_capsule, params=SmoothingParams(method="sinc"))
    assert len(sinc.passes) == 1 and sinc.passes[0]["name"] == "windowed sinc"
    assert sinc.mesh.n_points == raw_capsule.n_points
    assert sinc.passes[0]["max_displacement_mm"] > 0.1
    none = smooth_mesh(raw_capsule, params=SmoothingParams(method="none"))
    np.testing.assert_array_equal(none.mesh.points, raw_capsule.points)
    assert signed_volume(sinc.mesh.points, triangles_of(sinc.mesh)) > 0
    assert sinc.volume_mm3 == pytest.approx(mesh_volume(sinc.mesh), rel=1e-12)
    given = smooth_mesh(raw_capsule, params=SmoothingParams(method="sinc"), volume_mm3=mesh_volume(raw_capsule))
    assert given.passes == sinc.passes


def test_cancel_stops_inside_the_passes(raw_capsule):
    calls = []

    def cancelled():
        calls.append(1)
        return len(calls) > 2

    with pytest.raises(CancelledError):
        smooth_mesh(raw_capsule, params=SmoothingParams(), cancelled=cancelled)


def test_bad_params():
    with pytest.raises(MuscleBenchError, match="smoothing method"):
        SmoothingParams(method="laplace")
    with pytest.raises(MuscleBenchError, match="radii"):
        SmoothingParams(radii=(3.0, -1.0))
    with pytest.raises(MuscleBenchError, match="patch_points"):
        SmoothingParams(patch_points=3)
    with pytest.raises(MuscleBenchError, match="pass band"):
        SmoothingParams(sinc_pass_band=0.0)
