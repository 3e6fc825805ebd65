"""The workbench window under Xvfb: opens a study, browses slices, reports pixels."""

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from app.main_window import MainWindow
from widgets.qt_image import qimage_to_rgb


@pytest.fixture
def window(qtbot, gradient_study):
    w = MainWindow(gradient_study)
    qtbot.addWidget(w)
    w.resize(1000, 700)
    w.show()
    qtbot.waitExposed(w)
    return w


def test_slider_changes_the_shown_slice(window, qtbot):
    ws = window.workspace("SlicesWorkspace")
    before = qimage_to_rgb(ws.view.grab().toImage())
    ws.slider.setValue(3)
    qtbot.waitUntil(lambda: window.document.current_slice == 3)
    after = qimage_to_rgb(ws.view.grab().toImage())
    assert np.abs(after.astype(int) - before.astype(int)).mean() > 5
    # the blue channel carries the slice number: 120 on slice 3
    assert ws.view.image[0, 0, 2] == 120
    assert "4 / 4" in ws.slice_label.text() and "z = 4.0 mm" in ws.slice_label.text()


def test_wheel_and_keys_step_slices(window, qtbot):
    ws = window.workspace("SlicesWorkspace")
    ws.view.setFocus()
    qtbot.keyClick(ws.view, Qt.Key.Key_PageDown)
    qtbot.keyClick(ws.view, Qt.Key.Key_PageDown)
    assert window.document.current_slice == 2
    qtbot.keyClick(ws.view, Qt.Key.Key_Up)
    assert window.document.current_slice == 1
    assert ws.slider.value() == 1


def test_status_bar_reports_pixel_mm_and_rgb(window, qtbot):
    ws = window.workspace("SlicesWorkspace")
    window.document.set_slice(2)
    pos = ws.view.view_pos(30.5, 20.5)
    qtbot.mouseMove(ws.view.viewport(), QPoint(pos.x(), pos.y()))
    qtbot.waitUntil(lambda: "RGB" in window.cursor_label.text())
    text = window.cursor_label.text()
    assert "px (30, 20)" in text
    assert "RGB (30, 20, 80)" in text
    assert "mm (15.00, 10.00, 6.00)" in text  # pixel centres: x = col * 0.5 mm


def test_screenshot_is_not_blank(window, tmp_path):
    shot = qimage_to_rgb(window.grab().toImage())
    assert shot.shape[0] > 500 and shot.std() > 10
    window.grab().save(str(tmp_path / "window.png"))
    assert (tmp_path / "window.png").stat().st_size > 1000


def test_bad_study_shows_a_dialog_and_keeps_running(window, tmp_path, qtbot):
    import app.errors

    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "study.json").write_text("[1, 2")
    assert window.open_study(tmp_path / "bad") is False
    assert "study.json" in app.errors.last_error
    assert window.document.study.name == "gradient"


def test_opens_on_the_phantom_when_there_is_no_study(qtbot, phantom_study, monkeypatch):
    """With no study given and none remembered, the workbench opens the phantom."""
    import shutil

    import app.main_window as mw

    target = mw.data_dir() / "phantom-seed0"
    shutil.copytree(phantom_study.root, target)  # as if generated on an earlier run
    study = mw.initial_study(None)
    assert study.root == target and study.synthetic
    w = MainWindow(study)
    qtbot.addWidget(w)
    w.show()
    qtbot.waitExposed(w)
    assert "synthetic" in w.windowTitle()
    from pipeline.phantom.generate import load_truth

    ws = w.workspace("SlicesWorkspace")
    seed = load_truth(study).muscles[0].seed  # a pixel inside a muscle
    k, col, row = seed["slice"], seed["x"], seed["y"]
    w.document.set_slice(k)
    np.testing.assert_array_equal(ws.view.image, study.image(k))
    pos = ws.view.view_pos(col + 0.5, row + 0.5)
    qtbot.mouseMove(ws.view.viewport(), QPoint(pos.x(), pos.y()))
    r, g, b = (int(v) for v in study.image(k)[row, col])
    qtbot.waitUntil(lambda: f"px ({col}, {row})" in w.cursor_label.text())
    assert f"RGB ({r}, {g}, {b})" in w.cursor_label.text()
    assert r < 120 and r > b, "the seed pixel is dark red-brown muscle"
    assert settings_last_study() == str(target.resolve())


def settings_last_study():
    from app.main_window import settings

    return settings().value("last_study")


def test_missing_study_on_the_command_line_exits_2(capsys, tmp_path):
    from app.cli import main

    assert main(["gui", str(tmp_path / "nowhere")]) == 2
    assert "study.json is missing" in capsys.readouterr().err


def _on_screen(widget) -> np.ndarray:
    """What the X server shows of ``widget``: native 3D views included."""
    from PySide6.QtWidgets import QApplication

    corner = widget.mapToGlobal(QPoint(0, 0))
    shot = QApplication.primaryScreen().grabWindow(0, corner.x(), corner.y(), widget.width(), widget.height())
    return qimage_to_rgb(shot.toImage())


def test_3d_views_of_hidden_tabs_stay_off_screen(window, qtbot):
    """The 3D views draw in native windows; once their tab is left, the
    screen shows exactly what Qt paints for the current tab."""
    window.move(0, 0)
    for k in range(window.tabs.count()):
        window.tabs.setCurrentIndex(k)
        qtbot.wait(150)
    window.tabs.setCurrentIndex(0)
    qtbot.wait(300)
    painted = qimage_to_rgb(window.tabs.grab().toImage()).astype(int)
    screen = _on_screen(window.tabs).astype(int)
    assert screen.shape == painted.shape
    assert np.mean(np.abs(screen - painted).max(axis=2) > 8) < 0.001


def test_start_up_objects_are_frozen_out_of_full_collections():
    import gc

    from app.main_window import freeze_startup_objects

    before = gc.get_freeze_count()
    try:
        freeze_startup_objects()
        assert gc.get_freeze_count() > max(before, 1000)
    finally:
        gc.unfreeze()
