"""The timeline workspace: library loading, playback, scrubbing, settings, plots, keyframes, exports."""

import numpy as np
import pytest

from app.document import StudyDocument
from pipeline.io.points import write_library
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.trajectory import Keyframe, write_keyframes_csv

pytestmark = pytest.mark.gui


@pytest.fixture
def workspace(qtbot, gradient_study):
    from app.workspaces.timeline import TimelineWorkspace

    write_library(gradient_study.points_dir, make_synthetic_library(3, planes=6, points_per_plane=16))
    (gradient_study.points_dir / "broken muscle.points").write_text("numplanes 2\ntendon 0\noffset\n1 2\n")
    ws = TimelineWorkspace(StudyDocument(gradient_study))
    ws.lat_spin.setValue(10)
    ws.long_spin.setValue(9)
    ws.frames_spin.setValue(20)
    qtbot.addWidget(ws)
    ws.resize(1300, 700)
    ws.show()
    qtbot.waitExposed(ws)
    settle(ws, qtbot)
    yield ws
    ws.close_workspace()


def settle(ws, qtbot):
    """Wait until the workers building meshes and plots have been swapped in."""
    qtbot.waitUntil(lambda: not ws.preparing and not ws.plotting and ws.scene_mesh is not None, timeout=20000)


def surface_points(ws):
    return np.array(ws.scene_mesh.surface.points)


def test_library_loads_and_lists_the_broken_file(workspace):
    ws = workspace
    assert ws.checked_muscles() == [f"synthetic spindle 0{k}" for k in (1, 2, 3)]
    assert len(ws.broken) == 1 and "broken muscle.points" in ws.broken[0].path
    assert "broken muscle.points" in ws.broken_label.text() and ":" in ws.broken_label.text()
    texts = [ws.muscle_list.item(k).text() for k in range(ws.muscle_list.count())]
    assert "broken muscle.points  (broken)" in texts
    assert ws.scene_mesh.n_muscles == 3


def test_play_a_few_frames_moves_the_view_and_the_playhead(workspace, qtbot):
    ws = workspace
    ws.bar.seek(0)
    start = surface_points(ws)
    ws.bar.play()
    qtbot.waitUntil(lambda: ws.bar.frame >= 3 and ws.bar.measured_fps > 0, timeout=10000)
    ws.bar.pause()
    frame = ws.last_frame.index
    assert frame >= 3
    assert not np.allclose(surface_points(ws), start)
    expected = ws.scene.frame(frame).poses.vertices[0].reshape(-1, 3)
    np.testing.assert_allclose(surface_points(ws)[: len(expected)], expected)
    assert ws.plots.playhead_time == pytest.approx(frame / 30.0)
    assert "fps" in ws.bar.fps_label.text() and "-" not in ws.bar.fps_label.text()


def test_frames_posed_ahead_during_playback_are_the_frames_asked_for(workspace, qtbot):
    ws = workspace
    ws.bar.set_timeline(ws.bar.n_frames, 10.0)  # slow enough that every frame is drawn, one step apart
    ws.bar.seek(0)
    drawn = []
    ws.frameDrawn.connect(lambda i, m, t: drawn.append((i, surface_points(ws))))
    ws.bar.play()
    qtbot.waitUntil(lambda: len(drawn) >= 8, timeout=10000)
    ws.bar.pause()
    assert ws.frames_posed_ahead >= 4
    for index, points in drawn:
        expected = ws.scene.frame(index).poses.vertices.reshape(3, -1, 3)
        n = expected.shape[1] + 2
        np.testing.assert_allclose(points.reshape(3, n, 3)[:, : n - 2], expected, atol=1e-9)


def test_scrub_updates_view_and_plots(workspace, qtbot):
    ws = workspace
    redraws = ws.plots.redraw_count
    ws.bar.slider.setValue(10)
    assert ws.last_frame.index == 10
    poses = ws.scene.frame(10).poses
    n = ws.scene_mesh.points_per_muscle
    np.testing.assert_allclose(surface_points(ws)[n : n + 90], poses.vertices[1].reshape(-1, 3))
    assert ws.plots.playhead_time == pytest.approx(10 / 30.0)
    qtbot.waitUntil(lambda: ws.plots.redraw_count > redraws, timeout=10000)
    picture = ws.plots.picture
    assert picture.x_of(0.0) < picture.x_of(10 / 30.0) < picture.x_of(19 / 30.0)
    assert 0 < ws.plots.playhead_x() < ws.plots.width()
    assert "frame 11 / 20" in ws.bar.time_label.text()


def test_resolution_is_built_in_a_worker_and_mode_applies_at_once(workspace, qtbot):
    ws = workspace
    old = ws.scene_mesh
    ws.lat_spin.setValue(12)
    assert ws.scene.params.lat == 12
    assert ws.preparing and ws.scene_mesh is old  # the view keeps its last frame meanwhile
    settle(ws, qtbot)
    assert ws.scene_mesh.n_lat == 12
    assert ws.scene_mesh.surface.n_points == 3 * (9 * 12 + 2)
    np.testing.assert_allclose(
        surface_points(ws)[: 9 * 12], ws.scene.frame(ws.bar.frame).poses.vertices[0].reshape(-1, 3)
    )
    ws.long_spin.setValue(6)
    settle(ws, qtbot)
    assert ws.plots.series["area slice 5"].shape == (20,)  # default slices: origin, middle, insertion of 6
    np.testing.assert_allclose(
        ws.plots.series["area slice 5"], ws.scene.muscle_series(ws.current_muscle, slices=[5])["area 5"]
    )
    before = ws.plots.series["volume_mm3"].copy()
    ws.mode_box.setCurrentText("thesis")
    assert ws.scene.params.mode == "thesis"
    settle(ws, qtbot)
    assert not np.allclose(ws.plots.series["volume_mm3"], before) or np.allclose(before, before[0])


def test_plots_follow_the_current_muscle_drawn_in_a_worker(workspace, qtbot):
    ws = workspace
    shown = ws.plots.picture
    ws.muscle_list.setCurrentRow(1)
    assert ws.plotting and ws.plots.picture is shown  # the old plots stay until the new ones are drawn
    settle(ws, qtbot)
    name = ws.current_muscle
    series = ws.scene.muscle_series(name)
    np.testing.assert_allclose(ws.plots.series["length_mm"], series["length_mm"])
    assert ws.plots.picture.image.shape[:2] == (ws.plots.picture_size().height(), ws.plots.picture_size().width())
    ws.slices_edit.setText("2, 4")
    ws.refresh_plots()
    settle(ws, qtbot)
    assert {"area slice 2", "area slice 4"} <= set(ws.plots.series)


def test_unchecking_a_muscle_drops_it_from_the_view(workspace, qtbot):
    ws = workspace
    ws.set_checked_muscles(["synthetic spindle 02"])
    assert ws.scene.chosen == ["synthetic spindle 02"]
    settle(ws, qtbot)
    assert ws.scene_mesh.n_muscles == 1


def test_keyframe_edit_drives_the_muscle(workspace, tmp_path):
    ws = workspace
    ws.muscle_list.setCurrentRow(0)
    name = ws.current_muscle
    ws._on_edit_keys_clicked()
    editor = ws.keyframe_editor
    assert editor.table.rowCount() == 5
    rest_origin = ws.scene.wireframe(name).origin
    np.testing.assert_allclose([float(editor.table.item(0, c).text()) for c in (1, 2, 3)], rest_origin, rtol=1e-5)
    editor.table.item(0, 4).setText("0")
    editor.table.item(0, 5).setText("0")
    editor.table.item(0, 6).setText("0")
    np.testing.assert_allclose(ws.scene.end_paths(name).insertions[0], [0, 0, 0])
    # times out of order: named, and the trajectory keeps playing
    editor.table.item(1, 0).setText("-5")
    assert "expected a time after" in editor.message.text()
    np.testing.assert_allclose(ws.scene.end_paths(name).insertions[0], [0, 0, 0])
    editor.table.item(1, 0).setText("0.2")
    editor.table.setCurrentCell(0, 0)
    editor.add_keyframe()
    assert editor.table.rowCount() == 6
    assert float(editor.table.item(1, 0).text()) == pytest.approx(0.1, abs=1e-6)
    editor.delete_keyframe()
    assert editor.table.rowCount() == 5
    path = editor.save_csv(tmp_path / "keys.csv")
    editor.set_keyframes([])
    loaded = editor.load_csv(path)
    assert len(loaded) == 5 and loaded[0].insertion == (0.0, 0.0, 0.0)
    assert ws.paths_box.isChecked() is False
    ws.paths_box.setChecked(True)
    assert "paths" in ws.plotter.actors and "keys" in ws.plotter.actors


@pytest.mark.parametrize(
    "text,message",
    [
        ("time,ox,oy\n0,1,2\n", "missing"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,1,1,x\n1,0,0,0,1,1,1\n", "expected a number"),
        ("time,ox,oy,oz,ix,iy,iz\n1,0,0,0,1,1,1\n0,0,0,0,1,1,1\n", "expected a time after"),
        ("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,1,1,1\n", "at least 2"),
    ],
)
def test_bad_keyframe_csv_is_named(workspace, tmp_path, text, message):
    from pipeline.errors import FormatError

    path = tmp_path / "bad.csv"
    path.write_text(text)
    with pytest.raises(FormatError, match=message):
        workspace.keyframe_editor.load_csv(path)


def test_zero_length_frame_shows_a_warning_on_the_timeline(workspace, tmp_path):
    ws = workspace
    name = ws.scene.chosen[0]
    wf = ws.scene.wireframe(name)
    o, i = tuple(wf.origin), tuple(wf.insertion)
    path = write_keyframes_csv(tmp_path / "k.csv", [Keyframe(0, o, i), Keyframe(1, o, o), Keyframe(2, o, i)])
    assert ws.apply_trajectory(str(path), name)
    ws.bar.seek(9)
    drawn = surface_points(ws)
    ws.bar.seek(10)  # t = 10/19 of the way: between the keyframes, not zero
    ws.frames_spin.setValue(21)
    assert not ws.preparing  # the frame count alone needs no new meshes
    ws.bar.seek(10)  # exactly the middle keyframe: origin meets insertion
    assert ws.last_frame.skipped
    assert "skipped" in ws.bar.warning_label.text() and name in ws.bar.warning_label.text()
    ws.bar.seek(9)  # a tenth of its length: posed (its slices may crowd, with a warning of their own)
    assert "skipped" not in ws.bar.warning_label.text()
    assert drawn.shape == surface_points(ws).shape


def test_view_draws_the_scene_mesh_itself_cheaply(workspace):
    """The muscles' mapper reads the SceneMesh surface (no per-frame copying
    filter), with its own normals, culled back faces and one light."""
    ws = workspace
    actor = ws.plotter.actors["muscles"]
    assert actor.GetMapper().GetInput() is ws.scene_mesh.surface
    assert ws.scene_mesh.surface.GetPointData().GetNormals() is not None
    assert actor.GetProperty().GetBackfaceCulling()
    assert actor.GetProperty().GetInterpolation() != 0  # not flat: smooth from the model's normals
    assert ws.plotter.renderer.GetLights().GetNumberOfItems() == 1
    assert ws.plotter.ren_win.GetMultiSamples() == 0


def test_exported_frame_is_the_rendered_view(workspace):
    ws = workspace
    ws.bar.seek(7)
    image = ws.rendered_image()
    again = np.asarray(ws.plotter.screenshot(return_img=True))[..., :3]
    assert image.shape == again.shape and np.abs(image.astype(int) - again.astype(int)).max() <= 1


def test_view_shows_muscle_colour(workspace):
    ws = workspace
    image = np.asarray(ws.plotter.screenshot(return_img=True))[..., :3].astype(int)
    red = (image[..., 0] > 90) & (image[..., 0] > 2 * image[..., 1]) & (image[..., 0] > 2 * image[..., 2])
    assert red.sum() > 200


def test_exports_png_frames_and_series(workspace, qtbot, tmp_path):
    import pyvista as pv

    ws = workspace
    ws.frames_spin.setValue(4)
    task = ws.export_frames(tmp_path / "png")
    assert ws.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: ws.export_task is None, timeout=30000)
    files = sorted((tmp_path / "png").glob("*.png"))
    assert len(files) == 4 and ws.progress.value() == 1000
    from PIL import Image

    a, c = (np.asarray(Image.open(f)).astype(int) for f in (files[0], files[2]))
    assert np.abs(a - c).sum() > 0
    ws.export_vtp(tmp_path / "series")
    qtbot.waitUntil(lambda: ws.export_task is None, timeout=30000)
    reader = pv.get_reader(str(tmp_path / "series" / "muscles.pvd"))
    assert len(reader.time_values) == 4
    ws.export_csv(tmp_path / "m.csv")
    qtbot.waitUntil(lambda: ws.export_task is None, timeout=30000)
    assert len((tmp_path / "m.csv").read_text().splitlines()) == 1 + 4 * 3
    del task


def test_cancel_stops_an_export(workspace, qtbot, tmp_path):
    ws = workspace
    ws.frames_spin.setValue(200)
    ws.export_frames(tmp_path / "png")
    ws.cancel_export()
    qtbot.waitUntil(lambda: ws.export_task is None, timeout=30000)
    assert "cancelled" in ws.export_label.text()
    assert len(list((tmp_path / "png").glob("*.png"))) < 200


def test_synthetic_library_button_writes_and_loads(qtbot, gradient_study, tmp_path):
    from app.workspaces.timeline import TimelineWorkspace

    ws = TimelineWorkspace(StudyDocument(gradient_study))
    qtbot.addWidget(ws)
    try:
        assert ws.scene is None and not ws.synthetic_button.isHidden()
        ws.lat_spin.setValue(6)
        ws.long_spin.setValue(6)
        assert ws.make_synthetic_library(tmp_path / "lib")
        assert len(ws.scene.muscles) == 31
        settle(ws, qtbot)
        assert ws.scene_mesh.n_muscles == 31 and ws.scene_mesh.n_lat == 6
        assert all(n.startswith("synthetic") for n in ws.scene.muscles)
        assert len(list((tmp_path / "lib").glob("*.points"))) == 31
    finally:
        ws.close_workspace()


def test_a_long_trajectory_spec_wraps_inside_its_panel(workspace):
    from PySide6.QtCore import QRect, Qt

    ws = workspace
    spec = "flex:12.500,-40.250,310.125:0.000,0.707,0.707:120:loop"
    assert ws.apply_trajectory(spec, None)
    label = ws.trajectory_label
    assert label.toolTip() == f"all: {spec}"
    assert label.text().replace("\u200b", "") == f"all: {spec}"
    room = QRect(0, 0, label.width(), 10_000)
    wrapped = label.fontMetrics().boundingRect(room, Qt.TextFlag.TextWordWrap, label.text())
    assert wrapped.width() <= label.width() and wrapped.height() > label.fontMetrics().height()
