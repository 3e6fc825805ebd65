"""``musclebench labels import|export`` and ``study from-labels``: JSON, files, round trip, exit 2."""

import json

import nibabel as nib
import numpy as np
import pytest
import pyvista as pv

from app.cli import main
from pipeline.io.label_write import write_labels
from pipeline.io.outlines import load_outlines
from pipeline.io.study import Study
from pipeline.outline.masks import OUTLINES, MaskSource
from pipeline.surface.voxelize import voxelize_meshes


@pytest.fixture
def seg_file(tmp_path):
    meshes = {
        "biceps": pv.ParametricEllipsoid(6, 5, 8).translate((-30, 12, 80)).triangulate().clean(),
        "brachialis": pv.ParametricEllipsoid(4, 4, 6).translate((-22, 14, 76)).triangulate().clean(),
    }
    lm = voxelize_meshes(meshes, pixel_mm=0.5, slice_mm=1.0)
    write_labels(tmp_path / "arm.seg.nrrd", lm)
    return tmp_path / "arm.seg.nrrd", lm


def run_json(args, capsys):
    code = main([*args, "--json"])
    captured = capsys.readouterr()
    return code, (json.loads(captured.out) if captured.out.strip() else None), captured.err


def test_from_labels_then_export_and_import_round_trip(seg_file, tmp_path, capsys):
    seg, lm = seg_file
    code, out, _ = run_json(["study", "from-labels", str(seg), str(tmp_path / "s")], capsys)
    assert code == 0
    assert [m["name"] for m in out["muscles"]] == ["biceps", "brachialis"]
    np.testing.assert_allclose(out["space_origin"], lm.affine[:3, 3])
    study = Study.load(tmp_path / "s")
    before = {n: load_outlines(study, n) for n in ("biceps", "brachialis")}
    code, out, _ = run_json(["labels", "export", str(study.root), str(tmp_path / "out.nii.gz")], capsys)
    assert code == 0 and out["layers"] == 2 and out["overlapping_voxels"] > 0
    img = nib.load(tmp_path / "out.nii.gz")
    np.testing.assert_allclose(np.diag([-1, -1, 1, 1]) @ img.affine, study.affine)
    code, out, _ = run_json(["labels", "export", str(study.root), str(tmp_path / "out.seg.nrrd")], capsys)
    assert code == 0 and [s["layer"] for s in out["segments"]] == [0, 1]
    code, out, _ = run_json(["labels", "import", str(study.root), str(tmp_path / "out.seg.nrrd")], capsys)
    assert code == 0 and out["empty"] == [] and out["unknown_values"] == []
    assert all(m["replaced_slices"] == [] for m in out["muscles"])
    for name, old in before.items():
        new = load_outlines(study, name)
        assert new.slices.keys() == old.slices.keys()
        assert all(new.slices[k].regions == old.slices[k].regions for k in new.slices)
        assert np.array_equal(MaskSource(study, name, OUTLINES).muscle_masks(), lm.mask(name))


def test_import_refuses_another_grid_and_resamples_when_asked(seg_file, tmp_path, capsys):
    seg, lm = seg_file
    assert main(["study", "from-labels", str(seg), str(tmp_path / "s")]) == 0
    capsys.readouterr()
    shifted = lm.affine.copy()
    shifted[0, 3] += 1.5  # three pixels to the left
    from pipeline.io.label_map import LabelMap

    write_labels(tmp_path / "shifted.nii.gz", LabelMap(lm.layers[:1], shifted, lm.segments[:1], "shifted"))
    code, out, err = run_json(["labels", "import", str(tmp_path / "s"), str(tmp_path / "shifted.nii.gz")], capsys)
    assert code == 2 and out is None
    assert "shifted.nii.gz" in err and "origin" in err and "3.00 x 0.00 x 0.00 voxels" in err and "--resample" in err
    code, out, _ = run_json(
        ["labels", "import", str(tmp_path / "s"), str(tmp_path / "shifted.nii.gz"), "--resample"], capsys
    )
    assert code == 0 and out["resampled"][0].startswith("origin")
    # without --names a NIfTI's labels are label_1...; the ITK-SNAP file written beside it names them
    assert [m["name"] for m in out["muscles"]] == ["label_1"]
    study = Study.load(tmp_path / "s")
    moved = MaskSource(study, "label_1", OUTLINES).muscle_masks()
    assert np.array_equal(moved[:, :, 3:], lm.mask("biceps")[:, :, :-3])
    code, out, _ = run_json(
        [
            "labels",
            "import",
            str(study.root),
            str(tmp_path / "shifted.nii.gz"),
            "--resample",
            "--names",
            str(tmp_path / "shifted.label.txt"),
        ],
        capsys,
    )
    assert code == 0 and [m["name"] for m in out["muscles"]] == ["biceps"]
    assert out["muscles"][0]["replaced_slices"]  # the resampled biceps replaced the voxelised one
    assert (study.outlines_dir / ".biceps.before-import.json").is_file()


def test_bad_input_exits_2_with_the_file(tmp_path, capsys):
    (tmp_path / "junk.nii.gz").write_bytes(b"not a nifti")
    assert main(["study", "from-labels", str(tmp_path / "junk.nii.gz"), str(tmp_path / "s")]) == 2
    assert "junk.nii.gz" in capsys.readouterr().err
    assert main(["labels", "export", str(tmp_path / "nostudy"), str(tmp_path / "o.seg.nrrd")]) == 2
    assert "study.json is missing" in capsys.readouterr().err
