"""``outline``, ``propagate``, ``interpolate`` and ``evaluate`` through ``app.cli.main``."""

import json

import cv2
import numpy as np

from app.cli import main
from pipeline.io.study import Study


def _ellipse_study(tmp_path):
    yy, xx = np.mgrid[:60, :80]
    images = []
    for k, (a, b) in enumerate([(15, 10), (16, 11), (17, 11)]):
        img = np.empty((60, 80, 3), np.uint8)
        img[:] = (168, 146, 95)
        img[((xx - 40) / a) ** 2 + ((yy - 30) / b) ** 2 < 1] = (62, 37, 27)
        images.append(img)
    return Study.create(tmp_path / "s", "s", images, pixel_mm=0.5, slice_spacing_mm=4.0)


def test_outline_propagate_interpolate_json_and_mask(tmp_path, capsys):
    study = _ellipse_study(tmp_path)
    mask = tmp_path / "m.png"
    assert (
        main(["outline", str(study.root), "biceps", "--slice", "0", "--seed", "40,30", "--mask", str(mask), "--json"])
        == 0
    )
    out = json.loads(capsys.readouterr().out)
    (s,) = out["slices"]
    assert s["status"] == "edited" and abs(s["area_mm2"] - np.pi * 15 * 10 * 0.25) < 8
    png = cv2.imread(str(mask), cv2.IMREAD_UNCHANGED)
    assert (
        png.shape == (60, 80) and png.dtype == np.uint8 and (png == 255).sum() == (study.image(0)[..., 0] == 62).sum()
    )
    assert main(["propagate", str(study.root), "biceps", "--from", "0", "--to", "2", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert [r["slice"] for r in out["slices"]] == [1, 2] and all(r["status"] == "propagated" for r in out["slices"])
    assert main(["interpolate", str(study.root), "biceps", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["slices"] == []


def test_bad_input_exits_2(tmp_path, capsys):
    study = _ellipse_study(tmp_path)
    assert main(["outline", str(study.root), "biceps", "--slice", "0", "--seed", "500,3", "--json"]) == 2
    assert "outside" in capsys.readouterr().err
    assert main(["propagate", str(study.root), "biceps", "--from", "0", "--to", "2"]) == 2
    assert main(["evaluate", str(study.root), "--json"]) == 2


def test_outline_bench_says_why_the_drag_benchmark_did_not_run(monkeypatch):
    from app.bench import outline

    for name in ("DISPLAY", "WAYLAND_DISPLAY", "QT_QPA_PLATFORM"):
        monkeypatch.delenv(name, raising=False)
    assert not outline.has_display()
    note = outline.drag_figures(quick=True)
    assert set(note) == {"drag_note"} and "xvfb-run" in note["drag_note"]
    monkeypatch.setenv("DISPLAY", ":99")
    assert outline.has_display()
