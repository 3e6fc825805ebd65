"""A study's muscles on a two-worker local Dask cluster: results, files and failures per muscle."""

import numpy as np
import pytest
import pyvista as pv

from pipeline.batch.run import batch_muscles, check_steps, run_batch, run_serial
from pipeline.errors import MuscleBenchError
from pipeline.io.meshes import read_vtp
from pipeline.io.points import read_points
from pipeline.io.study import Study
from pipeline.outline.labels import study_from_labels
from pipeline.surface.reconstruct import evaluate_mesh
from pipeline.surface.voxelize import voxelize_meshes

SHAPES = {
    "biceps": pv.ParametricEllipsoid(15, 12, 36).translate((120, 60, 180)),
    "brachialis": pv.ParametricEllipsoid(12, 12, 30).translate((156, 66, 174)),
    "deltoid": pv.ParametricEllipsoid(18, 9, 21).translate((132, 96, 210)),
}


@pytest.fixture(scope="module")
def label_study(tmp_path_factory):
    meshes = {n: m.triangulate().clean() for n, m in SHAPES.items()}
    lm = voxelize_meshes(meshes, pixel_mm=1.0, slice_mm=2.0)
    study, _ = study_from_labels(lm, tmp_path_factory.mktemp("batch") / "study")
    (study.outlines_dir / "broken.json").write_text("{not json")
    return study, meshes


def test_steps_and_muscles_are_checked(label_study):
    study, _ = label_study
    assert check_steps(["evaluate", "reconstruct"]) == ("reconstruct", "evaluate")
    with pytest.raises(MuscleBenchError, match="steps must be among reconstruct, slice, evaluate, got mesh"):
        check_steps(["mesh"])
    with pytest.raises(MuscleBenchError, match="asked twice"):
        batch_muscles(study, ["biceps", "Biceps"])


@pytest.mark.slow
def test_two_workers_run_every_muscle_and_name_each_failure(label_study):
    study, meshes = label_study
    seen = []
    result = run_batch(
        study.root,
        ["biceps", "brachialis", "deltoid", "broken", "absent"],
        steps=("reconstruct", "slice", "evaluate"),
        workers=2,
        progress=lambda done, total, r, running: seen.append((done, total, r and r["muscle"])),
    )
    assert result.workers == 2 and result.scheduler.startswith("tcp://")
    by = {r["muscle"]: r for r in result.results}
    assert [r["muscle"] for r in result.results] == ["biceps", "brachialis", "deltoid", "broken", "absent"]
    assert sorted(m for d, t, m in seen if m) == sorted(by)
    assert {(d, t) for d, t, m in seen if m} == {(i, 5) for i in range(1, 6)}
    assert by["broken"]["ok"] is False and by["broken"]["kind"] == "bad input"
    assert "broken.json" in by["broken"]["error"] and "expected JSON" in by["broken"]["error"]
    assert by["absent"]["error"] == "absent: no outlines to reconstruct from"
    assert [f["muscle"] for f in result.to_dict()["failed"]] == ["broken", "absent"]
    for name, mesh in meshes.items():
        r = by[name]
        assert r["ok"], r.get("error")
        low, _ = read_vtp(study.meshes_dir / f"{name}_low.vtp")
        assert abs(low.volume) == pytest.approx(r["steps"]["reconstruct"]["volume_mm3"], rel=1e-6)
        fit = evaluate_mesh(low, mesh)
        # the low mesh lies on the voxelised shape within a fifth of a pixel; the
        # rounded tips between 2 mm slices cost a few percent of these small volumes
        assert fit["mean_distance_mm"] < 0.2 and abs(fit["volume_error_pct"]) < 4.0, (name, fit)
        assert abs(r["steps"]["evaluate"]["volume_error_pct"]) < 4.0
        points = read_points(study.points_dir / f"{name}.points")
        assert len(points.planes) == 12 == r["steps"]["slice"]["planes"]
    assert not list(study.meshes_dir.glob(".*")), "no temporary files left"
    serial = run_serial(study.root, ["deltoid"], steps=("reconstruct",))
    assert serial.results[0]["steps"]["reconstruct"]["volume_mm3"] == pytest.approx(
        by["deltoid"]["steps"]["reconstruct"]["volume_mm3"], rel=1e-9
    )
    assert np.isfinite(result.seconds)
    Study.load(study.root)
