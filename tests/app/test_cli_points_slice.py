"""``musclebench points info`` and ``musclebench slice`` through ``app.cli.main``."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from pipeline.io.points import Plane, PointsMuscle, write_points


def _square_muscle(tmp_path, name="teres minor"):
    planes = []
    for k, side in enumerate((2.0, 4.0)):
        pts = np.array(
            [[0, 0, -5 * k], [side, 0, -5 * k], [side, side, -5 * k], [0, side, -5 * k], [0, 0, -5 * k]], float
        )
        c = np.array([side / 2, side / 2, -5.0 * k])
        planes.append(Plane(points=pts, offset=pts[:4].mean(axis=0), matrix=np.eye(4), centroid=c, tendon=0.5 * k))
    return write_points(tmp_path / f"{name}.points", PointsMuscle(name, planes))


def test_points_info_json(tmp_path, capsys):
    path = _square_muscle(tmp_path)
    assert main(["points", "info", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (f,) = out["files"]
    assert f["name"] == "teres minor" and f["numplanes"] == 2
    assert [p["area_mm2"] for p in f["planes"]] == pytest.approx([4.0, 16.0])
    assert [p["points"] for p in f["planes"]] == [5, 5]
    assert [p["tendon"] for p in f["planes"]] == [0.0, 0.5]
    assert f["planes"][1]["centroid"] == [2.0, 2.0, -5.0]
    assert f["length_mm"] == pytest.approx(np.sqrt(1 + 1 + 25))


def test_points_info_table(tmp_path, capsys):
    path = _square_muscle(tmp_path)
    assert main(["points", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert "teres minor: 2 planes, length 5.20 mm" in out
    assert "16.00" in out


def test_points_info_bad_file_exits_2(tmp_path, capsys):
    good = _square_muscle(tmp_path)
    bad = tmp_path / "bad.points"
    bad.write_text("numplanes 1\noffset 1 2\nmatrix\n")
    assert main(["points", "info", str(good), str(bad), "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert f"{bad}:3: expected a number for 'offset'" in captured.err
    assert "got 'matrix'" in captured.err


def test_slice_command_writes_points(tmp_path, capsys):
    from app.bench.slice import bent_capsule
    from pipeline.io.points import read_points

    mesh, _ = bent_capsule(around=48, along=40, cap_rings=6)
    mesh_path = tmp_path / "capsule.vtp"
    mesh.save(mesh_path)
    out = tmp_path / "bent capsule.points"
    assert main(["slice", str(mesh_path), str(out), "--planes", "8", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["planes"] == 8 and len(result["areas_mm2"]) == 8
    muscle = read_points(out)
    assert muscle.name == "bent capsule" and len(muscle.planes) == 8
    assert result["length_mm"] == pytest.approx(muscle.length_mm, abs=1e-4)
    assert muscle.planes[0].centroid[2] > muscle.planes[-1].centroid[2]  # superior first
    assert np.median(result["areas_mm2"]) == pytest.approx(np.pi * 25, rel=0.02)
    assert result["max_centroid_offset_mm"] < 0.5


def test_slice_command_bad_input_exits_2(tmp_path, capsys):
    import pyvista as pv

    broken = tmp_path / "open.vtp"
    pv.Sphere().remove_cells([0]).save(broken)
    assert main(["slice", str(broken), str(tmp_path / "o.points"), "--planes", "4"]) == 2
    assert "open one with" in capsys.readouterr().err
    assert main(["slice", str(tmp_path / "none.vtp"), str(tmp_path / "o.points"), "--planes", "4"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert not (tmp_path / "o.points").exists()


@pytest.fixture(scope="module")
def biceps_mesh(small_phantom, tmp_path_factory):
    """The small phantom's biceps (tendinous at both ends) as a coarse .vtp."""
    from pipeline.phantom.truth import load_truth

    path = tmp_path_factory.mktemp("biceps") / "biceps.vtp"
    load_truth(small_phantom).muscle("biceps").surface(resolution_mm=1.5).save(path)
    return path


@pytest.mark.slow
def test_slice_command_tendon_from_phantom_truth_and_outlines(
    small_phantom, small_phantom_copy, biceps_mesh, tmp_path, capsys
):
    from pipeline.io.outlines import MuscleOutlines, save_outlines
    from pipeline.io.points import read_points
    from pipeline.outline.raster import outline_from_mask
    from pipeline.phantom.truth import load_truth

    out = tmp_path / "biceps.points"
    args = ["slice", str(biceps_mesh), str(out), "--planes", "9", "--study", str(small_phantom.root), "--json"]
    assert main(args) == 0
    truth_run = json.loads(capsys.readouterr().out)
    assert truth_run["tendon_source"] == "phantom truth"
    tendon = np.array(truth_run["tendon"])
    assert tendon[0] > 0.2 and tendon[-1] > 0.2  # both ends are tendinous
    np.testing.assert_array_equal(tendon[3:6], 0.0)  # the belly is all muscle
    np.testing.assert_allclose([p.tendon for p in read_points(out).planes], tendon, atol=5e-7)

    # the same masks drawn as outlines give the same values
    study = small_phantom_copy
    truth = load_truth(study)
    whole = truth.labels == truth.muscle("biceps").label
    slices = {
        k: outline_from_mask(whole[k], tendon_mask=whole[k] & truth.tendon[k], author="test", time="now")
        for k in range(study.n_slices)
        if whole[k].any()
    }
    save_outlines(study, MuscleOutlines("biceps", slices))
    assert (
        main(
            [
                "slice",
                str(biceps_mesh),
                str(out),
                "--planes",
                "9",
                "--study",
                str(study.root),
                "--muscle",
                "biceps",
                "--json",
            ]
        )
        == 0
    )
    outline_run = json.loads(capsys.readouterr().out)
    assert outline_run["tendon_source"] == "outlines"
    np.testing.assert_allclose(outline_run["tendon"], tendon, atol=1e-12)


@pytest.mark.slow
def test_slice_command_tendon_bad_input_exits_2(small_phantom, biceps_mesh, tmp_path, capsys):
    out = tmp_path / "biceps.points"
    assert main(["slice", str(biceps_mesh), str(out), "--planes", "5", "--muscle", "biceps"]) == 2
    assert "--muscle needs --study" in capsys.readouterr().err
    assert (
        main(
            [
                "slice",
                str(biceps_mesh),
                str(out),
                "--planes",
                "5",
                "--study",
                str(small_phantom.root),
                "--muscle",
                "deltoidus",
            ]
        )
        == 2
    )
    assert "no muscle 'deltoidus' in the phantom" in capsys.readouterr().err
    plain = tmp_path / "plain"
    plain.mkdir()
    assert (
        main(["slice", str(biceps_mesh), str(out), "--planes", "5", "--study", str(plain), "--muscle", "biceps"]) == 2
    )
    assert str(plain) in capsys.readouterr().err
    assert not out.exists()


@pytest.mark.slow
def test_slice_command_axis(tmp_path, capsys):
    from app.bench.slice import bent_capsule

    mesh, _ = bent_capsule(around=48, along=40, cap_rings=6)
    mesh_path = tmp_path / "capsule.vtp"
    mesh.save(mesh_path)
    out = tmp_path / "capsule.points"
    assert main(["slice", str(mesh_path), str(out), "--planes", "6", "--axis", "1,0,-1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["converged"] and np.median(result["areas_mm2"]) == pytest.approx(np.pi * 25, rel=0.02)
    with pytest.raises(SystemExit) as exit_info:
        main(["slice", str(mesh_path), str(out), "--planes", "6", "--axis", "0,0"])
    assert exit_info.value.code == 2
    assert "expected x, y, z or X,Y,Z" in capsys.readouterr().err
