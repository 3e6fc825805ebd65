"""Plane slicing of closed meshes: loops, areas, centroids, matrices and the checks of bad input."""

from __future__ import annotations

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.io.points import PointsMuscle, read_points, write_points
from pipeline.slicing.planes import check_slice_order, line_of_action, plane_frame, slice_mesh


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
    # a line missing both loops leaves a choice to name; a line missing the only loop does not
    outside = slice_mesh(torus, (0, 0, 0), (0, 1, 0), line_point=(0.0, 0.0, 3.0))
    assert any("passes through none of the 2 loops" in w for w in outside.warnings)


def test_a_line_beside_the_only_loop_keeps_it_without_a_warning(cylinder):
    s = slice_mesh(cylinder, (4.0, 0.0, 0.0), (1.0, 0.0, 0.0), line_point=(4.0, 5.0, 0.0))
    assert s.warnings == () and s.area_mm2 == pytest.approx(_ngon_area(2.0, 128), rel=1e-6)


def test_torus_across_its_axis_gives_an_annulus(torus):
    s = slice_mesh(torus, (0, 0, 0), (0, 0, 1))
    outer, hole = sorted(s.loop_areas_mm2, reverse=True)
    assert outer == pytest.approx(np.pi * 16, rel=2e-3)
    assert hole == pytest.approx(-np.pi * 4, rel=2e-3)  # the hole runs the other way
    assert s.area_mm2 == pytest.approx(np.pi * 16, rel=2e-3)
    # a line through the hole keeps the loop around it, not the hole
    ring = slice_mesh(torus, (0, 0, 0), (0, 0, 1), line_point=(0.0, 0.0, 0.0))
    assert ring.area_mm2 == pytest.approx(np.pi * 16, rel=2e-3)
    assert any("2 loops" in w for w in ring.warnings)
    # a ball in a hollow ball: the innermost loop that is not a hole
    sphere = pv.Sphere(radius=1.0, theta_resolution=96, phi_resolution=96)
    nested = (sphere.scale(10.0) + sphere.scale(6.0).flip_faces() + sphere.scale(3.0)).clean()
    ball = slice_mesh(nested, (0, 0, 0), (0, 0, 1), line_point=(0.5, 0.0, 0.0))
    assert ball.n_loops == 3 and ball.area_mm2 == pytest.approx(np.pi * 9, rel=2e-3)
    shell = slice_mesh(nested, (0, 0, 0), (0, 0, 1), line_point=(4.5, 0.0, 0.0))
    assert shell.area_mm2 == pytest.approx(np.pi * 100, rel=2e-3)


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


def test_line_of_action_orders_origin_first(cylinder):
    slices = [slice_mesh(cylinder, (x, 0, 0), (1, 0, 0)) for x in (-3.0, 0.0, 3.0)]
    np.testing.assert_allclose(line_of_action(slices)[:, 0], [-3, 0, 3], atol=1e-9)
    np.testing.assert_allclose(line_of_action(slices, origin=(5, 0, 0))[:, 0], [3, 0, -3], atol=1e-9)
    tilted = [slice_mesh(pv.Sphere(radius=2, center=(0, 0, z)), (0, 0, z), (0, 0, 1)) for z in (-4.0, 4.0)]
    assert line_of_action(tilted, origin="superior")[0, 2] == pytest.approx(4.0)
    assert line_of_action(tilted, origin="inferior")[0, 2] == pytest.approx(-4.0)
    with pytest.raises(MuscleBenchError, match="at least 2"):
        line_of_action(slices[:1])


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


def test_check_surface_names_what_is_wrong():
    from pipeline.slicing.planes import check_surface

    check_surface(pv.Sphere())
    with pytest.raises(MuscleBenchError, match="open one with"):
        check_surface(pv.Sphere().clip("z"))
    bad = pv.Sphere()
    bad.points[0] = np.nan
    with pytest.raises(MuscleBenchError, match="NaN"):
        check_surface(bad)
