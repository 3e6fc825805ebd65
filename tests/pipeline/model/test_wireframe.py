"""Wireframe construction: loop order, area-exact resampling, placement."""

import numpy as np
import pytest

from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle, polygon_area_mm2
from pipeline.model.pose import pose
from pipeline.model.slabs import slab_volumes
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.wireframe import (
    build_wireframe,
    gap_volume,
    is_simple_loop,
    order_loop,
    placement_coefficients,
)


def _cylinder(planes=5, points=12, radius=10.0, length=100.0, tendon=None, shuffle=False):
    rng = np.random.default_rng(1)
    result = []
    for j, z in enumerate(np.linspace(0.0, -length, planes)):
        theta = np.linspace(0, 2 * np.pi, points, endpoint=False)
        ring = np.stack([radius * np.cos(theta), radius * np.sin(theta), np.full(points, z)], axis=1)
        if shuffle:
            ring = ring[rng.permutation(points)]
        m = np.eye(4)
        m[2, :3] = (0, 0, -1)
        result.append(
            Plane(
                points=ring,
                offset=ring.mean(0),
                matrix=m,
                centroid=np.array([0, 0, z]),
                tendon=0.0 if tendon is None else tendon[j],
            )
        )
    return PointsMuscle("cylinder", result)


@pytest.fixture(scope="module")
def library():
    return make_synthetic_library(8, seed=3)


def test_resampled_end_planes_keep_measured_area_exactly(library):
    for muscle in library:
        wf = build_wireframe(muscle, lat=15, long=12)
        for s, plane in ((0, muscle.planes[0]), (-1, muscle.planes[-1])):
            rel = wf.vertices[s] - wf.centres[s]
            area = 0.5 * np.cross(rel, np.roll(rel, -1, axis=0)).sum(0) @ wf.frames[s, 2]
            assert area == pytest.approx(polygon_area_mm2(plane.points), rel=1e-9)


def test_rest_volume_does_not_depend_on_the_longitudinal_resolution(library):
    """With one slice inside each gap between planes the rest solid holds
    what it holds with sixty slices (the ruled surface alone
    falls short by a few tenths of a percent there); the planes' slices do
    not move, and the volume is the slabs' sum."""
    for muscle in library[:2]:
        p = len(muscle.planes)
        coarse = build_wireframe(muscle, lat=24, long=2 * p - 1)
        fine = build_wireframe(muscle, lat=24, long=60)
        assert gap_volume(coarse.vertices, coarse.centres) == pytest.approx(
            gap_volume(fine.vertices, fine.centres), rel=2e-4
        )
        np.testing.assert_allclose(coarse.vertices[coarse.plane_slices], fine.vertices[fine.plane_slices], atol=1e-9)
        rest = pose(coarse, coarse.origin, coarse.insertion)
        ext = np.moveaxis(rest.vertices - coarse.origin, -1, 0)[None]
        slabs = slab_volumes(ext, (rest.centres - coarse.origin)[None], rest.slice_normals[None], np.zeros((1, 2)))
        assert slabs.sum() == pytest.approx(gap_volume(coarse.vertices, coarse.centres), rel=1e-9)


def test_strips_start_at_one_reference_angle_and_run_counter_clockwise(library):
    wf = build_wireframe(library[1], lat=20, long=20)
    assert np.abs(wf.angles[:, 0]).max() < 1e-3
    steps = np.mod(np.diff(wf.angles, axis=1), 2 * np.pi)
    assert np.all(steps < np.pi)
    assert np.all(wf.radii > 0)


def test_shuffled_points_are_put_in_angle_order():
    ordered = build_wireframe(_cylinder(), lat=12, long=5)
    shuffled = build_wireframe(_cylinder(shuffle=True), lat=12, long=5)
    assert np.allclose(ordered.vertices, shuffled.vertices, atol=1e-9)
    plane = _cylinder(shuffle=True).planes[0]
    loop = order_loop(plane, np.array([0.0, 0.0, -1.0]))
    assert is_simple_loop(loop[:, :2])
    assert not is_simple_loop(plane.points[:, :2])


def test_cylinder_wireframe_is_a_cylinder():
    wf = build_wireframe(_cylinder(), lat=16, long=9)
    assert wf.rest_length_mm == pytest.approx(100.0)
    assert np.allclose(wf.rest_positions, np.linspace(0, 100, 9))
    assert np.allclose(wf.centres[:, :2], 0, atol=1e-12)
    area = 0.5 * 12 * 10.0**2 * np.sin(2 * np.pi / 12)
    rel = wf.vertices - wf.centres[:, None]
    areas = 0.5 * np.einsum("sli,si->s", np.cross(rel, np.roll(rel, -1, axis=1)), wf.frames[:, 2])
    assert np.allclose(areas, area, rtol=1e-9)
    assert np.all(np.abs(wf.radii - 10.0) < 0.2)
    assert np.allclose(wf.rest_depths.sum(), 100.0)


def test_tendon_values_interpolate_linearly():
    wf = build_wireframe(_cylinder(planes=3, tendon=[1.0, 0.0, 0.0]), lat=8, long=5)
    assert np.allclose(wf.tendon, [1.0, 0.5, 0.0, 0.0, 0.0])


def test_placement_is_affine_and_rest_exact():
    rest = np.array([0.0, 1.0, 2.5, 4.0, 6.0, 7.0])
    tendon = np.array([1.0, 0.5, 0.0, 0.0, 0.3, 1.0])
    coef, runs = placement_coefficients(rest, tendon)
    assert runs == (1, 1)
    assert np.allclose(coef[0] + coef[1] * 7.0, rest, atol=1e-12)
    stretched = coef[0] + coef[1] * 10.0
    assert stretched[0] == 0 and stretched[-1] == pytest.approx(10.0)
    # pure tendon slices keep their distance from their end
    assert 10.0 - stretched[-1] == pytest.approx(0.0)
    assert np.all(np.diff(stretched) > 0)


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda m: PointsMuscle(m.name, m.planes[:1]), "at least 2 planes"),
        (lambda m: PointsMuscle(m.name, [m.planes[0], m.planes[0]]), "origin and insertion apart"),
    ],
)
def test_bad_muscles_are_rejected(change, message):
    with pytest.raises(MuscleBenchError, match=message):
        build_wireframe(change(_cylinder()), lat=8, long=8)


def test_nan_points_and_low_resolutions_are_rejected():
    muscle = _cylinder()
    muscle.planes[2].points[3, 1] = np.nan
    with pytest.raises(MuscleBenchError, match="plane 2: expected finite points"):
        build_wireframe(muscle)
    for lat, long in ((2, 10), (10, 2)):
        with pytest.raises(MuscleBenchError, match="resolution an integer >= 3, got 2"):
            build_wireframe(_cylinder(), lat=lat, long=long)
