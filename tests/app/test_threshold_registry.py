"""A threshold method registered in the pipeline appears in the CLI's choices and in the panel, and works."""

import json
from dataclasses import dataclass

import numpy as np
import pytest

from app.cli import build_parser, main
from pipeline.io.study import Study
from pipeline.outline.thresholds import THRESHOLD_METHODS, Param, ThresholdMethod, register_threshold
from widgets.threshold_panel import ThresholdPanel


@dataclass(frozen=True)
class DarkThreshold:
    """Accept pixels whose mean of R, G and B is at most ``level``."""

    level: float = 60.0
    prefilter: str = "none"

    kind = "dark"
    needs_reference = False

    def accept(self, filtered, reference):
        return filtered.mean(axis=-1) <= self.level


@pytest.fixture
def dark_method():
    register_threshold(
        ThresholdMethod(
            "dark", "Dark pixels", DarkThreshold, (Param("level", "Level", 0, 255),), "mean RGB below a level"
        )
    )
    yield THRESHOLD_METHODS["dark"]
    THRESHOLD_METHODS.unregister("dark")


def _outline_choices(parser):
    sub = next(a for a in parser._actions if a.dest == "command")
    outline = sub.choices["outline"]
    return next(a for a in outline._actions if a.dest == "threshold").choices, outline.format_help()


def test_a_registered_method_is_a_cli_choice_and_outlines(dark_method, tmp_path, capsys):
    choices, help_text = _outline_choices(build_parser())
    assert "dark" in choices and "mean RGB below a level" in help_text
    img = np.full((40, 40, 3), 200, np.uint8)
    img[10:30, 8:28] = (70, 40, 30)  # mean 46.7: dark
    study = Study.create(tmp_path / "s", "s", [img], pixel_mm=1, slice_spacing_mm=1)
    argv = ["outline", str(study.root), "m", "--slice", "0", "--seed", "18,20", "--threshold", "dark"]
    assert main([*argv, "--param", "level=50", "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["slices"][0]["area_mm2"] == pytest.approx(400, rel=0.02)
    assert main([*argv, "--param", "level=40"]) == 2  # the seed pixel is rejected
    assert "rejects" in capsys.readouterr().err
    assert main([*argv, "--param", "depth=3"]) == 2
    assert "has no 'depth'" in capsys.readouterr().err


def test_a_registered_method_gets_a_page_in_the_panel(dark_method, qtbot):
    panel = ThresholdPanel()
    qtbot.addWidget(panel)
    index = panel.kind_box.findData("dark")
    assert index >= 0 and panel.kind_box.itemText(index) == "Dark pixels"
    panel.kind_box.setCurrentIndex(index)
    panel.slider("dark", "level").set_value(90)
    panel.prefilter_box.setCurrentIndex(panel.prefilter_box.findData("median"))
    assert panel.threshold() == DarkThreshold(level=90.0, prefilter="median")
    panel.set_threshold(DarkThreshold(level=33.0))
    assert panel.slider("dark", "level").value() == 33.0 and panel.pages.currentIndex() == index
