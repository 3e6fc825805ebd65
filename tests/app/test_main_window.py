"""The workbench window under Xvfb: opens a study, browses slices, reports pixels."""

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtGui import QKeySequence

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
    from pipeline.phantom.truth import load_truth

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


# -- everyday use: keys, focus, recent studies, failed opens -------------------------------------


@pytest.fixture
def active_window(qtbot, gradient_study):
    """The window on the gradient study, active, nothing clicked yet (as right after start-up)."""
    w = MainWindow(gradient_study)
    qtbot.addWidget(w)
    w.resize(1200, 700)
    w.show()
    qtbot.waitExposed(w)
    w.windowHandle().requestActivate()
    qtbot.waitUntil(w.isActiveWindow)
    return w


def press(qtbot, key, modifier=Qt.KeyboardModifier.NoModifier):
    """Press ``key`` where the keyboard focus is, as a user's key press goes."""
    from PySide6.QtWidgets import QApplication

    target = QApplication.focusWidget()
    assert target is not None, "no widget has the keyboard focus"
    qtbot.keyClick(target, key, modifier)


def square(x0=40, y0=30, side=40):
    from pipeline.io.outlines import Region, SliceOutline

    ring = np.array([[x0, y0], [x0 + side, y0], [x0 + side, y0 + side], [x0, y0 + side]], float)
    return SliceOutline([Region(ring)])


def saved_slices(study, muscle):
    import json

    from pipeline.io.outlines import outlines_path

    path = outlines_path(study, muscle)
    return sorted(json.loads(path.read_text())["slices"]) if path.exists() else []


def test_tabs_are_built_when_first_opened(active_window, qtbot):
    """Start-up builds the Outline tab only; every other tab is built, with its title, when opened."""
    import sys

    w = active_window
    assert [w.tabs.tabText(i) for i in range(5)] == ["Outline", "Surface", "Slice planes", "Library", "Timeline"]
    assert len(w.workspaces) == 1
    for i in range(1, 5):
        w.tabs.setCurrentIndex(i)
        ws = w.tabs.currentWidget()
        assert ws in w.workspaces and ws.title == w.tabs.tabText(i)
    assert len(w.workspaces) == 5 and "pyvista" in sys.modules
    assert [m.title() for m in w.workspace_menus].count("&Timeline") == 1


def test_redo_answers_ctrl_shift_z_and_ctrl_y(active_window, qtbot):
    w = active_window
    ws = w.workspace("SliceEditorWorkspace")
    w.document.set_muscle("square")
    assert ws.commit(1, square(), "test square")
    study = w.document.study
    for redo in (
        (Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier | Qt.KeyboardModifier.ShiftModifier),
        (Qt.Key.Key_Y, Qt.KeyboardModifier.ControlModifier),
    ):
        press(qtbot, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
        assert ws.current_outline(1) is None and saved_slices(study, "square") == []
        press(qtbot, *redo)
        assert ws.current_outline(1) == square() and saved_slices(study, "square") == ["1"]


def test_slice_keys_work_from_start_up_and_from_any_widget_of_the_workspace(active_window, qtbot):
    w = active_window
    ws = w.workspace("SliceEditorWorkspace")
    assert w.document.current_slice == 0
    press(qtbot, Qt.Key.Key_PageDown)  # nothing clicked yet
    assert w.document.current_slice == 1
    press(qtbot, Qt.Key.Key_Down)
    assert w.document.current_slice == 2
    press(qtbot, Qt.Key.Key_V)
    assert ws.tool == "vertex"

    # a click in the muscle table: PgDown steps the slice, the muscle stays
    table = ws.catalogue.table
    muscle = w.document.current_muscle
    rect = table.visualItemRect(table.item(3, 0))
    qtbot.mouseClick(table.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    muscle = w.document.current_muscle
    assert muscle == ws.catalogue.muscle_names()[3]
    press(qtbot, Qt.Key.Key_PageUp)
    assert w.document.current_slice == 1 and w.document.current_muscle == muscle

    # a click on the slice strip, then Ctrl+Delete deletes that slice's outline
    assert ws.commit(2, square(), "test square")
    from widgets.slice_strip import SliceThumbnail

    thumb = next(t for t in ws.strip.findChildren(SliceThumbnail) if t.k == 2 and t.isVisible())
    qtbot.mouseClick(thumb, Qt.MouseButton.LeftButton)
    assert w.document.current_slice == 2
    press(qtbot, Qt.Key.Key_Delete, Qt.KeyboardModifier.ControlModifier)
    assert ws.current_outline(2) is None and "2" not in saved_slices(w.document.study, muscle)


def test_no_seed_is_dropped_by_the_first_click_for_focus(active_window, qtbot):
    """The view has the focus from start-up, so keys need no click on the image first."""
    from PySide6.QtWidgets import QApplication

    ws = active_window.workspace("SliceEditorWorkspace")
    assert QApplication.focusWidget() is ws.view
    press(qtbot, Qt.Key.Key_PageDown)
    assert active_window.document.current_slice == 1 and active_window.document.undo_stack.count() == 0


def test_the_shortcuts_sheet_lists_every_key_of_every_tab_once_per_tab(active_window, qtbot):
    from PySide6.QtGui import QAction, QShortcut
    from PySide6.QtWidgets import QApplication

    from app.shortcuts import EVERYWHERE, SHORTCUTS, ShortcutsDialog, place

    w = active_window
    listed: dict[str, set[str]] = {}
    for _, keys, group, _ in SHORTCUTS:
        text = QKeySequence(keys).toString()
        assert text not in listed.get(place(group), set()), f"{keys} means two things in {place(group)}"
        listed.setdefault(place(group), set()).add(text)
    everywhere = listed.pop(EVERYWHERE)
    for tab_keys in listed.values():
        assert not tab_keys & everywhere
    tab_place = {w.tabs.tabText(i): f"{w.tabs.tabText(i)} tab" for i in range(w.tabs.count())}
    tab_place["Outline"] = "Outline tab"
    for i in range(w.tabs.count()):
        ws = w.tabs.widget(i)
        mine = listed.get(tab_place[w.tabs.tabText(i)], set()) | everywhere
        keys = [k for a in ws.findChildren(QAction) for k in a.shortcuts()]
        keys += [k for s in ws.findChildren(QShortcut) for k in s.keys()]
        keys += [k for m in getattr(ws, "menus", list)() for a in m.actions() for k in a.shortcuts()]
        assert keys or i > 0
        for key in keys:
            if not key.isEmpty():
                assert key.toString() in mine, f"{key.toString()} of the {w.tabs.tabText(i)} tab is not on the sheet"
    for action in w.findChildren(QAction):
        for key in action.shortcuts():
            if action.parent() is w or action.parent() is w.document:
                assert key.toString() in everywhere, key.toString()
    press(qtbot, Qt.Key.Key_F1)
    qtbot.waitUntil(
        lambda: any(isinstance(d, ShortcutsDialog) for d in QApplication.topLevelWidgets() if d.isVisible())
    )
    sheet = next(d for d in QApplication.topLevelWidgets() if isinstance(d, ShortcutsDialog) and d.isVisible())
    rows = {(sheet.table.item(r, 0).text(), sheet.table.item(r, 1).text()) for r in range(sheet.table.rowCount())}
    assert ("A", "Slice planes tab") in rows and ("A", "Outline tab: view") in rows
    assert ("Del", "Slice planes tab") in rows and ("Shift+N", "Slice planes tab") in rows
    sheet.close()


def test_recent_studies_with_one_entry_is_one_study(active_window, qtbot, tmp_path):
    from app.main_window import recent_studies, settings

    root = str(active_window.document.study.root.resolve())
    s = settings()
    s.setValue("recent_studies", root)  # what QSettings gives back for a one-entry list
    s.sync()
    assert recent_studies() == [root]
    active_window._fill_recent_menu()
    assert [a.text() for a in active_window.recent_menu.actions()] == [root]


def _truncated_study(tmp_path, gradient_study):
    import shutil

    bad = tmp_path / "truncated"
    shutil.copytree(gradient_study.root, bad)
    image = bad / gradient_study.image_files[0]
    data = image.read_bytes()
    image.write_bytes(data[: len(data) // 2])
    return bad


def test_a_study_whose_image_does_not_decode_leaves_the_current_one_open(active_window, tmp_path, qtbot):
    import app.errors

    w = active_window
    before, outline = w.document, w.workspace("SliceEditorWorkspace")
    title = w.windowTitle()
    bad = _truncated_study(tmp_path, w.document.study)
    assert w.open_study(bad) is False
    assert "0000" in app.errors.last_error or "slice" in app.errors.last_error
    assert w.document is before and w.windowTitle() == title
    assert w.tabs.count() == 5 and w.tabs.widget(0) is outline and outline.isVisible()
    press(qtbot, Qt.Key.Key_PageDown)
    assert w.document.current_slice == 1
    from app.main_window import recent_studies

    assert str(bad.resolve()) not in recent_studies()


def test_every_tab_fits_a_1366x768_laptop_screen(active_window, qtbot):
    """With a title bar and a panel, a 1366x768 screen leaves about 1366x700 for the window."""
    w = active_window
    for i in range(w.tabs.count()):
        w.tabs.setCurrentIndex(i)
    qtbot.wait(50)
    hint = w.minimumSizeHint()
    assert hint.width() <= 1366 and hint.height() <= 700, f"the window needs at least {hint.width()}x{hint.height()}"
    w.resize(1366, 700)
    qtbot.waitUntil(lambda: w.height() <= 700)
    for i in range(w.tabs.count()):
        w.tabs.setCurrentIndex(i)
        qtbot.wait(20)
        ws = w.tabs.currentWidget()
        need = ws.minimumSizeHint()
        assert ws.width() >= need.width() and ws.height() >= need.height(), w.tabs.tabText(i)
        assert ws.mapTo(w, ws.rect().bottomRight()).y() < w.height(), w.tabs.tabText(i)


@pytest.mark.slow
def test_start_up_imports_no_3d_library(gradient_study, tmp_path):
    """The first window shows the Outline tab only: VTK and pyvista wait for the first 3D tab."""
    import os
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from PySide6.QtWidgets import QApplication\n"
        "app = QApplication(sys.argv[:1])\n"
        "from app.main_window import MainWindow\n"
        "from pipeline.io.study import Study\n"
        "w = MainWindow(Study.load(sys.argv[1]))\n"
        "w.show()\n"
        "app.processEvents()\n"
        "print(w.tabs.count(), sorted(m for m in ('pyvista', 'pyvistaqt', 'vtkmodules') if m in sys.modules))\n"
    )
    env = {**os.environ, "QT_QPA_PLATFORM": "offscreen", "XDG_CONFIG_HOME": str(tmp_path / "config")}
    out = subprocess.run(
        [sys.executable, "-c", code, str(gradient_study.root)], capture_output=True, text=True, env=env, timeout=120
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split("\n")[-2] == "5 []"


def test_second_window_on_a_study_is_read_only_with_a_banner(qtbot, gradient_study):
    import os

    from pipeline.errors import MuscleBenchError
    from pipeline.io.outlines import MuscleOutlines, Region, SliceOutline, load_outlines, save_outlines
    from pipeline.io.study import Study

    first = MainWindow(gradient_study)
    qtbot.addWidget(first)
    assert first.document.read_only == ""
    second = MainWindow(Study.load(gradient_study.root))
    qtbot.addWidget(second)
    second.show()
    qtbot.waitExposed(second)
    assert f"pid {os.getpid()}" in second.document.read_only
    assert second.read_only_banner.isVisible() and "Read-only" in second.read_only_banner.text()
    assert "[read-only]" in second.windowTitle()
    square = SliceOutline([Region(np.array([[1.0, 1.0], [9.0, 1.0], [9.0, 9.0], [1.0, 9.0]]))])
    with pytest.raises(MuscleBenchError, match="read-only"):
        save_outlines(second.document.study, MuscleOutlines("m", {0: square}))
    assert load_outlines(gradient_study, "m").slices == {}
    first.close()
    third = MainWindow(Study.load(gradient_study.root))
    qtbot.addWidget(third)
    assert third.document.read_only == ""
    save_outlines(third.document.study, MuscleOutlines("m", {0: square}))
    assert list(load_outlines(gradient_study, "m").slices) == [0]
