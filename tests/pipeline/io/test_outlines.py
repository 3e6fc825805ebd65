"""Outline data model, storage, rasterising and tracing."""

import json

import numpy as np
import pytest

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.outlines import (
    MuscleOutlines,
    OutlineEdit,
    Region,
    SliceOutline,
    apply_edit,
    load_outlines,
    save_outlines,
)
from pipeline.io.study import Study
from pipeline.outline.masks import MaskSource
from pipeline.outline.raster import outline_from_mask, rasterize, regions_from_mask


@pytest.fixture
def study(tmp_path):
    return Study.create(tmp_path / "s", "s", [np.zeros((40, 50, 3), np.uint8)] * 3, pixel_mm=0.5, slice_spacing_mm=2.0)


@pytest.mark.slow
def test_trace_and_rasterize_round_trip_random_masks():
    rng = np.random.default_rng(1)
    for _ in range(10):
        mask = rng.random((30, 40)) > 0.55
        assert np.array_equal(rasterize(outline_from_mask(mask), mask.shape), mask)


def test_square_with_hole_has_known_polygon_and_area():
    mask = np.zeros((12, 12), bool)
    mask[2:10, 2:10] = True
    mask[5:7, 5:7] = False
    (region,) = regions_from_mask(mask)
    assert len(region.holes) == 1
    # Midpoint polygons cut each corner by a 1/8 px triangle: outer 64 - 4/8, hole 4 - 4/8.
    assert region.area_px == pytest.approx((64 - 0.5) - (4 - 0.5))
    assert region.outer[:, 0].min() == pytest.approx(1.5) and region.outer[:, 1].max() == pytest.approx(9.5)


def test_save_load_keeps_polygons_author_and_time(study):
    so = outline_from_mask(np.pad(np.ones((5, 6), bool), 3), author="ada", time="2026-01-01T00:00:00+00:00")
    save_outlines(study, MuscleOutlines("teres minor", {1: so}))
    back = load_outlines(study, "teres minor")
    assert back.slices[1] == so and back.slices[1].author == "ada"
    assert MaskSource.outlines(study, "teres minor").muscle_masks()[1].sum() == 30


def test_broken_file_names_file_and_line(study):
    (study.outlines_dir / "biceps.json").write_text('{\n "format": \n}')
    with pytest.raises(FormatError, match=r"biceps.json:3"):
        load_outlines(study, "biceps")


def test_apply_edit_and_undo():
    a = SliceOutline([Region(np.array([[0, 0], [4, 0], [4, 4]]))])
    edit = OutlineEdit("m", 2, None, a, "rough outline")
    done = apply_edit(MuscleOutlines("m"), edit)
    assert done.slices[2] == a
    assert 2 not in apply_edit(done, edit, undo=True).slices
    with pytest.raises(MuscleBenchError, match="changed"):
        apply_edit(done, edit)


def test_bad_names_and_statuses():
    with pytest.raises(MuscleBenchError):
        MuscleOutlines("../etc")
    with pytest.raises(MuscleBenchError, match="status"):
        SliceOutline([], status="guessed")


_EDITOR = """
import sys
import numpy as np
from pipeline.io.outlines import OutlineEdit
from pipeline.outline.raster import outline_from_mask
from pipeline.io.outlines import commit_edit, load_outlines
from pipeline.io.study import Study

study = Study.load(sys.argv[1])
outlines = load_outlines(study, "biceps")
start = len(outlines.slices)
for i in range(start, start + 100000):
    mask = np.zeros(study.shape, bool)
    mask[2:4 + i % 30, 3:5 + i % 40] = True
    edit = OutlineEdit("biceps", i, None, outline_from_mask(mask, author=f"edit {i}"), "rough outline")
    outlines = commit_edit(study, outlines, edit)
    print(i, flush=True)
"""


@pytest.mark.slow
def test_sigkill_right_after_an_edit_loses_nothing(study):
    import os
    import signal
    import subprocess
    import sys

    from pipeline.io.outlines import outlines_path

    applied = -1
    for kill_after in (5, 40, 97):
        proc = subprocess.Popen(
            [sys.executable, "-c", _EDITOR, str(study.root)], stdout=subprocess.PIPE, text=True, cwd=os.getcwd()
        )
        for line in proc.stdout:
            applied = int(line)
            if applied >= kill_after:
                os.kill(proc.pid, signal.SIGKILL)
                break
        proc.wait()
        assert proc.returncode == -signal.SIGKILL
        json.loads(outlines_path(study, "biceps").read_text())  # readable, complete JSON
        back = load_outlines(study, "biceps")
        for i in range(applied + 1):  # every edit the editor reported applied is on disk, exactly
            mask = np.zeros(study.shape, bool)
            mask[2 : 4 + i % 30, 3 : 5 + i % 40] = True
            assert back.slices[i].author == f"edit {i}"
            assert np.array_equal(rasterize(back.slices[i], study.shape), mask)
        assert not [p for p in study.outlines_dir.iterdir() if p.name != "biceps.json" and not p.name.startswith(".")]
