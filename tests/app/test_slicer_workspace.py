"""The slice-plane workspace under Xvfb: the plane moved programmatically,
slices added, deleted, undone, auto-placed and exported, and bad input refused."""

import numpy as np
import pytest
import pyvista as pv
from PySide6.QtCore import Qt

import app.errors
from app.document import StudyDocument
from app.workspaces.slicer import LineGuide, SlicerWorkspace
from pipeline.io.points import read_points

A, B, C = 10.0, 12.0, 40.0  # semi-axes of the test spindle, mm


def ellipse_area(z: float) -> float:
    """Area of the spindle's cross-section at height z."""
    return np.pi * A * B * (1.0 - (z / C) ** 2)


@pytest.fixture
def workspace(qtbot, gradient_study):
    mesh = pv.ParametricEllipsoid(A, B, C, u_res=60, v_res=60).triangulate().clean()
    mesh.save(gradient_study.meshes_dir / "spindle_low.vtp")
    document = StudyDocument(gradient_study)
    ws = SlicerWorkspace(document)
    qtbot.addWidget(ws)
    ws.resize(900, 600)
    ws.show()
    qtbot.waitExposed(ws)
    app.errors.last_error = None
    yield ws
    ws.close_workspace()


def add_at(ws, z, normal=(0.0, 0.0, 1.0), x=0.0):
    ws.plane.set_plane((x, 0.0, z), normal)
    return ws.add_slice()


def test_mesh_is_loaded_with_the_plane_across_it(workspace):
    ws = workspace
    assert ws.muscle == "spindle" and ws.mesh.n_points > 1000
    assert "spindle_low.vtp" in ws.mesh_info.text()
    # the plane starts through the centre, perpendicular to the long axis
    np.testing.assert_allclose(np.abs(ws.plane.normal), (0, 0, 1), atol=1e-6)
    assert ws.preview is not None and ws.preview.cut.area_mm2 == pytest.approx(ellipse_area(0.0), rel=0.01)


def test_add_delete_undo_and_export(workspace, qtbot):
    ws = workspace
    for z in (-20.0, 25.0, 0.0):
        assert add_at(ws, z), app.errors.last_error
    # kept in order from origin (superior, larger z) to insertion, normals towards the insertion
    zs = [s.centroid[2] for s in ws.slice_set.slices]
    np.testing.assert_allclose(zs, (25.0, 0.0, -20.0), atol=1e-6)
    assert all(s.normal[2] < 0 for s in ws.slice_set.slices)
    for s in ws.slice_set.slices:
        assert s.cut.area_mm2 == pytest.approx(ellipse_area(s.centroid[2]), rel=0.01)
    assert ws.table.rowCount() == 3
    assert float(ws.table.item(1, 1).text()) == pytest.approx(25.0, abs=0.05)
    np.testing.assert_allclose(ws.area_plot.areas, [s.cut.area_mm2 for s in ws.slice_set.slices])
    assert ws.view.layer_data("slices").n_cells == 3
    np.testing.assert_allclose(ws.view.layer_data("line of action").points[:, 2], zs, atol=1e-6)

    ws.select_slice(1)
    ws.delete_selected_slice()
    assert [round(s.centroid[2]) for s in ws.slice_set.slices] == [25, -20]
    ws.document.undo_stack.undo()
    assert [round(s.centroid[2]) for s in ws.slice_set.slices] == [25, 0, -20]
    ws.document.undo_stack.redo()
    assert len(ws.slice_set) == 2

    ws.table.item(0, 4).setText("0.25")
    assert ws.slice_set[0].tendon == 0.25
    ws.table.item(1, 4).setText("1.5")
    assert ws.slice_set[1].tendon == 0.0 and "from 0 to 1" in app.errors.last_error

    seen = []
    ws.document.pointsChanged.connect(seen.append)
    path = ws.export_points()
    assert path == ws.document.study.points_dir / "spindle.points" and seen == ["spindle"]
    muscle = read_points(path)
    assert len(muscle.planes) == 2
    np.testing.assert_allclose(muscle.centroids[:, 2], (25.0, -20.0), atol=1e-5)
    assert [p.tendon for p in muscle.planes] == [0.25, 0.0]
    assert path.read_text().startswith("numplanes 2\ntendon 0.250000\noffset\n")
    assert ws.library.table.rowCount() == 1 and ws.library.table.item(0, 1).text() == "2"


def test_move_selected_slice_keeps_order_and_tendon(workspace):
    ws = workspace
    for z in (20.0, 0.0, -20.0):
        add_at(ws, z)
    ws.set_tendon(2, 0.5)
    ws.select_slice(2)
    ws.plane.set_plane((0, 0, -30.0), (0, 0, 1))
    assert ws.move_selected_slice()
    assert ws.slice_set[2].centroid[2] == pytest.approx(-30.0) and ws.slice_set[2].tendon == 0.5
    ws.document.undo_stack.undo()
    assert ws.slice_set[2].centroid[2] == pytest.approx(-20.0)


def test_keys_snap_and_step_along_the_line(workspace, qtbot):
    ws = workspace
    add_at(ws, 20.0)
    add_at(ws, -20.0)
    ws.plane.set_plane((3.0, 1.0, 5.0), (1.0, 0.0, 1.0))
    ws.activateWindow()
    qtbot.waitUntil(ws.isActiveWindow)
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_P)
    np.testing.assert_allclose(ws.plane.origin, (0, 0, 5.0), atol=1e-6)
    np.testing.assert_allclose(ws.plane.normal, (0, 0, -1), atol=1e-6)
    ws.step_spin.setValue(4.0)
    qtbot.keyClick(ws.view, Qt.Key.Key_N)
    assert ws.plane.origin[2] == pytest.approx(1.0)
    qtbot.keyClick(ws.view, Qt.Key.Key_N, Qt.KeyboardModifier.ShiftModifier)
    qtbot.keyClick(ws.view, Qt.Key.Key_N, Qt.KeyboardModifier.ShiftModifier)
    assert ws.plane.origin[2] == pytest.approx(9.0)
    qtbot.keyClick(ws.view, Qt.Key.Key_A)
    assert len(ws.slice_set) == 3 and ws.slice_set[1].centroid[2] == pytest.approx(9.0)


def test_bad_planes_add_no_slice(workspace):
    ws = workspace
    assert add_at(ws, 10.0)
    # misses the mesh: above its top
    assert not add_at(ws, C + 2.0)
    assert "does not cut the mesh" in app.errors.last_error
    # touches it only at the tip
    ws.plane.set_plane((0, 0, 0), (0, 0, 1))
    assert not add_at(ws, C)
    assert "does not cut" in app.errors.last_error or "only touches" in app.errors.last_error
    # crosses the first slice inside the muscle
    assert not add_at(ws, 8.0, normal=(1.0, 0.0, 0.3))
    assert "cross inside the muscle" in app.errors.last_error
    assert len(ws.slice_set) == 1


def test_several_loops_and_open_meshes_are_refused(workspace):
    ws = workspace
    twin = pv.Sphere(radius=5.0, center=(-8, 0, 0)).merge(pv.Sphere(radius=5.0, center=(8, 0, 0)))
    ws.set_mesh("twin", twin, "two spheres")
    assert not add_at(ws, 0.0, normal=(0, 0, 1))
    assert "2 separate loops" in app.errors.last_error
    assert len(ws.slice_set) == 0

    open_mesh = pv.Sphere(radius=10.0).clip("z", origin=(0, 0, 5.0))
    ws.set_mesh("cup", open_mesh, "an open cup")
    assert "cannot be sliced" in ws.mesh_info.text() and "open" in ws.mesh_info.text()
    assert not add_at(ws, 0.0)
    assert "open" in app.errors.last_error and len(ws.slice_set) == 0

    flat = pv.Plane(i_resolution=4, j_resolution=4).triangulate()
    ws.set_mesh("flat", flat, "a flat sheet")
    assert not add_at(ws, 0.0, normal=(1, 0, 0))
    assert len(ws.slice_set) == 0


def test_auto_slice_is_undoable_and_editable(workspace, qtbot):
    ws = workspace
    add_at(ws, 0.0)
    task = ws.start_auto_slice(7)
    qtbot.waitUntil(lambda: ws._task is None, timeout=60000)
    assert task is not None and len(ws.slice_set) == 7
    zs = np.array([s.centroid[2] for s in ws.slice_set.slices])
    assert np.all(np.diff(zs) < 0) and zs[0] > 30 and zs[-1] < -30
    for s in ws.slice_set.slices:
        assert s.cut.area_mm2 == pytest.approx(ellipse_area(s.centroid[2]), rel=0.03)
    ws.select_slice(3)
    ws.delete_selected_slice()
    assert len(ws.slice_set) == 6
    ws.document.undo_stack.undo()
    ws.document.undo_stack.undo()
    assert len(ws.slice_set) == 1


def test_line_guide_extends_beyond_its_ends():
    guide = LineGuide([(0, 0, 0), (0, 0, -10), (10, 0, -10)])
    assert guide.locate((0.2, 0, -5)) == pytest.approx(5.0)
    point, tangent = guide.at(25.0)
    np.testing.assert_allclose(point, (15, 0, -10))
    np.testing.assert_allclose(tangent, (1, 0, 0))
    assert guide.locate((0, 0, 4)) == pytest.approx(-4.0)
