"""Automatic slicing along a muscle's centreline: convergence, end planes, the axis pull and bad options."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial import cKDTree

from app.bench.slice import bent_capsule
from pipeline.errors import MuscleBenchError
from pipeline.model import wireframe
from pipeline.model.measures import pose_mesh
from pipeline.model.pose import pose
from pipeline.model.wireframe import build_wireframe
from pipeline.slicing.auto import TIP_FRACTION, TIP_SHAPE, AutoSliceParams, _cap_depths, auto_slice


@pytest.fixture(scope="module")
def capsule():
    return bent_capsule()


@pytest.mark.slow
def test_auto_slice_bent_capsule_converges_on_the_arc(capsule):
    mesh, arc = capsule
    result = auto_slice(mesh, 30)
    assert result.converged and result.iterations <= 5
    assert result.history[-1]["max_move_mm"] < 0.1
    # tip to tip along the smoothed centreline, which cuts the bend slightly near the ends
    assert result.history[-1]["length_mm"] == pytest.approx(40 * np.pi / 2 + 10, abs=0.5)
    centroids = result.line_of_action
    assert centroids[0, 2] > centroids[-1, 2]  # superior end first
    body = slice(2, -2)  # the end planes lie in the round tips, where no analytic centreline is defined
    distance = cKDTree(arc).query(centroids[body])[0]
    assert distance.max() < 0.2
    areas = np.array([s.area_mm2 for s in result.slices[body]])
    np.testing.assert_allclose(areas, np.pi * 25, rtol=0.01)
    # the planes are perpendicular to the arc: exactly in the middle, within a few degrees near the ends
    angle = np.arctan2(-centroids[:, 2], centroids[:, 0])
    arc_tangent = np.column_stack([-np.sin(angle), 0 * angle, -np.cos(angle)])
    tilt = np.degrees(np.arccos(np.abs(np.einsum("ij,ij->i", arc_tangent, [s.normal for s in result.slices]))))
    assert tilt[body].max() < 7.0 and tilt[10:20].max() < 1.0
    spacing = np.linalg.norm(np.diff(np.array([s.origin for s in result.slices]), axis=0), axis=1)
    np.testing.assert_allclose(spacing, spacing.mean(), rtol=0.02)
    for s in result.slices[1:-1]:
        assert s.n_loops == 1
    assert all(s.normal @ (b.origin - s.origin) > 0 for s, b in zip(result.slices, result.slices[1:]))
    flipped = auto_slice(mesh, 30, origin="inferior")
    assert flipped.line_of_action[0, 2] < flipped.line_of_action[-1, 2]
    muscle = result.to_muscle("capsule")
    assert len(muscle.planes) == 30 and muscle.length_mm == pytest.approx(
        np.linalg.norm(np.diff(centroids, axis=0), axis=1).sum()
    )


@pytest.mark.slow
def test_auto_slice_few_planes(capsule):
    mesh, arc = capsule
    result = auto_slice(mesh, 6)
    assert result.converged
    assert cKDTree(arc).query(result.line_of_action[1:-1])[0].max() < 0.2


def test_auto_slice_rejects_bad_options_and_meshes(capsule):
    for kwargs, message in [
        ({"n_planes": 1}, "n_planes >= 2"),
        ({"n_planes": 5, "origin": "left"}, "origin"),
        ({"n_planes": 5, "tol_mm": 0.0}, "tol_mm"),
        ({"n_planes": 5, "max_iter": 0}, "max_iter"),
        ({"n_planes": 5, "size": -1.0}, "size"),
    ]:
        with pytest.raises(MuscleBenchError, match=message):
            AutoSliceParams(**kwargs)
    with pytest.raises(MuscleBenchError, match="open one"):
        auto_slice(pv.Sphere().remove_cells([0]), 5)


# --- phantom accuracy -----------------------------------------------


@pytest.mark.slow
def test_phantom_brachialis_slices_match_the_truth(small_phantom):
    """The brachialis is wider than a third of its length and has two vessels
    through it: refined without an axis its planes drifted to 22 degrees; with
    the arm's axis they converge, their areas match the true cross-sections
    perpendicular to the true centreline and the model keeps the volume."""
    from app.bench.slice import slicing_accuracy
    from pipeline.phantom.truth import load_truth

    m = load_truth(small_phantom).muscle("brachialis")
    report = slicing_accuracy(m.surface(resolution_mm=1.2), m.centreline, m.volume_mm3, name=m.name, axis=(0, 0, 1))
    assert report["converged"] and report["iterations"] <= 10
    assert report["max_area_error_pct"] < 3.0
    assert abs(report["volume_error_pct"]) < 3.0
    assert abs(report["mesh_volume_error_pct"]) < 0.5  # the reference surface itself
    assert report["planes"] == 12


def test_axis_options_are_checked(capsule):
    mesh, _ = capsule
    with pytest.raises(MuscleBenchError, match="non-zero the muscle's axis"):
        auto_slice(mesh, 5, axis=(0, 0, 0))
    with pytest.raises(MuscleBenchError, match="axis_weight >= 0"):
        AutoSliceParams(n_planes=5, axis_weight=-1.0)
    with pytest.raises(MuscleBenchError, match="smoothing >= 0"):
        AutoSliceParams(n_planes=5, smoothing=float("nan"))


@pytest.mark.slow
def test_axis_pull_follows_a_tilted_wide_muscle_not_the_axis():
    """A wide ellipsoid tilted 8 degrees from the given axis: pulled towards
    the axis itself its planes stayed 4.8 to 5.3 degrees off its long axis;
    held to its direction measured from sections across the axis they are
    within 2.9 (that direction is the ellipsoid's diameter conjugate to those
    sections, not quite its long axis, as wide muscles have no stable
    perpendicular)."""
    e = pv.ParametricEllipsoid(14, 10, 24, u_res=96, v_res=96, w_res=96).triangulate().clean()
    e = e.rotate_y(8.0, inplace=False).translate((3, 1, 2), inplace=False)
    long_axis = np.array([np.sin(np.radians(8)), 0.0, np.cos(np.radians(8))])
    result = auto_slice(e, 12, axis=(0, 0, 1))
    tilt = np.degrees(np.arccos(np.abs([s.normal @ long_axis for s in result.slices])))
    assert result.converged and tilt.max() < 3.2
    assert not any("does not run along" in w for w in result.warnings)


def _rest_model(muscle):
    wf = build_wireframe(muscle, lat=40, long=40)
    rel = wf.vertices[[0, -1]] - wf.centres[[0, -1], None]
    end_areas = 0.5 * np.einsum("sli,si->s", np.cross(rel, np.roll(rel, -1, axis=1)), wf.frames[[0, -1], 2])
    return abs(pose_mesh(pose(wf, wf.origin, wf.insertion)).volume), end_areas * wf.cap_heights / 3.0


def test_cap_depths_solve_the_caps_rule_on_known_profiles():
    """Linear tips land ``TIP_FRACTION`` of the line inside (the line being
    the length less both depths), flat ends where ``pi r^2 d`` is the cone's,
    and a profile whose volume beyond never catches up is reported."""
    depth = np.linspace(0.0, 20.0, 201)
    linear = (depth, 3.0 * depth, 1.5 * depth**2)
    flat = (depth, np.full_like(depth, 50.0), 50.0 * depth)
    d, found = _cap_depths([linear, flat], 200.0)
    assert found.all()
    assert d[0] == pytest.approx(TIP_FRACTION * (200.0 - d.sum()), rel=1e-9)
    assert d[1] == pytest.approx(TIP_SHAPE * TIP_FRACTION * (200.0 - d.sum()), rel=1e-9)
    steep = (depth, depth**6, depth**7 / 7.0)  # volume beyond / area = d / 7, always under the cone's
    d, found = _cap_depths([linear, steep], 200.0)
    assert found.tolist() == [True, False] and d[1] == 20.0


@pytest.mark.slow
def test_end_planes_sit_where_the_model_caps_hold_the_tips():
    """A flat-ended cylinder 100 mm long and a spindle (an ellipsoid): each
    end plane sits where the model's cone over it holds the volume beyond
    it, so the model built from the planes holds the whole surface's volume.
    The flat end's plane is at ``d`` with ``pi r^2 d`` beyond it, the cone's
    ``TIP_SHAPE pi r^2 TIP_FRACTION (100 - 2 d)``; the spindle's tips fall
    about linearly, so its planes sit about ``TIP_FRACTION`` of the line
    inside them, and its caps hold the ellipsoid's caps beyond them."""
    assert (TIP_FRACTION, TIP_SHAPE) == (wireframe.TIP_FRACTION, wireframe.TIP_SHAPE)
    c = pv.Cylinder(radius=5, height=100, resolution=96, capping=True).triangulate().subdivide(3).clean()
    result = auto_slice(c, 8, axis=(1, 0, 0))
    beyond = 50.0 - np.abs([result.slices[0].origin[0], result.slices[-1].origin[0]])
    depth = TIP_SHAPE * TIP_FRACTION * 100.0 / (1.0 + 2.0 * TIP_SHAPE * TIP_FRACTION)
    np.testing.assert_allclose(beyond, depth, atol=0.01)
    volume, caps = _rest_model(result.to_muscle("cylinder"))
    np.testing.assert_allclose(caps, np.pi * 25 * depth, rtol=0.002)
    assert volume == pytest.approx(abs(c.volume), rel=0.002)
    e = pv.ParametricEllipsoid(8, 6, 40, u_res=96, v_res=96, w_res=96).triangulate().clean()
    spindle = auto_slice(e, 12, axis=(0, 0, 1))
    muscle = spindle.to_muscle("spindle")
    h = 40.0 - np.abs([muscle.planes[0].centroid[2], muscle.planes[-1].centroid[2]])
    np.testing.assert_allclose(h, TIP_FRACTION * muscle.length_mm, rtol=0.05)
    volume, caps = _rest_model(muscle)
    np.testing.assert_allclose(caps, np.pi * 48 * h**2 * (120 - h) / (3 * 40**2), rtol=0.01)
    assert volume == pytest.approx(abs(e.volume), rel=0.005)
    assert not spindle.warnings


@pytest.mark.slow
def test_axis_the_muscle_bends_back_along_is_only_a_pull(capsule):
    """Planes across (1, 0, -1) cut the 90-degree capsule's two arms: no
    overall direction, a warning, and the centroids still follow the arc."""
    mesh, arc = capsule
    result = auto_slice(mesh, 12, axis=(1, 0, -1))
    assert result.converged
    assert any("does not run along the axis" in w and "two or more pieces" in w for w in result.warnings)
    assert cKDTree(arc).query(result.line_of_action[2:-2])[0].max() < 0.2
