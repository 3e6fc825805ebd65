""" "Reconstruct all" in the surface workspace runs the Dask batch: a row per muscle, failures named, Cancel."""

import pytest
import pyvista as pv

from app.document import StudyDocument
from app.workspaces.reconstruct import ReconstructWorkspace
from pipeline.outline.labels import study_from_labels
from pipeline.surface.reconstruct import mesh_paths
from pipeline.surface.voxelize import voxelize_meshes


@pytest.fixture
def label_study(tmp_path):
    meshes = {
        "biceps": pv.ParametricEllipsoid(15, 12, 30).translate((120, 60, 180)).triangulate().clean(),
        "deltoid": pv.ParametricEllipsoid(14, 9, 18).translate((130, 90, 200)).triangulate().clean(),
    }
    study, _ = study_from_labels(voxelize_meshes(meshes, pixel_mm=1.0, slice_mm=2.0), tmp_path / "study")
    (study.outlines_dir / "broken.json").write_text("{not json")
    return study


@pytest.mark.slow
def test_reconstruct_all_runs_every_muscle_and_names_the_failure(qtbot, label_study):
    ws = ReconstructWorkspace(StudyDocument(label_study))
    qtbot.addWidget(ws)
    ws.show()
    changed = []
    ws.document.meshesChanged.connect(changed.append)
    ws.reconstruct_all_button.click()
    assert ws.task is not None and ws.cancel_button.isEnabled() and not ws.reconstruct_all_button.isEnabled()
    assert [ws.batch_rows.item(i, 0).text() for i in range(3)] == ["biceps", "broken", "deltoid"]
    qtbot.waitUntil(lambda: ws.task is None, timeout=180000)
    assert sorted(changed) == ["biceps", "deltoid"]
    assert ws.batch_rows.state("biceps").startswith("done: ") and "mm^3" in ws.batch_rows.state("biceps")
    assert ws.batch_rows.state("broken").startswith("failed: ") and "broken.json" in ws.batch_rows.state("broken")
    assert "failed: broken" in ws.progress_label.text()
    for name in ("biceps", "deltoid"):
        assert mesh_paths(label_study.meshes_dir, name)["low"].is_file()
    assert ws.current_muscle() == "deltoid" and ws.view.layer_visible("low")
    ws.close_workspace()


@pytest.mark.slow
def test_cancel_stops_the_batch(qtbot, label_study):
    ws = ReconstructWorkspace(StudyDocument(label_study))
    qtbot.addWidget(ws)
    ws.reconstruct_all_button.click()
    ws.cancel_button.click()
    qtbot.waitUntil(lambda: ws.task is None, timeout=120000)
    assert ws.progress_label.text().startswith("cancelled")
    states = [ws.batch_rows.state(m) for m in ("biceps", "broken", "deltoid")]
    assert "cancelled" in states and all(s == "cancelled" or s.startswith(("done", "failed")) for s in states)
    assert not list(label_study.meshes_dir.glob(".*")), "no temporary files left"
    assert ws.reconstruct_all_button.isEnabled()
    ws.close_workspace()
