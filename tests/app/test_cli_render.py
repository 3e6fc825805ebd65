"""``musclebench render``: PNG frames that differ and show the muscle colour; bad input exits 2."""

import json

import numpy as np
import pytest
from PIL import Image

from app.cli import main
from pipeline.io.points import write_library
from pipeline.model.synthetic_library import make_synthetic_library

pytestmark = pytest.mark.gui


@pytest.fixture
def library(tmp_path):
    folder = tmp_path / "lib"
    write_library(folder, make_synthetic_library(2, planes=6, points_per_plane=16))
    return folder


def test_render_writes_frames_that_change_and_show_muscle(library, tmp_path, capsys):
    out = tmp_path / "frames"
    code = main(
        [
            "render",
            str(library),
            "--trajectory",
            "stretch:1:0.5",
            "--frames",
            "3",
            "--out",
            str(out),
            "--size",
            "160x120",
            "--lat",
            "10",
            "--long",
            "8",
            "--json",
        ]
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 3 and len(result["files"]) == 3
    assert result["seconds"] > 0 and result["fps"] == pytest.approx(3 / result["seconds"])
    images = [np.asarray(Image.open(f)).astype(int) for f in result["files"]]
    assert images[0].shape == (120, 160, 3)
    assert np.abs(images[0] - images[1]).sum() > 0
    red = (
        (images[1][..., 0] > 90)
        & (images[1][..., 0] > 2 * images[1][..., 1])
        & (images[1][..., 0] > 2 * images[1][..., 2])
    )
    assert red.sum() > 50


def test_render_skips_a_zero_length_frame(library, tmp_path, capsys):
    csv = tmp_path / "k.csv"
    csv.write_text("time,ox,oy,oz,ix,iy,iz\n0,0,0,0,0,0,-50\n1,0,0,0,0,0,0\n2,0,0,0,0,0,-50\n")
    code = main(
        [
            "render",
            str(library),
            "--trajectory",
            str(csv),
            "--frames",
            "3",
            "--out",
            str(tmp_path / "f"),
            "--size",
            "64x48",
            "--lat",
            "6",
            "--long",
            "6",
            "--json",
        ]
    )
    assert code == 0
    result = json.loads(capsys.readouterr().out)
    assert result["frames"] == 2 and result["skipped"] == [1]
    assert any("skipped" in w for w in result["warnings"])


@pytest.mark.parametrize(
    "args,message",
    [
        (["--trajectory", "stretch:1"], "stretch:A:B"),
        (["--trajectory", "stretch:1:0.5", "--size", "big"], "--size"),
        (["--trajectory", "stretch:1:0.5", "--frames", "1"], "--frames"),
    ],
)
def test_render_bad_input_exits_2(library, tmp_path, capsys, args, message):
    argv = ["render", str(library), "--frames", "3", "--out", str(tmp_path / "f"), *args]
    assert main(argv) == 2
    assert message in capsys.readouterr().err


def test_render_missing_library_exits_2(tmp_path, capsys):
    assert (
        main(
            [
                "render",
                str(tmp_path / "none"),
                "--trajectory",
                "stretch:1:0.5",
                "--frames",
                "2",
                "--out",
                str(tmp_path / "f"),
            ]
        )
        == 2
    )
    assert "none" in capsys.readouterr().err
