"""Label map files: 3D Slicer segmentations, NRRD, NIfTI and PNG masks, and their geometry."""

import nibabel as nib
import nrrd
import numpy as np
import pytest
from PIL import Image

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.label_grid import fit_to_grid, geometry_differences
from pipeline.io.label_map import LPS_TO_RAS, LabelMap, Segment
from pipeline.io.label_write import write_labels
from pipeline.io.labels import read_labels, read_names, read_png_masks

#: A study-like grid: 0.5 mm pixels, 2 mm slices, slice 0 at z = 10, placed at x = -20, y = 5.
AFFINE = np.array([[0.5, 0, 0, -20.0], [0, 0.5, 0, 5.0], [0, 0, -2.0, 10.0], [0, 0, 0, 1]])
SHAPE = (8, 30, 40)


def two_balls(overlap: bool = False) -> LabelMap:
    """Two balls; with ``overlap`` they share voxels and sit on two layers."""
    k, r, c = np.mgrid[: SHAPE[0], : SHAPE[1], : SHAPE[2]]
    a = ((c - 12) / 8.0) ** 2 + ((r - 15) / 8.0) ** 2 + ((k - 4) / 3.0) ** 2 <= 1
    b = ((c - (20 if overlap else 29)) / 7.0) ** 2 + ((r - 14) / 6.0) ** 2 + ((k - 3) / 2.5) ** 2 <= 1
    layers = np.zeros((2 if overlap else 1, *SHAPE), np.uint8)
    layers[0][a] = 1
    layers[1 if overlap else 0][b] = 1 if overlap else 2
    segs = [
        Segment("biceps", 1, 0, (0.9, 0.1, 0.1)),
        Segment("triceps long", 1 if overlap else 2, int(overlap), (0.2, 0.4, 0.8)),
    ]
    return LabelMap(layers, AFFINE, segs, "balls")


def test_segmentation_round_trip_keeps_layers_names_colours_and_geometry(tmp_path):
    lm = two_balls(overlap=True)
    assert (lm.mask("biceps") & lm.mask("triceps long")).any()
    write_labels(tmp_path / "m.seg.nrrd", lm)
    _, header = nrrd.read(str(tmp_path / "m.seg.nrrd"))
    assert header["space"] == "left-posterior-superior"
    assert header["kinds"][0] == "list" and header["Segment1_Layer"] == "1" and header["Segment0_Name"] == "biceps"
    assert header["Segment0_Extent"] == "4 20 7 23 1 7"
    back = read_labels(tmp_path / "m.seg.nrrd")
    assert [(s.name, s.value, s.layer) for s in back.segments] == [("biceps", 1, 0), ("triceps long", 1, 1)]
    assert np.allclose(back.segments[1].color, (0.2, 0.4, 0.8))
    np.testing.assert_allclose(back.affine, AFFINE)
    for s in lm.segments:
        assert np.array_equal(back.mask(s.name), lm.mask(s.name))


def test_nifti_affine_places_voxels_in_ras_and_back(tmp_path):
    lm = two_balls()
    out = write_labels(tmp_path / "m.nii.gz", lm)
    img = nib.load(out["path"])
    assert nib.aff2axcodes(img.affine) == ("L", "P", "I")
    assert int(img.header["qform_code"]) == 1 and int(img.header["sform_code"]) == 1
    # voxel (col 12, row 15, slice 4) is at LPS (-14, 12.5, 2), RAS (14, -12.5, 2)
    np.testing.assert_allclose(img.affine @ [12, 15, 4, 1], [14.0, -12.5, 2.0, 1.0])
    assert img.get_fdata()[12, 15, 4] == 1
    names = read_names(out["names"])
    assert names == {1: ("biceps", pytest.approx((0.902, 0.102, 0.102), abs=1e-3)), 2: ("triceps long", names[2][1])}
    back = read_labels(out["path"], names=names)
    assert [s.name for s in back.segments] == ["biceps", "triceps long"]
    np.testing.assert_allclose(back.affine, AFFINE)
    assert np.array_equal(back.mask("triceps long"), lm.mask("triceps long"))


def test_a_flipped_ras_nifti_is_reoriented_losslessly(tmp_path):
    lm = two_balls()
    ijk = lm.layers[0].transpose(2, 1, 0)[::-1, ::-1, ::-1]  # stored right-anterior-superior
    flip = np.diag([-1.0, -1.0, -1.0, 1.0])
    flip[:3, 3] = np.array(ijk.shape) - 1
    nib.save(nib.Nifti1Image(np.ascontiguousarray(ijk), LPS_TO_RAS @ AFFINE @ flip), tmp_path / "ras.nii")
    raw = read_labels(tmp_path / "ras.nii")
    assert nib.aff2axcodes(LPS_TO_RAS @ raw.affine) == ("R", "A", "S")
    fitted, resampled = fit_to_grid(raw, AFFINE, SHAPE)
    assert resampled == []
    assert np.array_equal(fitted.layers[0], lm.layers[0])


def test_geometry_differences_name_size_spacing_orientation_and_origin():
    lm = two_balls()
    assert geometry_differences(lm, AFFINE, SHAPE) == []
    nudged = AFFINE.copy()
    nudged[:3, 3] += [0.2, -0.2, 0.9]  # under half a voxel on every axis
    assert geometry_differences(lm, nudged, SHAPE) == []
    shifted = AFFINE.copy()
    shifted[0, 3] += 1.0
    (diff,) = geometry_differences(lm, shifted, SHAPE)
    assert diff.startswith("origin") and "-2.00 x 0.00 x 0.00 voxels" in diff
    (diff,) = geometry_differences(lm, AFFINE, (8, 30, 41))
    assert diff == "size 40 x 30 x 8 voxels, the study's 41 x 30 x 8"
    finer = AFFINE.copy()
    finer[:3, :3] *= 0.9
    assert any(
        d.startswith("spacing 0.5 x 0.5 x 2 mm, the study's 0.45") for d in geometry_differences(lm, finer, SHAPE)
    )
    turn = np.radians(3.0)
    rot = np.array([[np.cos(turn), -np.sin(turn), 0], [np.sin(turn), np.cos(turn), 0], [0, 0, 1]])
    turned = AFFINE.copy()
    turned[:3, :3] = rot @ AFFINE[:3, :3]
    (diff,) = geometry_differences(lm, turned, SHAPE)
    assert diff.startswith("orientation") and "3.00 x 3.00 x 0.00 degrees" in diff


def test_fit_refuses_a_mismatch_and_resamples_only_when_asked():
    lm = two_balls()
    shifted = AFFINE.copy()
    shifted[1, 3] -= 1.0  # the study starts two rows further up: the labels sit two rows lower
    with pytest.raises(MuscleBenchError, match="balls: .*origin .*--resample"):
        fit_to_grid(lm, shifted, SHAPE)
    moved, diffs = fit_to_grid(lm, shifted, SHAPE, resample=True)
    assert diffs and diffs[0].startswith("origin")
    assert np.array_equal(moved.layers[0, :, 2:], lm.layers[0, :, :-2])
    assert not moved.layers[0, :, :2].any()


def test_plain_nrrd_with_names_lists_unknown_and_empty_labels(tmp_path):
    lm = two_balls()
    data = lm.layers[0].copy()
    data[0, 0, 0] = 7
    header = {
        "space": "right-anterior-superior",
        "space directions": (LPS_TO_RAS @ AFFINE)[:3, :3].T,
        "space origin": (LPS_TO_RAS @ AFFINE)[:3, 3],
        "kinds": ["domain"] * 3,
    }
    nrrd.write(str(tmp_path / "l.nrrd"), np.ascontiguousarray(data.transpose(2, 1, 0)), header, index_order="F")
    (tmp_path / "names.csv").write_text(
        "value,name,r,g,b\n1,biceps,255,0,0\n2,triceps long,0,0,255\n3,deltoid,0,255,0\n"
    )
    back = read_labels(tmp_path / "l.nrrd", names=read_names(tmp_path / "names.csv"))
    np.testing.assert_allclose(back.affine, AFFINE)
    assert back.unknown == [(0, 7)]
    assert back.empty_segments() == ["deltoid"]
    assert back.segment("triceps long").color == (0.0, 0.0, 1.0)


def test_png_masks_per_slice_and_per_muscle(tmp_path):
    lm = two_balls()
    (tmp_path / "flat").mkdir()
    for k in range(SHAPE[0]):  # natural order: 2.png before 10.png
        Image.fromarray(lm.layers[0, k]).save(tmp_path / "flat" / f"{k * 5}.png")
    flat = read_png_masks(tmp_path / "flat", affine=AFFINE, shape=SHAPE)
    assert [s.name for s in flat.segments] == ["label_1", "label_2"]
    assert np.array_equal(flat.layers[0], lm.layers[0])
    for s in lm.segments:
        folder = tmp_path / "muscles" / s.name
        folder.mkdir(parents=True)
        for k in range(SHAPE[0]):
            Image.fromarray((lm.mask(s.name)[k] * 255).astype(np.uint8)).save(folder / f"slice_{k}.png")
    per = read_labels(tmp_path / "muscles", grid=(AFFINE, SHAPE))
    assert [s.name for s in per.segments] == ["biceps", "triceps long"]
    assert np.array_equal(per.mask("triceps long"), lm.mask("triceps long"))
    with pytest.raises(FormatError, match="size: expected 9 masks"):
        read_png_masks(tmp_path / "flat", affine=AFFINE, shape=(9, 30, 40))


def test_bad_label_files_name_the_problem(tmp_path):
    (tmp_path / "broken.seg.nrrd").write_bytes(b"NRRD0004\ntype: what\n")
    with pytest.raises(FormatError, match="broken.seg.nrrd"):
        read_labels(tmp_path / "broken.seg.nrrd")
    nib.save(nib.Nifti1Image(np.full((4, 4, 4), 0.5, np.float32), np.eye(4)), tmp_path / "intensity.nii.gz")
    with pytest.raises(MuscleBenchError, match="fractions"):
        read_labels(tmp_path / "intensity.nii.gz")
    nib.save(nib.Nifti1Image(np.full((4, 4, 4), np.nan, np.float32), np.eye(4)), tmp_path / "nan.nii")
    with pytest.raises(MuscleBenchError, match="NaN"):
        read_labels(tmp_path / "nan.nii")
    with pytest.raises(MuscleBenchError, match="expected a label map"):
        read_labels(tmp_path / "labels.txt")
    (tmp_path / "bad.csv").write_text("1,biceps\nx,triceps\n")
    with pytest.raises(FormatError, match="bad.csv:2: expected a label value"):
        read_names(tmp_path / "bad.csv")


def test_a_cropped_slicer_segmentation_is_placed_by_its_origin(tmp_path):
    lm = two_balls()
    crop = lm.layers[:, 1:8, 5:26, 3:37]  # Slicer writes a segmentation cropped to its extent
    origin = lm.affine @ [3, 5, 1, 1]
    affine = lm.affine.copy()
    affine[:3, 3] = origin[:3]
    write_labels(tmp_path / "crop.seg.nrrd", LabelMap(crop, affine, lm.segments, "crop"))
    back = read_labels(tmp_path / "crop.seg.nrrd")
    assert back.shape == (7, 21, 34) and back.cropped
    fitted, resampled = fit_to_grid(back, AFFINE, SHAPE)
    assert resampled == [] and np.array_equal(fitted.layers, lm.layers)
    with pytest.raises(MuscleBenchError, match="labelled voxels lie outside the study's grid"):
        fit_to_grid(back, AFFINE, (8, 30, 20))
    plain = LabelMap(crop, affine, lm.segments, "plain crop")  # a plain label map must match the grid
    with pytest.raises(MuscleBenchError, match="size 34 x 21 x 7 voxels.*origin"):
        fit_to_grid(plain, AFFINE, SHAPE)
