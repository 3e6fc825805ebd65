"""``musclebench reconstruct``: JSON output, files, exit 2 on bad input."""

import json

import pytest

from app.cli import main


@pytest.fixture
def study_copy(small_phantom_copy):
    return small_phantom_copy.root


def test_reconstruct_from_truth_prints_stages_and_writes_meshes(study_copy, capsys):
    from pipeline.io.study import Study
    from pipeline.phantom.truth import load_truth

    name = load_truth(Study.load(study_copy)).muscles[0].name
    assert main(["reconstruct", str(study_copy), name, "--from-truth", "--smooth", "sinc", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["muscle"] == name
    assert [s["name"] for s in out["stages"]] == ["volume", "surface", "smoothing", "high", "low"]
    for stage in out["stages"][1:]:
        assert stage["vertices"] > 0 and stage["triangles"] > 0 and stage["volume_mm3"] > 0
    assert set(out["meshes"]) == {"raw", "smoothed", "high", "low"}
    for path in out["meshes"].values():
        assert (study_copy / "meshes" / path.split("/")[-1]).is_file()
    assert out["stages"][-1]["triangles"] < out["stages"][2]["triangles"]


def test_reconstruct_without_outlines_exits_2_and_writes_nothing(study_copy, capsys):
    assert main(["reconstruct", str(study_copy), "biceps", "--json"]) == 2
    err = capsys.readouterr().err
    assert "biceps" in err and "no outlines" in err
    assert not any((study_copy / "meshes").glob("*")) if (study_copy / "meshes").exists() else True


def test_unknown_truth_muscle_and_thesis_conflicts_exit_2(study_copy, capsys):
    assert main(["reconstruct", str(study_copy), "pronator quadratus", "--from-truth"]) == 2
    assert "no muscle 'pronator quadratus'" in capsys.readouterr().err
    assert main(["reconstruct", str(study_copy), "biceps", "--thesis", "--smooth", "sinc"]) == 2
    assert "--thesis" in capsys.readouterr().err
