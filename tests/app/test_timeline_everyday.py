"""The Timeline tab follows the study's library, and the synthetic library is one click away, always."""

from pathlib import Path

import pytest
from PySide6.QtCore import Qt

from app.main_window import MainWindow
from pipeline.io.points import write_points
from pipeline.model.synthetic_library import make_synthetic_library


@pytest.fixture
def timeline(qtbot, gradient_study):
    w = MainWindow(gradient_study)
    qtbot.addWidget(w)
    w.resize(1300, 720)
    w.show()
    qtbot.waitExposed(w)
    index = [w.tabs.tabText(i) for i in range(w.tabs.count())].index("Timeline")
    qtbot.mouseClick(w.tabs.tabBar(), Qt.MouseButton.LeftButton, pos=w.tabs.tabBar().tabRect(index).center())
    ws = w.tabs.currentWidget()
    yield w, ws
    ws.close_workspace()


def test_an_export_shows_in_the_timeline_without_a_click(timeline, gradient_study):
    w, ws = timeline
    assert "0 muscles" in ws.library_label.text()
    muscle = make_synthetic_library(1)[0]
    write_points(gradient_study.points_dir / f"{muscle.name}.points", muscle)
    w.document.pointsChanged.emit(muscle.name)  # what the Slice planes tab's export emits
    assert "1 muscles" in ws.library_label.text() and ws.checked_muscles() == [muscle.name]


def test_the_synthetic_library_button_stays_and_its_folder_exists(timeline, gradient_study, monkeypatch, qtbot):
    w, ws = timeline
    asked = []

    def choose(parent, caption, folder):
        asked.append(folder)
        assert Path(folder).is_dir(), "the suggested folder must exist, or the dialog cannot choose it"
        return folder

    monkeypatch.setattr("app.workspaces.timeline.controller.QFileDialog.getExistingDirectory", choose)
    qtbot.mouseClick(ws.synthetic_button, Qt.MouseButton.LeftButton)
    assert asked == [str(gradient_study.root / "synthetic-library")]
    assert len(ws.checked_muscles()) == 31 and len(list(Path(asked[0]).glob("*.points"))) == 31
    assert ws.synthetic_button.isVisible()
    # the study's library stays as it was: an export into it does not replace the synthetic one shown
    muscle = make_synthetic_library(1)[0]
    write_points(gradient_study.points_dir / f"{muscle.name}.points", muscle)
    w.document.pointsChanged.emit(muscle.name)
    assert len(ws.checked_muscles()) == 31
