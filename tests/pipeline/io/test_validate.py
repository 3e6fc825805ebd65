"""The validation gate: each case the fuzzing run found is refused with a
message naming the file, the field or line, and the value."""

from __future__ import annotations

import json
import os
import zipfile
from pathlib import Path

import numpy as np
import pytest

from app.bench.fuzz import _npy_header, _points_text, _tiny_study, png_bytes
from pipeline.errors import FormatError
from pipeline.io.images import load_image, verify_image
from pipeline.io.importing import import_study
from pipeline.io.outlines import load_outlines
from pipeline.io.points import read_points
from pipeline.io.study import Study
from pipeline.io.validate import MAX_POINTS_PER_PLANE, inside, json_depth, load_npz_arrays, read_bytes, show


@pytest.fixture
def study(tmp_path):
    return _tiny_study(tmp_path / "study")


def _write(study, **fields) -> Path:
    obj = json.loads((study.root / "study.json").read_text())
    obj.update(fields)
    path = study.root / "study.json"
    path.write_text(json.dumps(obj))
    return path


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"version": None}, r"field 'version': expected a whole number from 1 to 1, got None"),
        ({"version": [1]}, r"field 'version': .* got \[1\]"),
        ({"version": "abc"}, r"field 'version': .* got 'abc'"),
        ({"version": 2}, r"got 2 \(made by a newer MuscleBench\)"),
        ({"shape": [400]}, r"field 'shape': .* got \[400\]"),
        ({"shape": [100000, 100000]}, r"field 'shape': .* got \[100000, 100000\]"),
        ({"pixel_mm": 1e300}, r"field 'pixel_mm': expected a number from 0.0001 to 1000, got 1e\+300"),
        (
            {"space_origin": [0, 0, 1e308]},
            r"field 'space_origin': expected finite numbers within \+-1e\+06, got 1e\+308",
        ),
        (
            {"images": ["../x.png", "a", "b"]},
            r"field 'images' entry 0: expected a path inside the study folder, got '../x.png'",
        ),
    ],
)
def test_bad_study_fields_are_named(study, fields, message):
    path = _write(study, **fields)
    with pytest.raises(FormatError, match=message) as err:
        Study.load(study.root)
    assert err.value.path == str(path)


def test_non_finite_and_deep_json_refused_before_parsing(study):
    path = study.root / "study.json"
    good = path.read_text()
    path.write_text(good.replace('"version": 1', '"version": 1e400'))
    with pytest.raises(FormatError, match="expected finite numbers, got '1e400'"):
        Study.load(study.root)
    path.write_text(good.replace('"version": 1', '"version": Infinity'))
    with pytest.raises(FormatError, match="got 'Infinity'"):
        Study.load(study.root)
    path.write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(FormatError, match="nested at most 32 deep, got 100000 levels"):
        Study.load(study.root)
    assert json_depth(b'{"a": "[[[[", "b": [[1]]}') == 3  # brackets in strings do not count


def test_outside_paths_refused_alike_whether_they_exist_or_not(study, tmp_path):
    (tmp_path / "exists.png").write_bytes(png_bytes(4, 4))
    messages = []
    for name in (str(tmp_path / "exists.png"), str(tmp_path / "missing.png"), "/etc/passwd", "/proc/self/environ"):
        with pytest.raises(FormatError) as err:
            inside(study.root, name, source="study.json", what="image")
        messages.append(str(err.value).replace(show(name), "PATH"))
    assert len(set(messages)) == 1
    os.symlink(tmp_path / "exists.png", study.root / "images" / "out.png")
    os.symlink(tmp_path / "missing.png", study.root / "images" / "out2.png")
    for link in ("images/out.png", "images/out2.png"):
        with pytest.raises(FormatError, match="expected a path inside the study folder"):
            inside(study.root, link, source="study.json", what="image")
    os.symlink(study.root / "images" / "slice_0000.png", study.root / "images" / "in.png")
    assert inside(study.root, "images/in.png", source="s", what="image").name == "in.png"


def test_linked_outlines_file_and_folder_refused(study, tmp_path):
    (tmp_path / "elsewhere.json").write_text((study.root / "outlines" / "m.json").read_text())
    os.symlink(tmp_path / "elsewhere.json", study.root / "outlines" / "x.json")
    with pytest.raises(FormatError, match="outlines file: expected a path inside the study folder"):
        load_outlines(study, "x")
    os.rename(study.root / "outlines", tmp_path / "moved")
    os.symlink(tmp_path / "moved", study.root / "outlines")
    with pytest.raises(FormatError, match="a link leading outside it"):
        load_outlines(study, "m")


def test_special_files_refused_without_blocking(tmp_path):
    os.mkfifo(tmp_path / "fifo.points")
    os.symlink("/dev/zero", tmp_path / "zero.points")
    with pytest.raises(FormatError, match="expected a regular .points file, got a FIFO"):
        read_points(tmp_path / "fifo.points")
    with pytest.raises(FormatError, match="got a character device"):
        read_points(tmp_path / "zero.points")
    (tmp_path / "big").write_bytes(b"x" * 101)
    with pytest.raises(FormatError, match="at most 100 bytes, got 101 bytes"):
        read_bytes(tmp_path / "big", limit=100)


def test_points_bom_accepted_and_degenerate_planes_refused(tmp_path):
    path = tmp_path / "m.points"
    path.write_bytes(b"\xef\xbb\xbf" + _points_text().encode())
    assert len(read_points(path).planes) == 2
    text = _points_text()
    path.write_text(text.replace("points 4", f"points {MAX_POINTS_PER_PLANE + 1}", 1))
    with pytest.raises(FormatError, match=rf"m.points:12: expected at most {MAX_POINTS_PER_PLANE} points in a plane"):
        read_points(path)
    tiny = text.replace("-5 ", "-1e-4 ").replace("5 ", "1e-4 ")
    path.write_text(tiny)
    with pytest.raises(FormatError, match=r"enclosing an area of at least 1e-06 mm\^2"):
        read_points(path)
    path.write_text(text.replace("5 5 0.0", "5e300 5 0.0"))
    with pytest.raises(FormatError, match=r"m.points:\d+: expected a number within \+-1e\+06"):
        read_points(path)


@pytest.mark.slow
def test_images_bombs_and_truncation(tmp_path):
    bomb = tmp_path / "bomb.png"
    bomb.write_bytes(png_bytes(20000, 20000))
    with pytest.raises(FormatError, match="bomb.png: expected an image of at most"):
        load_image(bomb)
    big = tmp_path / "big.png"
    big.write_bytes(png_bytes(9000, 9000))
    with pytest.raises(FormatError, match="expected an image of 1 to 67108864 pixels, got 9000x9000"):
        load_image(big)
    src = tmp_path / "src"
    src.mkdir()
    good = png_bytes(16, 12, rows=__import__("zlib").compress(bytes(range(17)) * 12))
    (src / "a.png").write_bytes(good)
    (src / "b.png").write_bytes(good[:-20])
    assert verify_image(src / "a.png") == (16, 12)
    with pytest.raises(FormatError, match=r"b\.png: expected a complete image, got an incomplete file"):
        import_study(src, tmp_path / "out")
    (src / "b.png").write_bytes(good[: len(good) // 2])
    with pytest.raises(FormatError, match=r"b\.png: expected a complete image"):
        import_study(src, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []  # nothing staged left


def test_npz_header_checked_before_inflating(tmp_path):
    path = tmp_path / "labels.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("labels.npy", _npy_header((4000, 1000, 1000), "|u1") + b"\0" * 1000)
    with pytest.raises(FormatError, match=r"array 'labels': expected shape \(2, 3, 4\), got \(4000, 1000, 1000\)"):
        load_npz_arrays(path, ("labels",), shape=(2, 3, 4), dtypes={"labels": ("uint8",)})
    path.write_bytes(b"")
    with pytest.raises(FormatError, match="expected a NumPy .npz archive"):
        load_npz_arrays(path, ("labels",), shape=(2, 3, 4), dtypes={"labels": ("uint8",)})
    a = np.arange(24, dtype=np.uint8).reshape(2, 3, 4)
    np.savez_compressed(path, labels=a)
    np.testing.assert_array_equal(
        load_npz_arrays(path, ("labels",), shape=(2, 3, 4), dtypes={"labels": ("uint8",)})["labels"], a
    )


def test_cli_json_has_no_nan(capsys):
    import argparse

    from app.cli import emit

    emit(argparse.Namespace(json=True, command="points"), {"files": [{"area_mm2": float("nan"), "n": 3}]})
    out, err = capsys.readouterr()
    assert json.loads(out) == {"files": [{"area_mm2": None, "n": 3}]}
    assert "files[0].area_mm2 is not a finite number" in err
