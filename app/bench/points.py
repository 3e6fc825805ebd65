"""Benchmark: ``points info`` on a 50 MB ``.points`` file, peak memory against its size.

A library of 600 planes of 2,048 points (the most a plane may hold) is
written once; then, each in a fresh process, ``points info --json`` on it and,
as baselines, reading the file's text alone and importing the CLI alone. It
prints the peaks (``VmHWM``, which starts afresh at exec), their ratios to
the file size (``info_above_imports_to_file``: what reading costs beyond the
program itself) and the seconds.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

_PROBE = r"""
import contextlib, io, json, sys, time
def hwm_mb():
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmHWM"):
                return int(line.split()[1]) / 1024
start_mb = hwm_mb()
t = time.perf_counter()
if sys.argv[2] == "info":
    from app.cli import main
    with contextlib.redirect_stdout(io.StringIO()) as out:
        code = main(["points", "info", sys.argv[1], "--json"])
    planes = len(json.loads(out.getvalue())["files"][0]["planes"])
elif sys.argv[2] == "imports":
    from app.cli import build_parser
    build_parser()
    code, planes = 0, None
else:
    from pipeline.io.validate import MAX_POINTS_BYTES, decode_text, read_bytes
    text = decode_text(sys.argv[1], read_bytes(sys.argv[1], limit=MAX_POINTS_BYTES))
    code, planes = 0, None
print(json.dumps({"exit": code, "planes": planes, "seconds": time.perf_counter() - t,
                  "start_mb": start_mb, "peak_mb": hwm_mb()}))
"""


def _library(path: Path, *, planes: int = 600, points: int = 2048) -> int:
    import numpy as np

    from pipeline.io.points import Plane, PointsMuscle, write_points

    angles = np.linspace(0, 2 * np.pi, points, endpoint=False)
    muscle = PointsMuscle("large", [])
    for k in range(planes):
        z = float(k)
        ring = np.column_stack([20 * np.cos(angles), 15 * np.sin(angles), np.full(points, z)])
        muscle.planes.append(Plane(ring, ring.mean(axis=0), np.eye(4), np.array([0.0, 0.0, z])))
    write_points(path, muscle)
    return path.stat().st_size


def _probe(path: Path, what: str) -> dict:
    done = subprocess.run(
        [sys.executable, "-c", _PROBE, str(path), what],
        capture_output=True,
        text=True,
        check=True,
        cwd=Path(__file__).resolve().parents[2],
    )
    return json.loads(done.stdout.strip().splitlines()[-1])


def run(quick: bool = False) -> dict:
    """Peak memory of ``points info`` and of reading the text alone, with
    their ratios to the file size (the issue's bound: a few times)."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "large.points"
        size_mb = _library(path, planes=120 if quick else 600) / 2**20
        info = _probe(path, "info")
        text = _probe(path, "text")
        imports = _probe(path, "imports")
    return {
        "file_mb": size_mb,
        "info": info,
        "text_only": text,
        "imports_only": imports,
        "info_above_imports_to_file": (info["peak_mb"] - imports["peak_mb"]) / size_mb,
        "info_peak_to_file": info["peak_mb"] / size_mb,
        "info_growth_to_file": (info["peak_mb"] - info["start_mb"]) / size_mb,
        "text_only_peak_to_file": text["peak_mb"] / size_mb,
        "info_to_text_only_peak": info["peak_mb"] / text["peak_mb"],
    }
