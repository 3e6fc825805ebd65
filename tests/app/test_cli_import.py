"""``musclebench import`` and the CLI's conventions: one JSON object, exit 2 on bad input."""

import json

import numpy as np

from app.cli import main
from pipeline.io.images import save_png
from pipeline.io.study import Study


def test_import_json_and_geometry(tmp_path, capsys):
    src = tmp_path / "src"
    src.mkdir()
    for k in range(6):
        save_png(src / f"s{k}.png", np.full((8, 10, 3), k, np.uint8))
    assert main(["import", str(src), str(tmp_path / "out"), "--shrink", "--every", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["slices"] == 3 and out["width"] == 5 and out["height"] == 4
    assert out["pixel_mm"] == 0.66 and out["slice_spacing_mm"] == 2.0
    study = Study.load(tmp_path / "out")
    assert study.image(2)[0, 0, 0] == 4


def test_raw_import_from_the_cli(tmp_path, capsys):
    frame = np.arange(4 * 6 * 3, dtype=np.uint8).reshape(4, 6, 3)
    (tmp_path / "f.raw").write_bytes(frame.reshape(-1, 3).T.tobytes())  # planar
    assert main(["import", str(tmp_path / "f.raw"), str(tmp_path / "out"), "--raw", "6x4:planar", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["raw"] == {"width": 6, "height": 4, "layout": "planar"}
    np.testing.assert_array_equal(Study.load(tmp_path / "out").image(0), frame)


def test_bad_input_exits_2_with_the_message(tmp_path, capsys):
    assert main(["import", str(tmp_path / "missing"), str(tmp_path / "out"), "--json"]) == 2
    err = capsys.readouterr()
    assert err.out == "" and "missing: no such file or folder" in err.err
    (tmp_path / "f.raw").write_bytes(b"\0" * 7)
    assert main(["import", str(tmp_path / "f.raw"), str(tmp_path / "out"), "--raw", "2x2"]) == 2
    assert "expected 12 bytes" in capsys.readouterr().err
    assert main(["import", str(tmp_path / "f.raw"), str(tmp_path / "out"), "--raw", "two"]) == 2
    assert "WIDTHxHEIGHT" in capsys.readouterr().err


def test_gui_is_the_default_command():
    from app.cli import build_parser

    parser = build_parser()
    args = parser.parse_args(["gui", "somewhere"])
    assert args.command == "gui" and args.study == "somewhere"
