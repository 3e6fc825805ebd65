"""Widgets of the timeline under Xvfb: the fast 3D view options of MeshView,
the plots' playhead band repaint and the timeline bar's clock."""

import numpy as np
import pytest
import pyvista as pv
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QApplication
from pyvistaqt import QtInteractor

from pipeline.errors import MuscleBenchError
from widgets.measure_plots import MeasurePlots
from widgets.mesh_view import MeshView
from widgets.native_plotter import NativePlotter
from widgets.timeline_bar import TimelineBar

pytestmark = pytest.mark.gui


def _reddish(img: np.ndarray) -> np.ndarray:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return (r > 90) & (r > 2 * g) & (r > 2 * b)


def test_headlight_native_view_draws_with_one_light(qtbot):
    view = MeshView(lighting="headlight", native_window=True, gradient_background=False, multi_samples=0)
    qtbot.addWidget(view)
    view.resize(300, 300)
    view.show()
    qtbot.waitExposed(view)
    try:
        assert view.plotter.interactor.testAttribute(Qt.WidgetAttribute.WA_NativeWindow)
        assert view.plotter.renderer.GetLights().GetNumberOfItems() == 1
        assert view.plotter.ren_win.GetMultiSamples() == 0
        view.set_mesh("muscle", pv.Sphere(radius=10.0))
        view.reset_camera()
        shown = _reddish(view.screenshot())
        h, w = shown.shape
        assert shown[h // 3 : 2 * h // 3, w // 3 : 2 * w // 3].mean() > 0.9
        corner = view.screenshot()[:10, :10].reshape(-1, 3)
        assert np.all(np.abs(corner.astype(int) - corner[0].astype(int)) <= 1)  # flat background
    finally:
        view.close()


def test_native_view_swaps_its_frames_to_the_screen_itself(qtbot):
    """The native view's frames reach the screen without Qt composing them,
    and a hidden view skips rendering instead of drawing into nothing."""
    view = MeshView(lighting="headlight", native_window=True, gradient_background=False)
    qtbot.addWidget(view)
    view.resize(240, 240)
    view.move(900, 500)  # clear of the other tests' windows at the origin
    view.show()
    qtbot.waitExposed(view)
    try:
        assert isinstance(view.plotter, NativePlotter)
        assert "Generic" not in view.plotter.ren_win.GetClassName()
        view.set_mesh("muscle", pv.Sphere(radius=10.0))
        view.reset_camera()
        view.render()
        QApplication.processEvents()
        qtbot.waitUntil(lambda: _reddish(_on_screen(view))[80:160, 80:160].mean() > 0.9, timeout=10000)
        view.hide()
        view.set_mesh("muscle", pv.Sphere(radius=10.0), color=(0.1, 0.9, 0.1))
        view.render()  # hidden: nothing drawn, no error
        view.show()
        qtbot.waitExposed(view)
        view.render()

        def green_not_red() -> bool:
            shot = _on_screen(view)[80:160, 80:160].astype(int)
            green = (shot[..., 1] > 90) & (shot[..., 1] > 2 * shot[..., 0])
            return green.mean() > 0.9 and not _reddish(shot).any()

        qtbot.waitUntil(green_not_red, timeout=10000)
    finally:
        view.close()
    view.close()  # closing twice is harmless


def test_default_view_keeps_the_light_kit_and_is_native_on_x11(qtbot):
    view = MeshView()
    qtbot.addWidget(view)
    try:
        assert view.plotter.renderer.GetLights().GetNumberOfItems() == 5
        assert QApplication.platformName() == "xcb"  # the suite runs under Xvfb
        assert isinstance(view.plotter, NativePlotter)
    finally:
        view.close()


def test_pyvistaqt_view_remains_available(qtbot):
    view = MeshView(native_window=False)
    qtbot.addWidget(view)
    view.resize(200, 200)
    view.show()
    qtbot.waitExposed(view)
    try:
        assert isinstance(view.plotter, QtInteractor)
        assert not view.plotter.interactor.testAttribute(Qt.WidgetAttribute.WA_NativeWindow)
        view.set_mesh("muscle", pv.Sphere(radius=10.0))
        view.reset_camera()
        shown = _reddish(view.screenshot())
        assert shown[70:130, 70:130].mean() > 0.9
    finally:
        view.close()


def test_unknown_lighting_is_named():
    with pytest.raises(MuscleBenchError, match="spotlights"):
        MeshView(lighting="spotlights")


def _on_screen(widget) -> np.ndarray:
    """What the screen shows of ``widget`` (the flushed backing store, not a re-render)."""
    top_left = widget.mapToGlobal(QPoint(0, 0))
    pixmap = QApplication.primaryScreen().grabWindow(0, top_left.x(), top_left.y(), widget.width(), widget.height())
    image = pixmap.toImage().convertToFormat(pixmap.toImage().Format.Format_RGB888)
    return (
        np.frombuffer(image.constBits(), np.uint8)
        .reshape(image.height(), image.bytesPerLine())[:, : 3 * image.width()]
        .reshape(image.height(), image.width(), 3)
    )


def _playhead_columns(image: np.ndarray) -> np.ndarray:
    """Columns where most rows show the (anti-aliased) playhead blue (#2060c0)."""
    r, b = image[..., 0].astype(int), image[..., 2].astype(int)
    blue = (b - r > 80) & (b > 150)
    return np.flatnonzero(blue.mean(axis=0) > 0.3)


def test_playhead_moves_on_screen_by_repainting_its_band(qtbot):
    plots = MeasurePlots()
    qtbot.addWidget(plots)
    plots.resize(320, 600)
    plots.move(1250, 380)  # clear of the origin, where a stray render window of another test would cover it
    plots.show()
    plots.raise_()
    qtbot.waitExposed(plots)
    times = np.linspace(0.0, 1.0, 11)
    plots.set_series(
        times,
        title="test",
        length_mm=100 + 10 * times,
        volume_mm3=np.full(11, 2000.0),
        muscle_volume_mm3=np.full(11, 1900.0),
        areas_mm2={"slice 0": 50 + times},
    )
    qtbot.wait(100)
    picture = plots.picture
    assert picture.image.shape[:2] == (plots.picture_size().height(), plots.picture_size().width())
    # the picture's time axis: 0 s and 1 s at the ends of the axes
    left, right = picture.x_of(0.0), picture.x_of(1.0)
    assert 40 < left < right < picture.image.shape[1] - 5
    for when in (0.2, 0.8):
        count = plots.redraw_count
        plots.set_playhead(when)
        qtbot.waitUntil(lambda: plots.redraw_count > count, timeout=10000)
        x = left + when * (right - left)

        def shown_at_x():
            columns = _playhead_columns(_on_screen(plots))
            assert len(columns) and np.all(np.abs(columns - x) <= 3), f"playhead at {x:.0f}, blue columns {columns}"

        # the screen shows it once the window is flushed, which a loaded machine delays
        qtbot.waitUntil(shown_at_x, timeout=10000)


def test_render_measure_plots_rejects_mismatched_series():
    from widgets.measure_plots import render_measure_plots

    with pytest.raises(ValueError, match="expected every series of 3 values"):
        render_measure_plots(
            np.arange(3.0),
            title="x",
            length_mm=np.ones(3),
            volume_mm3=np.ones(2),
            muscle_volume_mm3=np.ones(3),
            areas_mm2={},
        )


def test_bar_plays_frame_after_frame_and_a_slot_can_pause_it(qtbot):
    bar = TimelineBar(n_frames=50, nominal_fps=1000.0)
    qtbot.addWidget(bar)
    seen = []

    def draw(frame):
        seen.append(frame)
        if len(seen) == 5:
            bar.pause()

    bar.frameChanged.connect(draw)
    bar.play()
    assert bar.playing
    qtbot.waitUntil(lambda: not bar.playing, timeout=5000)
    qtbot.wait(50)
    assert len(seen) == 5 and seen == sorted(seen)
    assert not bar._timer.isActive()


def test_bar_tells_which_frame_its_clock_reaches_next(qtbot):
    bar = TimelineBar(n_frames=40, nominal_fps=10.0)
    qtbot.addWidget(bar)
    assert bar.frame_after(0.5) is None  # paused
    bar.seek(10)
    bar.play()
    try:
        assert bar.frame_after(0.0) in (10, 11)
        assert bar.frame_after(1.0) in (20, 21)  # 10 frames per second of clock
        bar.set_speed(2.0)
        assert bar.frame_after(1.0) in (30, 31)
        bar.loop_box.setChecked(True)
        assert bar.frame_after(2.0) in (10, 11)  # 50 wraps to 10 on a 40-frame loop
        bar.loop_box.setChecked(False)
        assert bar.frame_after(2.0) is None  # past the end
    finally:
        bar.pause()


def test_bar_ticks_when_the_next_frame_is_due_and_drops_none_when_drawing_is_quick(qtbot):
    bar = TimelineBar(n_frames=400, nominal_fps=40.0)
    qtbot.addWidget(bar)
    seen, ticks = [], []
    bar.frameChanged.connect(seen.append)
    bar._timer.timeout.connect(lambda: ticks.append(1))
    bar.play()
    qtbot.wait(1000)
    bar.pause()
    steps = np.diff(seen)
    assert 34 <= len(seen) <= 42  # 40 frames per second of clock
    assert np.mean(steps == 1) > 0.9  # drawn one after the other
    assert len(ticks) <= 1.3 * len(seen)  # a tick per frame, not a beat of idle ticks
