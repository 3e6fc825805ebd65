"""The study lock, read-modify-write of outline saves, and crash recovery,
with real processes."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from pipeline.io.lock import (
    JOURNAL_FILE,
    LOCK_FILE,
    StudyLocked,
    lock_holder,
    open_session,
    recover,
    study_lock,
)
from pipeline.io.outlines import MuscleOutlines, load_outlines, save_outlines
from pipeline.io.study import Study

ROOT = Path(__file__).resolve().parents[3]
ENV = {**os.environ, "PYTHONPATH": str(ROOT), "QT_QPA_PLATFORM": "offscreen"}


def _holder_process(root: Path, name: str = LOCK_FILE) -> subprocess.Popen:
    code = (
        "import sys, time; from pipeline.io.lock import StudyLock; "
        f"lock = StudyLock({str(root)!r}, {name!r}); lock.acquire(); print('held', flush=True); time.sleep(60)"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], env=ENV, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "held"
    return proc


def test_lock_names_its_holder_and_a_killed_holder_leaves_a_stale_lock(tmp_path):
    proc = _holder_process(tmp_path)
    try:
        holder = lock_holder(tmp_path)
        assert holder["pid"] == proc.pid and holder["host"]
        with pytest.raises(StudyLocked, match=f"pid {proc.pid} on "):
            with study_lock(tmp_path, timeout=0.2):
                pass
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait()
    # the file stays, with the dead holder's pid, but nobody holds it
    assert json.loads((tmp_path / LOCK_FILE).read_text())["pid"] == proc.pid
    assert lock_holder(tmp_path) is None
    with study_lock(tmp_path, timeout=0.2) as lock:
        assert lock_holder(tmp_path)["pid"] == os.getpid()
        with study_lock(tmp_path, timeout=0):  # re-entrant in one process
            pass
    assert lock.path.is_file()


def test_second_session_in_one_process_is_read_only(tmp_path):
    first, holder = open_session(tmp_path)
    assert first is not None and holder is None
    second, holder = open_session(tmp_path)
    assert second is None and holder["pid"] == os.getpid()
    first.release()
    third, _ = open_session(tmp_path)
    assert third is not None
    third.release()


def _truth_outline(small_phantom_copy, k):
    from pipeline.outline.raster import outline_from_mask
    from pipeline.phantom.truth import load_truth

    truth = load_truth(small_phantom_copy)
    m = truth.muscles[0]
    return m.name, outline_from_mask(truth.labels[k] == m.label, status="edited")


def test_save_with_base_keeps_another_process_slices(small_phantom_copy):
    study = small_phantom_copy
    name, outline = _truth_outline(study, 8)
    save_outlines(study, MuscleOutlines(name, {8: outline}))
    base_a = load_outlines(study, name)
    base_b = load_outlines(study, name)
    save_outlines(study, base_a.with_slice(9, outline.stamped("propagated")), base=base_a)
    save_outlines(study, base_b.with_slice(7, outline.stamped("propagated")).with_slice(8, None), base=base_b)
    assert sorted(load_outlines(study, name).slices) == [7, 9]


_WORKER = """
import contextlib, io, json, sys
from app.cli import main
for line in sys.stdin:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(["propagate", *json.loads(line), "--json"])
    print(json.dumps({"code": code, "out": out.getvalue()}), flush=True)
"""


@pytest.mark.slow
def test_two_real_propagate_processes_lose_nothing(small_phantom_copy):
    """The race of the issue: two processes propagate one muscle up and down
    from the same slice at the same moment, 11 trials; every slice either
    reports propagated is in the file afterwards."""
    study = small_phantom_copy
    name, outline = _truth_outline(study, 8)
    workers = [
        subprocess.Popen(
            [sys.executable, "-c", _WORKER], env=ENV, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
        )
        for _ in range(2)
    ]
    lost = []
    try:
        for trial in range(11):
            save_outlines(study, MuscleOutlines(name, {8: outline}))
            for worker, stop in zip(workers, (12, 4)):
                worker.stdin.write(json.dumps([str(study.root), name, "--from", "8", "--to", str(stop)]) + "\n")
                worker.stdin.flush()
            reported = set()
            for worker in workers:
                answer = json.loads(worker.stdout.readline())
                assert answer["code"] == 0
                reported |= {r["slice"] for r in json.loads(answer["out"])["slices"] if r["status"] == "propagated"}
            assert len(reported) >= 4  # both directions did work
            lost.append(sorted(reported - set(load_outlines(study, name).slices)))
    finally:
        for worker in workers:
            worker.stdin.close()
            worker.wait(timeout=60)
    print(f"propagate race: 11 trials, slices lost per trial {[len(x) for x in lost]}")
    assert all(not x for x in lost), lost


def test_journal_is_rolled_forward_and_stale_temporaries_removed(tmp_path, monkeypatch):
    """A crash after the journal (the commit point) is finished on open; an
    interrupted write's temporary file is removed once it is stale."""
    from pipeline.io import lock as lock_module

    root = tmp_path / "study"
    Study.create(root, "s", [np.zeros((4, 4, 3), np.uint8)] * 2, pixel_mm=1, slice_spacing_mm=1)
    meshes = root / "meshes"
    meshes.mkdir()
    for name in ("a", "b"):
        (meshes / f"m_{name}.vtp").write_text("old")
        (meshes / f".m_{name}.abcdefgh.vtp").write_text("new")
    real_replace = os.replace
    calls = []

    def crash_after_one(src, dst):  # the journal's own rename, then one of the set
        if len(calls) == 2:
            raise KeyboardInterrupt("killed")
        calls.append(src)
        real_replace(src, dst)

    monkeypatch.setattr(lock_module.os, "replace", crash_after_one)
    pairs = [(meshes / f".m_{n}.abcdefgh.vtp", meshes / f"m_{n}.vtp") for n in ("a", "b")]
    with pytest.raises(KeyboardInterrupt):
        lock_module.commit_renames(meshes, pairs)
    monkeypatch.setattr(lock_module.os, "replace", real_replace)
    assert [(meshes / f"m_{n}.vtp").read_text() for n in "ab"] == ["new", "old"]
    assert (meshes / JOURNAL_FILE).is_file()
    stale = root / "outlines" / ".biceps.json.k2j4h5g6.tmp"
    stale.parent.mkdir()
    stale.write_text("{")
    fresh = root / ".study.json.q1w2e3r4.tmp"
    fresh.write_text("{")
    os.utime(stale, (time.time() - 3600, time.time() - 3600))
    Study.load(root)
    assert [(meshes / f"m_{n}.vtp").read_text() for n in "ab"] == ["new", "new"]
    assert not (meshes / JOURNAL_FILE).exists()
    assert not stale.exists() and fresh.exists()  # a fresh one may be a live write
    assert recover(root) == {"journals": 0, "removed": []}


def _set_ids(meshes: Path, muscle: str) -> set:
    from pipeline.io.meshes import read_vtp

    return {read_vtp(meshes / f"{muscle}_{n}.vtp")[1]["set"] for n in ("raw", "smoothed", "high", "low")}


@pytest.mark.slow
def test_sigkill_during_reconstruct_leaves_one_whole_set(small_phantom_copy):
    """Kill ``reconstruct`` at spread-out moments: after the study is opened
    again, the four meshes always belong to one reconstruction and no
    temporary file is left."""
    study = small_phantom_copy
    muscle = "biceps"
    argv = [sys.executable, "-m", "app", "reconstruct", str(study.root), muscle, "--from-truth", "--json"]
    subprocess.run(argv, env=ENV, check=True, capture_output=True)
    meshes = study.root / "meshes"
    first = _set_ids(meshes, muscle)
    assert len(first) == 1
    seen = set(first)
    kills = 0
    for delay in (0.0, 0.005, 0.02, 0.08, 0.25, 0.6):
        proc = subprocess.Popen(argv, env=ENV, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while proc.poll() is None and not any(p.name.startswith(".biceps") for p in meshes.iterdir()):
            time.sleep(0.001)  # wait until it starts writing the set
        time.sleep(delay)
        kills += proc.poll() is None
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        for tmp in meshes.iterdir():  # what the kill left is stale for the next open
            if tmp.name.startswith("."):
                os.utime(tmp, (time.time() - 3600, time.time() - 3600))
        Study.load(study.root)
        ids = _set_ids(meshes, muscle)
        assert len(ids) == 1, f"killed {delay} s into writing: meshes of {len(ids)} reconstructions"
        seen |= ids
        left = [p.name for p in meshes.iterdir() if p.name.startswith(".") and p.name != LOCK_FILE]
        assert left == [], f"killed {delay} s into writing: left {left}"
    print(f"reconstruct SIGKILL: {kills} kills while writing, {len(seen)} complete sets seen, 0 mixed, 0 left over")
    assert kills >= 3


_SAVER = """
import sys
from pipeline.io.outlines import MuscleOutlines, OutlineEdit, commit_edit
from pipeline.io.study import Study
from pipeline.outline.raster import outline_from_mask
import numpy as np
study = Study.load(sys.argv[1])
mask = np.zeros(study.shape, bool)
mask[5:15, 5:15] = True
outline = outline_from_mask(mask)
for k in range(int(sys.argv[2]), study.n_slices):
    commit_edit(study, MuscleOutlines("m"), OutlineEdit("m", k, None, outline, "add"))
    print(k, flush=True)
"""


@pytest.mark.slow
def test_sigkill_during_outline_saves_loses_no_saved_edit(tmp_path):
    """Kill a process saving one edit after another: every edit it reported
    saved is in the file, the file always parses, and the next open removes
    the temporary files the kills left once they are stale."""
    root = tmp_path / "study"
    Study.create(root, "s", [np.zeros((20, 20, 3), np.uint8)] * 400, pixel_mm=1, slice_spacing_mm=1)
    saved: list[int] = []
    for delay in (0.3, 0.5, 0.8, 1.2):
        start = max(saved, default=-1) + 1
        proc = subprocess.Popen(
            [sys.executable, "-c", _SAVER, str(root), str(start)], env=ENV, stdout=subprocess.PIPE, text=True
        )
        assert proc.stdout.readline()  # started saving
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        out, _ = proc.communicate()
        saved += [start] + [int(v) for v in out.split()]
        study = Study.load(root)
        assert set(saved) <= set(load_outlines(study, "m").slices)
    temps = [p for p in (root / "outlines").iterdir() if p.name.startswith(".")]
    for p in temps:
        os.utime(p, (time.time() - 3600, time.time() - 3600))
    Study.load(root)
    assert [p.name for p in (root / "outlines").iterdir() if p.name.startswith(".")] == []
    print(f"outline saves: 4 kills, {len(saved)} saved edits, 0 lost, {len(temps)} temporaries removed on open")
