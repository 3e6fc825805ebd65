"""``musclebench model``: JSON shape, exit 2 on bad input, the .pvd series."""

import json

import pytest
import pyvista as pv

from app.cli import main
from pipeline.model.synthetic_library import write_synthetic_library


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    folder = tmp_path_factory.mktemp("lib")
    write_synthetic_library(folder, 3, seed=1)
    return folder


def test_json_shape(library, capsys):
    assert (
        main(
            [
                "model",
                str(library),
                "--trajectory",
                "stretch:0.8:1.2:loop",
                "--frames",
                "3",
                "--lat",
                "12",
                "--long",
                "10",
                "--json",
            ]
        )
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"muscles", "ms_per_frame", "warnings"}
    assert [m["name"] for m in out["muscles"]] == [f"synthetic spindle 0{k}" for k in (1, 2, 3)]
    for m in out["muscles"]:
        assert [f["t"] for f in m["frames"]] == [0.0, 0.5, 1.0]
        assert m["frames"][1]["length_mm"] == pytest.approx(1.2 * m["rest_length_mm"], rel=1e-3)
        assert m["frames"][0]["length_mm"] == pytest.approx(0.8 * m["rest_length_mm"], rel=1e-3)
        assert m["frames"][1]["chord_mm"] < m["frames"][1]["length_mm"]
        assert set(m["frames"][0]) == {"t", "length_mm", "chord_mm", "volume_mm3", "muscle_volume_mm3", "warnings"}
        assert m["frames"][1]["volume_mm3"] == pytest.approx(m["frames"][0]["volume_mm3"], rel=1e-6)


def test_bad_library_exits_2(tmp_path, capsys):
    bad = tmp_path / "broken.points"
    bad.write_text("numplanes 2\ntendon x\n")
    assert main(["model", str(bad), "--trajectory", "stretch:1:1.1", "--frames", "2", "--json"]) == 2
    assert "broken.points:2" in capsys.readouterr().err
    assert main(["model", str(tmp_path / "missing"), "--trajectory", "stretch:1:1.1", "--frames", "2"]) == 2


def test_out_writes_pvd_series(library, tmp_path, capsys):
    out = tmp_path / "series"
    args = [
        "model",
        str(library),
        "--trajectory",
        "flex:0,0,-200:1,0,0:30",
        "--frames",
        "4",
        "--lat",
        "10",
        "--long",
        "8",
        "--out",
        str(out),
        "--json",
    ]
    assert main(args) == 0
    reader = pv.get_reader(str(out / "model.pvd"))
    assert len(reader.time_values) == 4
    assert len(list(out.glob("*.vtp"))) == 12
    block = reader.read()
    assert block.n_blocks == 3
    assert block[0].n_points == 10 * 8 + 2 and "RGB" in block[0].point_data
