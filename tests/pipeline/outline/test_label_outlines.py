"""Label maps to outlines and back; a study made from a label map alone."""

import json

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.io.label_write import write_labels
from pipeline.io.labels import read_labels
from pipeline.io.outlines import load_outlines
from pipeline.io.study import Study
from pipeline.outline.labels import labels_from_study, plan_label_import, save_label_import, study_from_labels
from pipeline.outline.masks import OUTLINES, MaskSource
from pipeline.surface.voxelize import voxelize_meshes


@pytest.fixture(scope="module")
def balls_map():
    """Two overlapping ellipsoids far from the origin, voxelised at 0.5 mm pixels and 1 mm slices."""
    a = pv.ParametricEllipsoid(6, 5, 8).translate((100, -40, 300)).triangulate().clean()
    b = pv.ParametricEllipsoid(4, 4, 6).translate((108, -38, 296)).triangulate().clean()
    return voxelize_meshes({"biceps": a, "brachialis": b}, pixel_mm=0.5, slice_mm=1.0), a


def test_voxelised_meshes_sit_where_the_meshes_are(balls_map):
    lm, a = balls_map
    assert [s.layer for s in lm.segments] == [0, 1]  # they overlap
    voxel = float(np.prod(lm.spacing))
    assert lm.mask("biceps").sum() * voxel == pytest.approx(a.volume, rel=0.02)
    k, r, c = np.argwhere(lm.mask("biceps")).mean(axis=0)
    centre = lm.affine @ [c, r, k, 1]
    np.testing.assert_allclose(centre[:3], (100, -40, 300), atol=0.1)


def test_study_from_labels_keeps_the_geometry_colours_and_outlines(balls_map, tmp_path):
    lm, _ = balls_map
    study, plan = study_from_labels(lm, tmp_path / "s", name="balls")
    np.testing.assert_allclose(study.affine, lm.affine)
    reopened = Study.load(tmp_path / "s")
    np.testing.assert_allclose(reopened.affine, lm.affine)
    assert json.loads((tmp_path / "s" / "study.json").read_text())["space"].startswith("left-posterior-superior")
    for s in lm.segments:
        assert np.array_equal(MaskSource(reopened, s.name, OUTLINES).muscle_masks(), lm.mask(s))
        assert {o.status for o in load_outlines(reopened, s.name).slices.values()} == {"imported"}
    k, r, c = np.argwhere(lm.mask("brachialis") & ~lm.mask("biceps"))[0]
    assert tuple(reopened.image(k)[r, c]) == tuple(int(round(255 * v)) for v in lm.segment("brachialis").color)
    assert tuple(reopened.image(0)[0, 0]) == (0, 0, 0)
    with pytest.raises(MuscleBenchError, match="new or empty folder"):
        study_from_labels(lm, tmp_path / "s")


def test_export_then_import_gives_the_same_outlines(balls_map, tmp_path):
    lm, _ = balls_map
    study, _ = study_from_labels(lm, tmp_path / "s")
    before = {s.name: load_outlines(study, s.name) for s in lm.segments}
    for name in ("out.seg.nrrd", "out.nii.gz"):
        exported = labels_from_study(study)
        assert [s.layer for s in exported.segments] == [0, 1]
        write_labels(tmp_path / name, exported)
    seg = read_labels(tmp_path / "out.seg.nrrd")
    plan = plan_label_import(study, seg)
    assert all(plan.replaced(n) == [] for n in plan.after)
    for name, outlines in plan.after.items():
        assert outlines.slices.keys() == before[name].slices.keys()
        assert all(outlines.slices[k].regions == before[name].slices[k].regions for k in outlines.slices)


def test_import_replaces_changed_slices_and_keeps_a_copy(balls_map, tmp_path):
    lm, _ = balls_map
    study, _ = study_from_labels(lm, tmp_path / "s")
    edited = lm.layers.copy()
    k = int(np.flatnonzero(lm.mask("biceps").any(axis=(1, 2)))[3])
    edited[0, k] = 0
    edited[0, k, 10:14, 10:14] = 1
    from pipeline.io.label_map import LabelMap

    plan = plan_label_import(study, LabelMap(edited, lm.affine, lm.segments, "edited"))
    assert plan.replaced("biceps") == [k] and plan.replaced("brachialis") == []
    save_label_import(study, plan)
    assert (study.outlines_dir / ".biceps.before-import.json").is_file()
    assert MaskSource(study, "biceps", OUTLINES).muscle_masks()[k].sum() == 16
