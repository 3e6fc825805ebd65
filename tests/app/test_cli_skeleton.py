"""``musclebench model/render --osim``: the JSON per frame, the frames drawn, exit 2 on bad input."""

import json
import re

import numpy as np
import pytest
from PIL import Image

from app.bench.skeleton import find_arm26
from app.cli import main
from pipeline.io.points import write_library
from pipeline.model.synthetic_library import make_synthetic_library

pytestmark = pytest.mark.slow  # OpenSim and the model load in a second or two

ARM26 = find_arm26()
needs_arm26 = pytest.mark.skipif(ARM26 is None, reason="arm26.osim is not in shared/data beside this checkout")
MAP = "synthetic spindle 01=TRIlong,synthetic spindle 02=BRA"


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lib")
    write_library(folder, make_synthetic_library(2, planes=6, points_per_plane=16))
    return folder


@needs_arm26
def test_model_json_gives_each_frames_coordinates_and_measures(library, capsys):
    args = ["model", str(library), "--osim", str(ARM26), "--map", MAP, "--trajectory", "joint:r_elbow_flex:0:130"]
    assert main([*args, "--frames", "3", "--lat", "10", "--long", "10", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [a["muscle"] for a in out["attachments"]] == ["TRIlong", "BRA"]
    assert [f["coordinates"]["r_elbow_flex"] for f in out["frames"]] == [0.0, 65.0, 130.0]
    bra = [f["muscles"]["synthetic spindle 02"] for f in out["frames"]]
    assert set(bra[0]) >= {"opensim_length_mm", "length_mm", "volume_mm3", "wrap_depth_mm"}
    # the brachialis shortens with flexion, as OpenSim says (147.4 mm straight)
    assert bra[0]["opensim_length_mm"] == pytest.approx(147.35, abs=0.01)
    assert bra[2]["opensim_length_mm"] < bra[0]["opensim_length_mm"] - 30
    for f in out["frames"]:
        for m in f["muscles"].values():
            assert m["length_mm"] == pytest.approx(m["opensim_length_mm"], rel=5e-3)
            assert m["wrap_depth_mm"] <= 1.0
    rest = {a["library"]: a["rest_volume_mm3"] for a in out["attachments"]}
    for name, volume in rest.items():
        np.testing.assert_allclose([f["muscles"][name]["volume_mm3"] for f in out["frames"]], volume, rtol=1e-3)


@needs_arm26
@pytest.mark.parametrize(
    "extra, message",
    [
        (["--trajectory", "joint:r_elbow_flex:0:150"], r"\[0, 130\] deg, got 150"),
        (["--trajectory", "joint:r_knee:0:10"], "r_knee"),
        (["--trajectory", "stretch:1:2"], "drives ends"),
        (["--trajectory", "joint:r_elbow_flex:0:90", "--map", "nobody=BRA"], "nobody"),
        (["--trajectory", "joint:r_elbow_flex:0:90", "--map", "synthetic spindle 01=KNEE"], "KNEE"),
    ],
)
def test_bad_skeleton_input_exits_2(library, capsys, extra, message):
    args = ["model", str(library), "--osim", str(ARM26), "--frames", "2"]
    if "--map" not in extra:
        extra = [*extra, "--map", MAP]
    assert main([*args, *extra]) == 2
    assert re.search(message, capsys.readouterr().err)


def test_missing_model_and_map_without_model_exit_2(library, tmp_path, capsys):
    traj = ["--trajectory", "joint:a:0:1", "--frames", "2"]
    assert main(["model", str(library), "--osim", str(tmp_path / "none.osim"), *traj]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["model", str(library), "--map", "a=b", *traj]) == 2
    assert "needs --osim" in capsys.readouterr().err


@needs_arm26
@pytest.mark.gui
def test_render_draws_bones_and_muscles(library, tmp_path, capsys):
    out = tmp_path / "frames"
    args = ["render", str(library), "--osim", str(ARM26), "--map", MAP, "--trajectory", "joint:r_elbow_flex:0:130"]
    assert main([*args, "--frames", "2", "--out", str(out), "--size", "160x200", "--lat", "8", "--long", "8"]) == 0
    first, last = (np.asarray(Image.open(out / f"frame_000{k}.png").convert("RGB"), int) for k in (0, 1))
    assert first.shape == (200, 160, 3)
    bone = (first[..., 0] > 120) & (np.abs(first[..., 0] - first[..., 1]) < 40) & (first[..., 2] > 90)
    red = (first[..., 0] > 120) & (first[..., 1] < 60)
    assert bone.sum() > 200 and red.sum() > 100
    assert np.abs(first - last).sum() > 0
