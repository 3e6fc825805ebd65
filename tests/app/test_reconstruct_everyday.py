"""The Surface tab as a user meets it: Reconstruct all goes on past a failing muscle and names it;
a stored mesh says when its outlines changed; reopening a study shows every stage's figures."""

import pytest
from PySide6.QtCore import Qt

import app.errors
from app.cli import main
from app.main_window import MainWindow
from pipeline.io.outlines import MuscleOutlines, load_outlines, save_outlines
from pipeline.io.study import Study
from pipeline.surface.reconstruct import mesh_paths


@pytest.fixture
def study(small_phantom_copy):
    """The small phantom with the biceps outlined from its truth and a scrap outlined on one slice only."""
    assert main(["outline", str(small_phantom_copy.root), "biceps", "--from-truth", "--json"]) == 0
    biceps = load_outlines(small_phantom_copy, "biceps")
    k = sorted(biceps.slices)[3]
    save_outlines(small_phantom_copy, MuscleOutlines("scrap", {k: biceps.slices[k]}))
    return Study.load(small_phantom_copy.root), k


def surface_tab(qtbot, study):
    w = MainWindow(study)
    qtbot.addWidget(w)
    w.resize(1300, 720)
    w.show()
    qtbot.waitExposed(w)
    index = [w.tabs.tabText(i) for i in range(w.tabs.count())].index("Surface")
    qtbot.mouseClick(w.tabs.tabBar(), Qt.MouseButton.LeftButton, pos=w.tabs.tabBar().tabRect(index).center())
    return w, w.tabs.currentWidget()


@pytest.mark.slow
def test_reconstruct_all_builds_the_others_and_names_the_failures(qtbot, study):
    """From the phantom's truth (the single-process chain), a muscle that fails does not stop the others."""
    study, k = study
    w, ws = surface_tab(qtbot, study)
    ws.set_source("phantom truth")
    wanted = ws.muscles()
    assert "scrap" in wanted and "biceps" in wanted  # scrap has outlines only, so no truth: it fails
    app.errors.last_error = None
    qtbot.mouseClick(ws.reconstruct_all_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: ws.task is None, timeout=300000)
    built = [m for m in wanted if mesh_paths(study.meshes_dir, m)["low"].is_file()]
    assert "biceps" in built and len(built) == len(wanted) - 1
    text = app.errors.last_error
    assert text.startswith(f"1 of {len(wanted)} muscles were not built") and "scrap" in text
    assert "not built: scrap" in ws.progress_label.text()
    ws.close_workspace()


def test_the_batch_names_a_failing_muscle_with_its_slice_counted_from_1(qtbot, study):
    study, k = study
    w, ws = surface_tab(qtbot, study)
    ws.set_source("outlines")
    qtbot.mouseClick(ws.reconstruct_all_button, Qt.MouseButton.LeftButton)
    qtbot.waitUntil(lambda: ws.task is None, timeout=300000)
    assert mesh_paths(study.meshes_dir, "biceps")["low"].is_file()
    assert ws.batch_rows.state("scrap") == f"failed: only slice {k + 1} has an outline: " + (
        "a surface needs outlines on at least two neighbouring slices"
    )
    ws.close_workspace()


def test_a_mesh_older_than_its_outlines_says_so_and_reopening_shows_every_stage(qtbot, study):
    study, k = study
    assert main(["reconstruct", str(study.root), "biceps", "--json"]) == 0
    w, ws = surface_tab(qtbot, study)
    ws.set_source("outlines")
    ws.set_muscle("biceps")
    assert not ws.out_of_date and "out of date" not in ws.mesh_info.text()
    for row in range(ws.stage_table.rowCount()):  # every stage, "high" too, from the stored files
        assert ws.stage_table.item(row, 3).text().isdigit(), ws.stage_table.item(row, 0).text()
    editor = w.workspace("SliceEditorWorkspace")
    w.document.set_muscle("biceps")
    w.document.set_slice(k)
    assert editor.delete_outline()
    assert ws.out_of_date and "out of date" in ws.mesh_info.text()
    ws.close_workspace()
