"""``musclebench phantom``: the JSON it prints and exit 2 on bad arguments."""

import json

import numpy as np
import pytest

from app.cli import main
from pipeline.io.study import Study
from pipeline.phantom.truth import load_truth


@pytest.mark.slow
def test_phantom_json_describes_the_study(tmp_path, capsys):
    out_dir = tmp_path / "ph"
    assert main(["phantom", str(out_dir), "--seed", "2", "--slices", "6", "--size", "128", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"study", "slices", "muscles"}
    assert out["slices"] == 6 and out["study"] == str(out_dir.resolve())
    study = Study.load(out_dir)
    assert study.name == "Synthetic phantom (seed 2)" and study.shape == (128, 128)
    truth = load_truth(study)
    assert len(out["muscles"]) >= 5
    for m in out["muscles"]:
        assert set(m) == {"name", "first_slice", "last_slice", "seed", "touches"}
        label = truth.muscle(m["name"]).label
        seed = m["seed"]
        assert m["first_slice"] <= seed["slice"] <= m["last_slice"]
        assert truth.labels[seed["slice"], seed["y"], seed["x"]] == label
        for other in m["touches"]:
            assert m["name"] in next(o for o in out["muscles"] if o["name"] == other)["touches"]
    assert np.any(truth.labels)


@pytest.mark.parametrize(
    "argv, word",
    [
        (["--slices", "0"], "slices"),
        (["--size", "10"], "size"),
        (["--seed", "-3"], "seed"),
    ],
)
def test_bad_arguments_exit_2_with_the_value(tmp_path, capsys, argv, word):
    assert main(["phantom", str(tmp_path / "ph"), *argv, "--json"]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    assert word in captured.err and argv[1] in captured.err


def test_non_integer_argument_exits_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["phantom", str(tmp_path / "ph"), "--slices", "many"])
    assert exc.value.code == 2
    assert "many" in capsys.readouterr().err
