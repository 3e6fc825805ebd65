"""The Library tab: every ``.points`` file of the study with its planes, length and volume, posed."""

import re

import numpy as np
import pytest
from PySide6.QtCore import Qt

from app.main_window import MainWindow
from pipeline.io.points import write_points
from pipeline.model.library import summarise_library
from pipeline.model.synthetic_library import make_synthetic_library, write_synthetic_library


@pytest.fixture
def library_window(qtbot, gradient_study):
    write_synthetic_library(gradient_study.points_dir, 3)
    (gradient_study.points_dir / "torn.points").write_text("numplanes 3\ntendon 0\noffset 1 2\n")
    w = MainWindow(gradient_study)
    qtbot.addWidget(w)
    w.resize(1300, 720)
    w.show()
    qtbot.waitExposed(w)
    tab = [w.tabs.tabText(i) for i in range(w.tabs.count())].index("Library")
    qtbot.mouseClick(w.tabs.tabBar(), Qt.MouseButton.LeftButton, pos=w.tabs.tabBar().tabRect(tab).center())
    qtbot.waitUntil(lambda: w.tabs.currentIndex() == tab)
    ws = w.tabs.currentWidget()
    yield w, ws
    ws.close_workspace()


def test_the_table_lists_every_file_with_the_pipeline_figures(library_window, gradient_study):
    w, ws = library_window
    assert type(ws).__name__ == "LibraryWorkspace"
    expected = summarise_library(gradient_study.points_dir)
    assert ws.muscle_names() == [e.name for e in expected.entries] == [f"synthetic spindle 0{k}" for k in (1, 2, 3)]
    for row, e in enumerate(expected.entries):
        cells = [ws.table.item(row, c).text() for c in range(4)]
        assert cells == [e.name, "9", f"{e.length_mm:.1f}", f"{e.volume_mm3:,.0f}"]
    assert "torn.points" in ws.table.item(3, 0).text() and "does not read" in ws.table.item(3, 0).text()
    assert "torn.points" in ws.table.item(3, 6).text()


def test_the_preview_poses_the_library_at_the_stretch_and_keeps_the_volume(library_window, qtbot):
    w, ws = library_window
    rect = ws.table.visualItemRect(ws.table.item(1, 0))
    qtbot.mouseClick(ws.table.viewport(), Qt.MouseButton.LeftButton, pos=rect.center())
    assert ws.selected_muscle() == "synthetic spindle 02"
    assert sorted(ws.view.layers()) == [f"muscle: synthetic spindle 0{k}" for k in (1, 2, 3)]
    assert ws.view.actor("muscle: synthetic spindle 02").GetProperty().GetOpacity() == 1.0
    assert ws.view.actor("muscle: synthetic spindle 01").GetProperty().GetOpacity() < 0.5
    rest_length = ws.view.layer_data("muscle: synthetic spindle 02").bounds
    shot = ws.view.screenshot()
    assert shot.std() > 5  # the muscles are drawn
    ws.stretch.setFocus()
    ws.stretch.selectAll()
    qtbot.keyClicks(ws.stretch, "1.3")
    qtbot.keyClick(ws.stretch, Qt.Key.Key_Enter)
    qtbot.waitUntil(lambda: "1.30 × rest" in ws.measure_label.text())
    text = ws.measure_label.text()
    length, rest = (float(v) for v in re.findall(r"length ([\d.]+) mm \(rest ([\d.]+)\)", text)[0])
    assert length == pytest.approx(1.3 * rest, rel=1e-3)
    change = float(re.search(r"([+-][\d.]+)%\)", text).group(1))
    assert abs(change) < 2.0
    assert ws.view.layer_data("muscle: synthetic spindle 02").bounds != rest_length


def test_an_export_shows_in_the_table_at_once(library_window, gradient_study):
    w, ws = library_window
    extra = make_synthetic_library(5)[4]
    write_points(gradient_study.points_dir / f"{extra.name}.points", extra)
    w.document.pointsChanged.emit(extra.name)
    assert extra.name in ws.muscle_names() and len(ws.muscle_names()) == 4
    assert np.isfinite([e.volume_mm3 for e in ws.library.entries]).all()
