"""The Outline tab as a new user meets it: empty slices, undone seeds, reports per muscle, a slider too far."""

import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtWidgets import QApplication

from app.main_window import MainWindow
from pipeline.io.outlines import outlines_path
from pipeline.outline.raster import rasterize
from pipeline.phantom.truth import load_truth


def open_window(qtbot, study):
    w = MainWindow(study)
    qtbot.addWidget(w)
    w.resize(1300, 720)
    w.show()
    qtbot.waitExposed(w)
    w.windowHandle().requestActivate()
    qtbot.waitUntil(w.isActiveWindow)
    return w, w.workspace("SliceEditorWorkspace")


def press(qtbot, key, modifier=Qt.KeyboardModifier.NoModifier):
    qtbot.keyClick(QApplication.focusWidget(), key, modifier)


def click_seed(qtbot, ws, x, y):
    p = ws.view.view_pos(x + 0.5, y + 0.5)
    qtbot.mouseClick(ws.view.viewport(), Qt.MouseButton.LeftButton, pos=QPoint(p.x(), p.y()))
    qtbot.waitUntil(lambda: ws._rough_task is None, timeout=15000)


@pytest.fixture
def phantom_window(qtbot, small_phantom_copy):
    w, ws = open_window(qtbot, small_phantom_copy)
    yield w, ws, load_truth(small_phantom_copy)
    ws.close_workspace()


def test_refinements_of_an_empty_slice_change_nothing(phantom_window, qtbot):
    w, ws, _ = phantom_window
    w.document.set_muscle("biceps")
    for key, word in ((Qt.Key.Key_Y, "simplify"), (Qt.Key.Key_E, "erase islands"), (Qt.Key.Key_M, "smooth")):
        press(qtbot, key)
        assert f"nothing to {word}" in ws.messages[-1]
    assert w.document.undo_stack.count() == 0
    assert not outlines_path(w.document.study, "biceps").exists()


def test_undoing_a_rough_outline_takes_its_seed_away(phantom_window, qtbot):
    w, ws, truth = phantom_window
    m = truth.muscle("biceps")
    w.document.set_muscle("biceps")
    w.document.set_slice(m.seed["slice"])
    ws.set_step(1)
    click_seed(qtbot, ws, m.seed["x"], m.seed["y"])
    assert ws.current_outline() is not None and ws.seed_marker.isVisible()
    press(qtbot, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert ws.current_outline() is None and not ws.seed_marker.isVisible()
    # a threshold change no longer re-runs the undone seed
    ws.threshold_panel.slider("lab", "distance").set_value(ws.threshold_panel.slider("lab", "distance").value() + 2)
    ws.threshold_panel.flush()
    qtbot.wait(200)
    assert ws._rough_task is None and ws.current_outline() is None and w.document.undo_stack.index() == 0
    press(qtbot, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier)
    assert ws.current_outline() is not None and ws.seed_marker.isVisible()


def test_the_report_panel_shows_the_current_muscles_last_run(phantom_window, qtbot):
    w, ws, truth = phantom_window
    m = truth.muscle("biceps")
    w.document.set_muscle("biceps")
    w.document.set_slice(m.seed["slice"])
    ws.set_step(1)
    click_seed(qtbot, ws, m.seed["x"], m.seed["y"])
    ws.set_step(2)
    press(qtbot, Qt.Key.Key_BracketRight)
    qtbot.waitUntil(lambda: ws._long_task is None, timeout=20000)
    box = ws.refine_panel.report_box
    assert "biceps" in box.report_title.text() and box.report_table.rowCount() == 1
    assert box.report_table.item(0, 0).text() == str(m.seed["slice"] + 2)  # counted from 1
    w.document.set_muscle("deltoid")
    assert "deltoid" in box.report_title.text() and box.report_table.rowCount() == 0
    w.document.set_muscle("biceps")
    assert "biceps" in box.report_title.text() and box.report_table.rowCount() == 1


def test_a_distance_that_collapses_the_outline_keeps_the_good_one(qtbot, tmp_path, real_slice_path):
    from pipeline.io.images import load_image
    from pipeline.io.study import Study

    study = Study.create(tmp_path / "real", "real", [load_image(real_slice_path)], pixel_mm=0.33, slice_spacing_mm=1.0)
    w, ws = open_window(qtbot, study)
    seed = (390, 275)  # the arm's muscle
    w.document.set_muscle("Biceps brachii")
    ws.set_step(1)
    ws.threshold_panel.slider("lab", "distance").set_value(40.0)
    ws.threshold_panel.flush()
    ws.place_seed(*seed)  # the click, at exactly this pixel: the outcome at 42.5 depends on it
    qtbot.waitUntil(lambda: ws._rough_task is None, timeout=15000)
    good = ws.current_outline()
    assert good is not None and rasterize(good, study.shape)[seed[1], seed[0]] and 20000 < good.area_px < 40000
    slider = ws.threshold_panel.slider("lab", "distance").slider
    slider.setFocus()
    for _ in range(5):  # 0.5 per step: 40 -> 42.5
        qtbot.keyClick(slider, Qt.Key.Key_Right)
    assert ws.threshold_panel.slider("lab", "distance").value() == 42.5
    ws.threshold_panel.flush()
    qtbot.waitUntil(lambda: ws._rough_task is None and "kept" in ws.messages[-1], timeout=20000)
    assert "would jump from" in ws.messages[-1]
    assert ws.current_outline() == good
    assert w.document.undo_stack.count() == 1
    ws.close_workspace()
