"""File > Import labels and Export labels in the main window: one undo step, resampling only when agreed."""

import numpy as np
import pytest
import pyvista as pv

from app.main_window import MainWindow
from pipeline.io.label_map import LabelMap
from pipeline.io.label_write import write_labels
from pipeline.io.labels import read_labels
from pipeline.io.outlines import load_outlines
from pipeline.outline.labels import study_from_labels
from pipeline.outline.masks import OUTLINES, MaskSource
from pipeline.surface.voxelize import voxelize_meshes


@pytest.fixture
def label_window(qtbot, tmp_path):
    ball = pv.ParametricEllipsoid(6, 5, 6).translate((20, 30, 40)).triangulate().clean()
    lm = voxelize_meshes({"biceps": ball}, pixel_mm=0.5, slice_mm=1.0)
    study, _ = study_from_labels(lm, tmp_path / "study")
    w = MainWindow(study)
    qtbot.addWidget(w)
    return w, study, lm


def test_export_then_import_a_shifted_map_is_one_undo_step(label_window, qtbot, tmp_path, monkeypatch):
    window, study, lm = label_window
    actions = [a.text() for a in window.menuBar().actions()[0].menu().actions()]
    assert {"Import &labels...", "Import PNG &masks...", "&Export labels..."} <= set(actions)
    window.labels.export_labels(tmp_path / "out.seg.nrrd")
    qtbot.waitUntil(lambda: window.labels.task is None, timeout=30000)
    back = read_labels(tmp_path / "out.seg.nrrd")
    assert np.array_equal(back.mask("biceps"), lm.mask("biceps"))

    before = MaskSource(study, "biceps", OUTLINES).muscle_masks()
    shifted = lm.affine.copy()
    shifted[0, 3] += 1.0  # two pixels to the left
    write_labels(tmp_path / "shifted.nii.gz", LabelMap(lm.layers, shifted, lm.segments, "shifted"))
    asked = []
    monkeypatch.setattr(window.labels, "ask_resample", lambda message: asked.append(message) or False)
    window.labels.import_labels(tmp_path / "shifted.nii.gz")
    qtbot.waitUntil(lambda: window.labels.task is None, timeout=30000)
    assert asked and "origin" in asked[0] and "--resample" not in asked[0]
    assert np.array_equal(MaskSource(study, "biceps", OUTLINES).muscle_masks(), before)  # refused: nothing changed

    monkeypatch.setattr(window.labels, "ask_resample", lambda message: True)
    window.labels.import_labels(tmp_path / "shifted.nii.gz")
    qtbot.waitUntil(lambda: window.labels.task is None and window.labels.last_plan is not None, timeout=30000)
    qtbot.waitUntil(lambda: window.document.undo_stack.count() == 1, timeout=30000)
    moved = MaskSource(study, "label_1", OUTLINES).muscle_masks()
    assert np.array_equal(moved[:, :, 2:], before[:, :, :-2])
    assert {s.status for s in load_outlines(study, "label_1").slices.values()} == {"imported"}
    window.document.undo_stack.undo()
    assert not load_outlines(study, "label_1").slices
    assert np.array_equal(MaskSource(study, "biceps", OUTLINES).muscle_masks(), before)
