"""Plane slicing of closed meshes and automatic slicing (issue 6)."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv
from scipy.spatial import cKDTree

from app.bench.slice import bent_capsule
from pipeline.errors import MuscleBenchError
from pipeline.io.points import PointsMuscle, read_points, write_points
from pipeline.slicing.planes import (
    AutoSliceParams,
    auto_slice,
    check_slice_order,
    line_of_action,
    plane_frame,
    slice_mesh,
    tendon_fractions,
)


def _ngon_area(r: float, n: int) -> float:
    return 0.5 * n * r * r * np.sin(2 * np.pi / n)


@pytest.fixture(scope="module")
def cylinder() -> pv.PolyData:
    """Radius 2, from x = -5 to 5, 128 sides."""
    return pv.Cylinder(radius=2.0, height=10.0, resolution=128, capping=True).triangulate().clean()


@pytest.fixture(scope="module")
def torus() -> pv.PolyData:
    """Ring radius 3, tube radius 1, about the z axis."""
    return pv.ParametricTorus(ringradius=3.0, crosssectionradius=1.0, u_res=120, v_res=60).triangulate().clean()


@pytest.fixture(scope="module")
def capsule():
    return bent_capsule()


def test_cylinder_cross_section(cylinder):
    s = slice_mesh(cylinder, (1.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert s.n_loops == 1 and s.warnings == ()
    assert s.area_mm2 == pytest.approx(_ngon_area(2.0, 128), rel=1e-6)  # pyvista's points are float32
    np.testing.assert_allclose(s.centroid, [1.0, 0.0, 0.0], atol=1e-6)
    assert len(s.points) == 256  # each side quad is two triangles: its diagonal is crossed too
    np.testing.assert_allclose(np.linalg.norm(s.points[::2, 1:], axis=1), 2.0, atol=1e-6)  # the vertical edges
    # counter-clockwise about the normal
    rel = s.points - s.centroid
    assert (np.cross(rel, np.roll(rel, -1, axis=0)) @ s.normal).sum() > 0


def test_oblique_cylinder_cut_is_an_ellipse(cylinder):
    s = slice_mesh(cylinder, (0.0, 0.0, 0.0), (1.0, 1.0, 0.0))
    assert s.area_mm2 == pytest.approx(_ngon_area(2.0, 128) * np.sqrt(2), rel=1e-3)
    np.testing.assert_allclose(s.centroid, 0.0, atol=1e-6)


def test_sphere_cut_off_centre():
    sphere = pv.Sphere(radius=3.0, theta_resolution=180, phi_resolution=180)
    s = slice_mesh(sphere, (0.0, 0.0, 1.0), (0.0, 0.0, 2.0))
    assert s.area_mm2 == pytest.approx(np.pi * 8.0, rel=2e-3)
    np.testing.assert_allclose(s.centroid, [0.0, 0.0, 1.0], atol=1e-6)
    assert np.abs(s.points[:, 2] - 1.0).max() < 1e-12


def test_torus_through_its_hole_gives_two_loops(torus):
    s = slice_mesh(torus, (0, 0, 0), (0, 1, 0))
    assert s.n_loops == 2 and any("2 loops" in w for w in s.warnings)
    assert [a > 0 for a in s.loop_areas_mm2] == [True, True]
    assert s.area_mm2 == pytest.approx(_ngon_area(1.0, 60), rel=2e-3)
    left = slice_mesh(torus, (0, 0, 0), (0, 1, 0), line_point=(-3.0, 0.5, 0.2))
    right = slice_mesh(torus, (0, 0, 0), (0, 1, 0), line_point=(3.0, -0.5, 0.0))
    assert left.centroid[0] == pytest.approx(-3.0, abs=0.01)
    assert right.centroid[0] == pytest.approx(3.0, abs=0.01)


def test_torus_across_its_axis_gives_an_annulus(torus):
    s = slice_mesh(torus, (0, 0, 0), (0, 0, 1))
    outer, hole = sorted(s.loop_areas_mm2, reverse=True)
    assert outer == pytest.approx(np.pi * 16, rel=2e-3)
    assert hole == pytest.approx(-np.pi * 4, rel=2e-3)  # the hole runs the other way
    assert s.area_mm2 == pytest.approx(np.pi * 16, rel=2e-3)
    ring = slice_mesh(torus, (0, 0, 0), (0, 0, 1), line_point=(0.0, 0.0, 0.0))
    assert ring.area_mm2 == pytest.approx(np.pi * 4, rel=2e-3)  # the innermost loop around the point


def test_tessellated_centroid_is_the_area_centroid_not_the_mean():
    """A right triangle whose hypotenuse carries many points: the plain mean
    of the points moves towards it, the tessellated centroid does not."""
    hyp = np.linspace(0, 1, 40)[1:-1]
    outline = np.vstack([[0, 0, 0], [6, 0, 0], np.column_stack([6 * (1 - hyp), 3 * hyp, 0 * hyp]), [0, 3, 0]])
    face = np.r_[len(outline), np.arange(len(outline))]
    prism = pv.PolyData(outline, face).extrude((0, 0, 4), capping=True).triangulate().clean()
    s = slice_mesh(prism, (0, 0, 2.0), (0, 0, 1))
    np.testing.assert_allclose(s.centroid, [2.0, 1.0, 2.0], atol=1e-9)
    assert s.area_mm2 == pytest.approx(9.0)
    assert np.linalg.norm(s.offset - s.centroid) > 0.5


def test_centroid_matches_offset_on_an_even_convex_slice(cylinder):
    straight = slice_mesh(cylinder, (-2.0, 0.0, 0.0), (1.0, 0.0, 0.0))
    assert np.linalg.norm(straight.centroid - straight.offset) < 1e-6
    # tilted, the plane also crosses the side's diagonals: uneven points, still close
    tilted = slice_mesh(cylinder, (-2.0, 0.0, 0.0), (1.0, 0.1, 0.05))
    assert np.linalg.norm(tilted.centroid - tilted.offset) < 2e-3
    np.testing.assert_allclose(tilted.centroid, [-2.0, 0.0, 0.0], atol=1e-6)


def test_matrix_convention_round_trips_through_the_file(tmp_path, cylinder):
    s = slice_mesh(cylinder, (0.5, 0.0, 0.0), (1.0, 0.3, -0.2), size=2.5)
    m = s.matrix
    np.testing.assert_allclose(m[3], [0, 0, 0, 1])
    np.testing.assert_allclose(m[:3, 3], 0)
    np.testing.assert_allclose(m[:3, :3] @ m[:3, :3].T, np.eye(3) * 6.25, atol=1e-12)
    np.testing.assert_allclose(np.cross(m[0, :3], m[1, :3]) / 2.5, m[2, :3], atol=1e-12)
    np.testing.assert_allclose(m[2, :3] / 2.5, s.normal)
    path = write_points(tmp_path / "cyl.points", PointsMuscle("cyl", [s.to_plane(0.3)]))
    back = read_points(path).planes[0]
    np.testing.assert_allclose(back.normal, s.normal, atol=1e-6)
    np.testing.assert_allclose(back.matrix, m, atol=5e-7)
    np.testing.assert_allclose(back.centroid, s.centroid, atol=5e-7)
    assert back.tendon == pytest.approx(0.3)
    # the rows span the plane: every point is offset + (a, b, 0) @ matrix / size
    rel = (back.points - back.offset) @ np.linalg.inv(back.matrix[:3, :3] / 2.5)
    assert np.abs(rel[:, 2]).max() < 1e-5


def test_plane_frame_carries_a_given_axis():
    m = plane_frame((0, 0, 1), in_plane_axis=(1, 1, 5))
    np.testing.assert_allclose(m[0, :3], np.array([1, 1, 0]) / np.sqrt(2))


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


def test_auto_slice_few_planes(capsule):
    mesh, arc = capsule
    result = auto_slice(mesh, 6)
    assert result.converged
    assert cKDTree(arc).query(result.line_of_action[1:-1])[0].max() < 0.2


def test_line_of_action_orders_origin_first(cylinder):
    slices = [slice_mesh(cylinder, (x, 0, 0), (1, 0, 0)) for x in (-3.0, 0.0, 3.0)]
    np.testing.assert_allclose(line_of_action(slices)[:, 0], [-3, 0, 3], atol=1e-9)
    np.testing.assert_allclose(line_of_action(slices, origin=(5, 0, 0))[:, 0], [3, 0, -3], atol=1e-9)
    tilted = [slice_mesh(pv.Sphere(radius=2, center=(0, 0, z)), (0, 0, z), (0, 0, 1)) for z in (-4.0, 4.0)]
    assert line_of_action(tilted, origin="superior")[0, 2] == pytest.approx(4.0)
    assert line_of_action(tilted, origin="inferior")[0, 2] == pytest.approx(-4.0)
    with pytest.raises(MuscleBenchError, match="at least 2"):
        line_of_action(slices[:1])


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


def test_open_mesh_is_rejected():
    sphere = pv.Sphere()
    open_mesh = sphere.remove_cells([0, 1, 2])
    with pytest.raises(MuscleBenchError, match="open one with .* boundary edges"):
        slice_mesh(open_mesh, (0, 0, 0), (0, 0, 1))


def test_zero_volume_mesh_is_rejected():
    flat = pv.PolyData.from_regular_faces(
        np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0]], float),
        np.array([[0, 1, 2], [0, 3, 1], [0, 2, 3], [1, 3, 2]]),
    )
    with pytest.raises(MuscleBenchError, match="encloses a volume"):
        slice_mesh(flat, (0.5, 0.5, 0), (1, 0, 0))


def test_inconsistent_orientation_is_repaired():
    sphere = pv.Sphere(radius=2.0, theta_resolution=60, phi_resolution=60)
    faces = sphere.regular_faces.copy()
    faces[::3] = faces[::3, ::-1]
    s = slice_mesh(pv.PolyData.from_regular_faces(sphere.points, faces), (0, 0, 0.1), (0, 0, 1))
    assert s.n_loops == 1
    assert s.area_mm2 == pytest.approx(slice_mesh(sphere, (0, 0, 0.1), (0, 0, 1)).area_mm2, rel=1e-9)


@pytest.mark.parametrize(
    ("origin", "normal", "message"),
    [
        ((0, 0, np.nan), (0, 0, 1), "finite 3-vector for the plane origin"),
        ((0, 0, 0), (0, 0, 0), "non-zero the plane normal"),
        ((0, 0, 0), (np.inf, 0, 1), "finite 3-vector for the plane normal"),
        ((0, 0, 5), (0, 0, 1), "does not cut the mesh"),
        ((0, 0, 2), (0, 0, -1), "does not cut the mesh"),
    ],
)
def test_bad_planes_are_rejected(origin, normal, message):
    with pytest.raises(MuscleBenchError, match=message):
        slice_mesh(pv.Sphere(radius=2.0), origin, normal)


def test_plane_touching_a_vertex_or_an_edge_is_rejected():
    sphere = pv.Sphere(radius=2.0)
    top = sphere.points[np.argmax(sphere.points[:, 2])]
    with pytest.raises(MuscleBenchError, match="only touches the mesh"):
        slice_mesh(sphere, top, (0, 0, 1))
    cube = pv.Cube().triangulate().clean()
    with pytest.raises(MuscleBenchError, match="only touches the mesh"):
        slice_mesh(cube, (0.5, 0.5, 0.0), (1, 1, 0))


def test_nan_mesh_and_non_mesh_are_rejected():
    sphere = pv.Sphere()
    sphere.points[3] = np.nan
    with pytest.raises(MuscleBenchError, match="NaN"):
        slice_mesh(sphere, (0, 0, 0), (0, 0, 1))
    with pytest.raises(MuscleBenchError, match="pyvista.PolyData"):
        slice_mesh(np.zeros((4, 3)), (0, 0, 0), (0, 0, 1))


def test_crossing_slices_are_rejected(cylinder):
    a = slice_mesh(cylinder, (0.0, 0, 0), (1, 0, 0))
    b = slice_mesh(cylinder, (0.5, 0, 0), (1, 0, 1))
    with pytest.raises(MuscleBenchError, match="planes 0 and 1 cross inside the muscle"):
        check_slice_order([a, b])
    check_slice_order([a, slice_mesh(cylinder, (2.5, 0, 0), (1, 0, 0.3))])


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


# --- phantom accuracy (issue 6) -----------------------------------------------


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


def test_check_surface_names_what_is_wrong():
    from pipeline.slicing.planes import check_surface

    check_surface(pv.Sphere())
    with pytest.raises(MuscleBenchError, match="open one with"):
        check_surface(pv.Sphere().clip("z"))
    bad = pv.Sphere()
    bad.points[0] = np.nan
    with pytest.raises(MuscleBenchError, match="NaN"):
        check_surface(bad)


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


@pytest.mark.slow
def test_end_planes_move_towards_a_blunt_tip():
    """A flat-ended cylinder 100 mm long: 5% inside its tips the end planes
    would leave 5% of its volume beyond each; they leave about 1%."""
    c = pv.Cylinder(radius=5, height=100, resolution=96, capping=True).triangulate().subdivide(3).clean()
    result = auto_slice(c, 8, axis=(1, 0, 0))
    beyond = 50.0 - np.abs([result.slices[0].origin[0], result.slices[-1].origin[0]])  # mm of the 100 mm length
    assert np.all((beyond > 0.9) & (beyond < 1.25))
    wider = auto_slice(c, 8, axis=(1, 0, 0), end_volume=0.2)  # more than 5% allowed: the plain inset
    np.testing.assert_allclose(np.abs([wider.slices[0].origin[0], wider.slices[-1].origin[0]]), 45.0, atol=1e-6)
    with pytest.raises(MuscleBenchError, match="end_volume in"):
        AutoSliceParams(n_planes=5, end_volume=0.0)


@pytest.mark.slow
def test_axis_the_muscle_bends_back_along_is_only_a_pull(capsule):
    """Planes across (1, 0, -1) cut the 90-degree capsule's two arms: no
    overall direction, a warning, and the centroids still follow the arc."""
    mesh, arc = capsule
    result = auto_slice(mesh, 12, axis=(1, 0, -1))
    assert result.converged
    assert any("does not run along the axis" in w and "two or more pieces" in w for w in result.warnings)
    assert cKDTree(arc).query(result.line_of_action[2:-2])[0].max() < 0.2
