"""The 3D widgets under Xvfb: mesh view layers, the plane widget, the area
plot and the library panel."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.io.points import PointsMuscle, write_points
from pipeline.model.measures import pose_mesh
from pipeline.model.wireframe import TIP_FRACTION, TIP_SHAPE
from pipeline.slicing.planes import slice_mesh
from widgets.area_plot import AreaPlot
from widgets.library_panel import LibraryPanel, library_entries, rest_pose
from widgets.mesh_view import MeshView, loops_polydata
from widgets.plane_widget import PlaneWidget


@pytest.fixture
def view(qtbot):
    v = MeshView()
    qtbot.addWidget(v)
    v.resize(400, 400)
    v.show()
    qtbot.waitExposed(v)
    yield v
    v.close()


def _reddish(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 90) & (r > 2 * g) & (r > 2 * b)


def test_surface_layer_is_drawn_and_toggled(view):
    view.set_mesh("muscle", pv.Sphere(radius=10.0))
    view.reset_camera()
    shown = _reddish(view.screenshot())
    h, w = shown.shape
    assert shown[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3].mean() > 0.9
    assert not shown[:10, :10].any()
    view.set_layer_visible("muscle", False)
    assert _reddish(view.screenshot()).mean() < 0.001
    assert view.layers() == ["muscle"] and not view.layer_visible("muscle")
    with pytest.raises(MuscleBenchError, match="no layer named 'bone'"):
        view.set_layer_visible("bone", True)


def test_loops_and_bounds(view):
    t = np.linspace(0, 2 * np.pi, 30, endpoint=False)
    loops = [np.column_stack([5 * np.cos(t), 5 * np.sin(t), np.full_like(t, z)]) for z in (-4.0, 0.0, 4.0)]
    view.set_loops("rings", loops, colors=[(1, 0, 0), (0, 1, 0), (0, 0, 1)])
    data = view.layer_data("rings")
    assert data.n_cells == 3 and data.n_points == 90
    # each closed loop has its first point repeated at the end
    assert data.lines.reshape(3, -1)[0, 0] == 31
    np.testing.assert_allclose(view.visible_bounds(), (-5, 5, -5, 5, -4, 4), atol=0.05)
    view.set_loops("rings", [])
    assert "rings" not in view.layers()


def test_loops_polydata_open_lines():
    poly = loops_polydata([np.eye(3), np.eye(3) * 2], closed=False)
    assert poly.n_cells == 2 and poly.lines.tolist() == [3, 0, 1, 2, 3, 3, 4, 5]


def test_plane_widget_reports_programmatic_moves(view, qtbot):
    view.set_mesh("muscle", pv.Sphere(radius=10.0))
    plane = PlaneWidget(view, (-10, 10, -10, 10, -10, 10))
    seen = []
    plane.planeMoved.connect(lambda o, n: seen.append((o, n)))
    plane.set_plane((1.0, 2.0, 3.0), (0.0, 0.0, 2.0))
    assert len(seen) == 1
    np.testing.assert_allclose(seen[0][0], (1, 2, 3))
    np.testing.assert_allclose(seen[0][1], (0, 0, 1))
    np.testing.assert_allclose(plane.normal, (0, 0, 1))
    with pytest.raises(MuscleBenchError, match="non-zero normal"):
        plane.set_plane((0, 0, 0), (0, 0, 0))


def test_area_plot_keeps_its_data(qtbot):
    plot = AreaPlot()
    qtbot.addWidget(plot)
    plot.set_data([0, 10, 20], [5.0, 50.0, 7.0], tendon=[0.5, 0, 0], selected=1)
    np.testing.assert_allclose(plot.areas, (5, 50, 7))
    line = plot.axes.get_lines()[0]
    np.testing.assert_allclose(line.get_ydata(), (5, 50, 7))
    with pytest.raises(MuscleBenchError, match="as many positions as areas"):
        plot.set_data([0, 1], [1.0])


def _cylinder_muscle(name: str, radius: float = 5.0, length: float = 40.0, planes: int = 9) -> PointsMuscle:
    mesh = (
        pv.Cylinder(radius=radius, height=length, direction=(0, 0, 1), resolution=120, capping=True)
        .triangulate()
        .clean()
    )
    zs = np.linspace(length / 2 - 1, -length / 2 + 1, planes)
    return PointsMuscle(
        name, [slice_mesh(mesh, (0, 0, z), (0, 0, -1)).to_plane(0.2 if k == 0 else 0.0) for k, z in enumerate(zs)]
    )


def rest_mesh(muscle):
    return pose_mesh(rest_pose(muscle))


def test_library_lists_muscles_and_broken_files(qtbot, tmp_path):
    write_points(tmp_path / "cylinder.points", _cylinder_muscle("cylinder"))
    (tmp_path / "broken.points").write_text("numplanes 1\ntendon 0\noffset\n1 2 x\n")
    entries = library_entries(tmp_path)
    assert [e.name for e in entries] == ["broken", "cylinder"]
    broken, cyl = entries
    assert broken.muscle is None and "broken.points:4" in broken.error
    assert cyl.n_planes == 9 and cyl.length_mm == pytest.approx(38.0, abs=1e-6)
    # 9 planes spanning 38 mm of a radius-5 cylinder, and a tip beyond each end
    # plane holding half the end area times TIP_FRACTION of the length
    tips = 2 * TIP_SHAPE * np.pi * 25 * TIP_FRACTION * 38
    assert cyl.volume_source == "model"
    assert cyl.volume_mm3 == pytest.approx(np.pi * 25 * 38 + tips, rel=0.005)
    assert abs(rest_mesh(cyl.muscle).volume) == pytest.approx(cyl.volume_mm3, rel=1e-9)

    panel = LibraryPanel()
    qtbot.addWidget(panel)
    panel.set_folder(tmp_path)
    assert panel.table.rowCount() == 2
    assert panel.table.item(1, 1).text() == "9"
    assert "expected" in panel.table.item(0, 4).text()
    panel.show_model("cylinder")
    model = panel.preview.layer_data("model")
    assert "RGB" in model.point_data
    apex = 19 + 3 * TIP_SHAPE * TIP_FRACTION * 38  # the end caps beyond the end planes
    np.testing.assert_allclose(model.bounds[4:], (-apex, apex), atol=0.05)
    with pytest.raises(MuscleBenchError, match="broken.points"):
        panel.show_model("broken")
    panel.close_panel()
