"""The whole reconstruction chain: analytic shapes, files, cancel, the phantom's targets."""

import json

import numpy as np
import pytest
import pyvista as pv

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.io.meshes import read_label_nrrd, read_vtp
from pipeline.surface.mesh import SurfaceDistance, mesh_topology, mesh_volume
from pipeline.surface.reconstruct import (
    ReconstructParams,
    evaluate_mesh,
    reconstruct,
    write_reconstruction,
)

PX, SPACING, Z0 = 0.66, 4.0, 60.0
AFFINE = np.array([[PX, 0, 0, 0], [0, PX, 0, 0], [0, 0, -SPACING, Z0], [0, 0, 0, 1]])


def spindle_function(x, y, z):
    """Negative inside a spindle along z: radius 10 sin(pi t) mm, t from z = -50 to 50."""
    t = np.clip((z + 50.0) / 100.0, 0, 1)
    radius = 10.0 * np.sin(np.pi * t) + 1e-9
    return np.sqrt((x - 30.0) ** 2 + (y - 28.0) ** 2) / radius - 1.0


@pytest.fixture(scope="module")
def spindle():
    k = np.arange(30)
    rows, cols = np.mgrid[0:90, 0:90]
    z = Z0 - k * SPACING
    mask = np.stack([spindle_function(cols * PX, rows * PX, zk) < 0 for zk in z])
    res = 0.3
    xs, zs = np.arange(15.0, 45.0, res), np.arange(-52.0, 52.0, res)
    grid = pv.ImageData(dimensions=(len(xs), len(xs), len(zs)), spacing=(res,) * 3, origin=(xs[0], xs[0] - 2.0, zs[0]))
    gx, gy, gz = np.meshgrid(xs, xs - 2.0, zs, indexing="xy")
    values = spindle_function(gx.transpose(2, 0, 1), gy.transpose(2, 0, 1), gz.transpose(2, 0, 1))
    grid.point_data["f"] = np.clip(values, -5, 5).ravel()
    truth = grid.contour([0.0], scalars="f").triangulate().clean()
    return mask, truth


class FakeStudy:
    def __init__(self, root):
        self.root = root
        self.meshes_dir = root / "meshes"
        self.meshes_dir.mkdir()


@pytest.mark.slow
def test_default_chain_on_a_spindle_meets_the_targets(spindle):
    mask, truth = spindle
    stages = []
    rec = reconstruct(mask, AFFINE, progress=lambda stage, f: stages.append((stage, f)))
    assert [s.name for s in rec.stages] == ["volume", "surface", "smoothing", "high", "low"]
    fractions = [f for _, f in stages]
    assert fractions == sorted(fractions) and fractions[-1] == 1.0
    low = rec.meshes["low"]
    topo = mesh_topology(low, thorough=True)
    assert topo["closed"] and topo["manifold"] and topo["genus"] == 0
    true_volume = np.pi * 100.0 * 100.0 / 2.0  # integral of pi (10 sin(pi t))^2 over 100 mm
    raw = evaluate_mesh(rec.meshes["raw"], truth, true_volume_mm3=true_volume)
    ev = evaluate_mesh(low, truth, true_volume_mm3=true_volume)
    assert ev["mean_distance_mm"] < 0.4
    assert abs(ev["volume_error_pct"]) < 2.0
    smoothed = evaluate_mesh(rec.meshes["smoothed"], truth, true_volume_mm3=true_volume)
    assert smoothed["mean_distance_mm"] < raw["mean_distance_mm"]
    assert rec.stages[-1].triangles < 0.3 * rec.stages[2].triangles
    # the low set's contract: every one of its vertices and 99% of the
    # smoothed mesh's within the 0.25 mm tolerance, the rest a little beyond
    report = rec.stages[-1].report
    assert report["distance_mm"] <= 0.25
    assert SurfaceDistance(rec.meshes["smoothed"])(np.asarray(low.points)).max() <= 0.25 + 1e-6
    assert report["hausdorff_mm"] <= 0.25 + 0.1


@pytest.mark.slow
def test_evaluate_mesh_measures_a_known_offset():
    a = pv.Sphere(radius=10.0, theta_resolution=120, phi_resolution=120).triangulate()
    b = pv.Sphere(radius=10.5, theta_resolution=120, phi_resolution=120).triangulate()
    same = evaluate_mesh(a, a)
    assert same["mean_distance_mm"] < 1e-6 and same["volume_error_pct"] == pytest.approx(0.0, abs=1e-9)
    ev = evaluate_mesh(b, a)
    assert ev["mean_distance_mm"] == pytest.approx(0.5, abs=0.01)
    assert ev["hausdorff_mm"] == pytest.approx(0.5, abs=0.02)
    assert ev["volume_error_pct"] == pytest.approx(100 * (1.05**3 - 1), rel=0.01)


def test_write_reconstruction_stores_meshes_with_parameters_and_the_segmentation(spindle, tmp_path):
    mask, _ = spindle
    rec = reconstruct(mask, AFFINE, ReconstructParams.from_options(smooth="sinc"))
    study = FakeStudy(tmp_path)
    paths = write_reconstruction(study, "teres minor", rec, export=("stl", "obj", "ply"))
    assert sorted(p.name for p in study.meshes_dir.iterdir()) == sorted(
        [f"teres minor_{n}.vtp" for n in ("raw", "smoothed", "high", "low")]
        + ["teres minor.seg.nrrd", "teres minor.nrrd"]
        + [f"teres minor_low.{f}" for f in ("stl", "obj", "ply")]
    )
    mesh, meta = read_vtp(paths["low"])
    assert mesh.n_cells == rec.meshes["low"].n_cells
    assert [s["name"] for s in meta["stages"]] == ["volume", "surface", "smoothing", "low"]
    assert meta["stages"][2]["params"]["method"] == "sinc"
    assert meta["stages"][3]["params"]["tolerance_mm"] == 0.25
    assert meta["muscle"] == "teres minor"
    labels, affine, header = read_label_nrrd(paths["segmentation"])
    np.testing.assert_array_equal(labels.astype(bool), rec.volume.mask)
    np.testing.assert_allclose(affine, rec.volume.affine)
    assert header["Segment0_Name"] == "teres minor"
    assert header["Segment0_LabelValue"] == "1"
    assert [float(v) for v in header["Segment0_Color"].split()] == [0.8, 0.05, 0.04]
    extent = [int(v) for v in header["Segment0_Extent"].split()]
    k, r, c = np.nonzero(rec.volume.mask)
    assert extent == [c.min(), c.max(), r.min(), r.max(), k.min(), k.max()]
    assert header["space"] == "left-posterior-superior"
    plain, affine2, _ = read_label_nrrd(paths["labels"])
    np.testing.assert_array_equal(plain, labels)
    stl = pv.read(paths["stl"])
    assert mesh_volume(stl.triangulate()) == pytest.approx(mesh_volume(rec.meshes["low"]), rel=1e-5)


def test_cancel_leaves_no_files(spindle, tmp_path):
    mask, _ = spindle
    with pytest.raises(CancelledError):
        reconstruct(mask, AFFINE, cancelled=lambda: True)
    calls = []
    with pytest.raises(CancelledError):
        reconstruct(mask, AFFINE, cancelled=lambda: calls.append(1) or len(calls) > 4)
    rec = reconstruct(mask, AFFINE, ReconstructParams.from_options(smooth="none"))
    study = FakeStudy(tmp_path)
    writes = []
    with pytest.raises(CancelledError):
        write_reconstruction(study, "m", rec, cancelled=lambda: writes.append(1) or len(writes) > 5)
    assert list(study.meshes_dir.iterdir()) == []


def test_bad_input_is_rejected_before_anything_is_built(tmp_path):
    with pytest.raises(MuscleBenchError, match="no outlines"):
        reconstruct(np.zeros((5, 10, 10), bool), AFFINE)
    one = np.zeros((5, 10, 10), bool)
    one[2, 3:6, 3:6] = True
    with pytest.raises(MuscleBenchError, match="only slice 2"):
        reconstruct(one, AFFINE)
    with pytest.raises(MuscleBenchError, match="cannot name a file"):
        write_reconstruction(FakeStudy(tmp_path), "a/b", None)


def test_thesis_preset_is_the_thesis():
    p = ReconstructParams.thesis()
    assert p.surface.method == "mc"
    assert p.smoothing.method == "thesis" and p.smoothing.patch_points is None
    assert p.smoothing.radii == (3.0, 3.5, 4.0)
    assert (p.high.method, p.high.tolerance_mm, p.high.passes) == ("schroeder", 0.1, 3)
    assert (p.low.method, p.low.tolerance_mm, p.low.passes) == ("schroeder", 0.25, 3)
    json.dumps(p.to_dict())


def test_phantom_muscles_from_truth_meet_the_targets(phantom_study):
    """Every muscle: closed, manifold, volume within 2% of the analytic one,
    reduced to under 15%; the mean distance to the exact surface on three
    (the largest, one with vessel tunnels through it, the thinnest), since
    the exact surface takes a few seconds to build."""
    from pipeline.phantom.truth import load_truth

    truth = load_truth(phantom_study)
    measured = {"biceps", "brachialis", "deltoid"} & {m.name for m in truth.muscles}
    assert measured
    for m in truth.muscles:
        rec = reconstruct(truth.labels == m.label, phantom_study.affine)
        low = rec.meshes["low"]
        topo = mesh_topology(low, thorough=True)
        assert topo["closed"] and topo["manifold"], m.name
        assert topo["euler"] == mesh_topology(rec.meshes["smoothed"])["euler"], m.name
        volume_error = 100.0 * (mesh_volume(low) - m.volume_mm3) / m.volume_mm3
        assert abs(volume_error) < 2.0, (m.name, volume_error)
        assert rec.stages[-1].report["size_pct"] < 15.0, m.name
        if m.name in measured:
            ev = evaluate_mesh(low, m.surface(resolution_mm=0.8), true_volume_mm3=m.volume_mm3, samples=10_000)
            assert ev["mean_distance_mm"] < 0.25, (m.name, ev)
