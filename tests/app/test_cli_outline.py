"""``outline``, ``propagate``, ``interpolate`` and ``evaluate`` through ``app.cli.main``."""

import json

import cv2
import numpy as np
import pytest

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


def _cli_seed_and_propagate(study, seed, tendon_args, capsys):
    k = seed["slice"]
    assert (
        main(
            [
                "outline",
                str(study.root),
                "biceps",
                "--slice",
                str(k),
                "--seed",
                f"{seed['x']},{seed['y']}",
                *tendon_args,
            ]
        )
        == 0
    )
    for stop in (study.n_slices - 1, 0):
        assert main(["propagate", str(study.root), "biceps", "--from", str(k), "--to", str(stop), "--json"]) == 0
    capsys.readouterr()
    return sorted(json.loads((study.root / "outlines" / "biceps.json").read_text())["slices"], key=int)


@pytest.mark.slow
def test_outline_tendon_is_kept_with_the_muscle_and_propagate_takes_it_in(small_phantom_copy, tmp_path, capsys):
    """A scripted seed, tendon sample and propagation reach every slice the GUI's (simulated) user reaches."""
    import shutil

    from pipeline.outline.annotations import load_tendon_colour
    from pipeline.phantom.evaluate import outline_phantom_muscle, tendon_click
    from pipeline.phantom.truth import load_truth

    study = small_phantom_copy
    truth = load_truth(study)
    seed, click = truth.muscle("biceps").seed, tendon_click(truth, "biceps")
    plain = Study.load(shutil.copytree(study.root, tmp_path / "plain"))

    with_tendon = _cli_seed_and_propagate(
        study, seed, ["--tendon", f"{click['slice']}:{click['x']},{click['y']}"], capsys
    )
    tendon, place = load_tendon_colour(Study.load(study.root), "biceps")
    assert place == click and tendon.mean_lab[0] > 50
    gui = outline_phantom_muscle(Study.load(study.root), "biceps", truth=truth)
    in_truth = [str(k) for k in range(study.n_slices) if (truth.labels[k] == truth.muscle("biceps").label).any()]
    assert gui["slices_outlined"] == len(in_truth)
    assert with_tendon == in_truth
    assert len(_cli_seed_and_propagate(plain, seed, [], capsys)) < len(in_truth)


def test_outline_tendon_rejects_a_dark_sample_and_keeps_nothing(small_phantom_copy, capsys):
    from pipeline.outline.annotations import load_tendon_colour
    from pipeline.phantom.truth import load_truth

    seed = load_truth(small_phantom_copy).muscle("biceps").seed
    k, xy = seed["slice"], f"{seed['x']},{seed['y']}"
    code = main(
        ["outline", str(small_phantom_copy.root), "biceps", "--slice", str(k), "--seed", xy, "--tendon", f"{k}:{xy}"]
    )
    assert code == 2 and "not lighter than the muscle" in capsys.readouterr().err
    assert load_tendon_colour(Study.load(small_phantom_copy.root), "biceps") == (None, {})
    assert main(["outline", str(small_phantom_copy.root), "biceps", "--tendon", "3-4"]) == 2
    assert "K:X,Y" in capsys.readouterr().err
