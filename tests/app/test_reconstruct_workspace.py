"""The surface workspace under Xvfb: reconstruct a phantom muscle from the
GUI, see it in 3D with its outline rings, and cancel leaving no file."""

import numpy as np
import pytest
from PySide6.QtCore import Qt

from app.document import StudyDocument
from app.workspaces.reconstruct import (
    SOURCE_OUTLINES,
    SOURCE_TRUTH,
    ReconstructWorkspace,
    outline_rings_world,
)
from pipeline.io.outlines import MuscleOutlines, save_outlines
from pipeline.outline.raster import outline_from_mask
from pipeline.phantom.generate import make_phantom_study
from pipeline.phantom.truth import load_truth
from pipeline.surface.reconstruct import mesh_paths

MUSCLE = "coracobrachialis"


@pytest.fixture(scope="module")
def phantom(tmp_path_factory):
    """A small phantom (12 slices of 160 px), shared by this module's tests."""
    return make_phantom_study(tmp_path_factory.mktemp("recon") / "phantom", seed=3, slices=12, size=160)


@pytest.fixture
def workspace(qtbot, phantom):
    for path in phantom.meshes_dir.iterdir():
        path.unlink()
    ws = ReconstructWorkspace(StudyDocument(phantom))
    qtbot.addWidget(ws)
    ws.resize(1000, 650)
    ws.show()
    qtbot.waitExposed(ws)
    ws.set_source(SOURCE_TRUTH)
    ws.set_muscle(MUSCLE)
    ws.decimation_combo.setCurrentText("schroeder")
    ws.smoothing_combo.setCurrentText("sinc")
    yield ws
    ws.close_workspace()


def _muscle_pixels(img: np.ndarray) -> float:
    r, g, b = (img[..., i].astype(int) for i in range(3))
    return float(((r > 60) & (r > 1.8 * g) & (r > 1.8 * b)).mean())


def test_reconstruct_from_the_gui_shows_the_muscle(workspace, qtbot, phantom):
    ws = workspace
    truth = load_truth(phantom).muscle(MUSCLE)
    before = _muscle_pixels(ws.view.screenshot())
    changed = []
    ws.document.meshesChanged.connect(changed.append)
    ws.reconstruct_button.click()
    assert ws.task is not None and not ws.reconstruct_button.isEnabled() and ws.cancel_button.isEnabled()
    qtbot.waitUntil(lambda: ws.task is None, timeout=120000)
    assert changed == [MUSCLE]
    for name, path in mesh_paths(phantom.meshes_dir, MUSCLE).items():
        assert path.is_file(), name
    # the stage table holds the low mesh's size and a volume near the truth
    low_row = 4
    assert int(ws.stage_table.item(low_row, 3).text()) == ws.view.layer_data("low").n_points
    volume = float(ws.stage_table.item(low_row, 5).text())
    assert volume == pytest.approx(truth.volume_mm3, rel=0.15)
    assert all(bar.value() == 100 for bar in ws.stage_bars)

    assert ws.view.layer_visible("low") and not ws.view.layer_visible("raw")
    shown = _muscle_pixels(ws.view.screenshot())
    assert before < 0.001 and shown > 0.02
    ws.layer_boxes["low"].setChecked(False)
    ws.layer_boxes["rings"].setChecked(False)
    assert _muscle_pixels(ws.view.screenshot()) < 0.001
    ws.layer_boxes["raw"].setChecked(True)
    assert ws.view.layer_visible("raw") and _muscle_pixels(ws.view.screenshot()) > 0.02

    # one ring per slice the muscle covers, at that slice's height
    rings = ws.view.layer_data("rings")
    z_rings = np.unique(np.round(rings.points[:, 2], 6))
    slices = np.arange(truth.first_slice, truth.last_slice + 1)
    np.testing.assert_allclose(np.sort(z_rings), np.sort(phantom.z_mm[slices]), atol=1e-6)
    low = ws.view.layer_data("low")
    assert low.bounds[5] >= z_rings.max() and low.bounds[4] <= z_rings.min()


def test_cancel_leaves_no_files(workspace, qtbot, phantom):
    ws = workspace
    ws.smoothing_combo.setCurrentText("thesis")
    cancelled = []
    task = ws.start_reconstruction([MUSCLE])
    # the worker's first progress report cancels at once, in the worker's own
    # thread, so the run stops at its next check however late the GUI hears of it
    task.progress.connect(lambda stage, f: task.cancel(), Qt.ConnectionType.DirectConnection)
    task.progress.connect(lambda stage, f: ws.cancel())
    task.cancelledDone.connect(lambda: cancelled.append(True))
    # the workspace's own slot and this test's are two queued events: wait for both
    qtbot.waitUntil(lambda: ws.task is None and bool(cancelled), timeout=120000)
    assert cancelled == [True]
    assert sorted(p.name for p in phantom.meshes_dir.iterdir()) == []
    assert "cancelled" in ws.progress_label.text()
    assert ws.reconstruct_button.isEnabled() and not ws.cancel_button.isEnabled()


def test_outline_rings_follow_the_saved_outlines(phantom):
    truth = load_truth(phantom)
    label = truth.muscle(MUSCLE).label
    k = truth.muscle(MUSCLE).first_slice + 1
    outline = outline_from_mask(truth.labels[k] == label)
    save_outlines(phantom, MuscleOutlines(MUSCLE, {k: outline}))
    try:
        rings = outline_rings_world(phantom, MUSCLE, SOURCE_OUTLINES)
    finally:
        (phantom.outlines_dir / f"{MUSCLE}.json").unlink()
    assert len(rings) == sum(len(r.rings) for r in outline.regions)
    ring = rings[0]
    np.testing.assert_allclose(ring[:, 2], phantom.z_mm[k])
    outer = np.asarray(outline.regions[0].outer, float)
    np.testing.assert_allclose(ring[:, 0], outer[:, 0] * phantom.pixel_mm)  # the affine maps pixel centres


def test_outline_rings_lie_on_the_raw_surface(phantom):
    """Marching cubes (the thesis' surface) passes exactly where the outlines cross each slice."""
    from scipy.spatial import cKDTree

    from pipeline.surface.extract import SurfaceParams
    from pipeline.surface.reconstruct import ReconstructParams, reconstruct

    truth = load_truth(phantom)
    mask = truth.labels == truth.muscle(MUSCLE).label
    raw = reconstruct(mask, phantom.affine, ReconstructParams(surface=SurfaceParams(method="mc"))).meshes["raw"]
    rings = np.concatenate(outline_rings_world(phantom, MUSCLE, SOURCE_TRUTH, truth))
    distances = cKDTree(raw.points).query(rings)[0]
    assert distances.max() < 1e-6
