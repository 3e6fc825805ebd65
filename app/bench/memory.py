"""Memory of opening and browsing a 1,000-slice raw Visible Human study.

The frames are sparse files of the right size (2048x1216 planar RGB,
7,471,104 bytes each), so the benchmark needs no real data and little disk.
The study is opened and browsed in a fresh subprocess so its peak resident
memory is its own (``VmHWM``: ``ru_maxrss`` would carry the parent's peak
across fork and exec).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.io.images import RawLayout
from pipeline.io.study import Study

_PROBE = r"""
import json, sys, time
from pipeline.io.study import Study
def status_mb(key):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key):
                return int(line.split()[1]) / 1024
def rss_mb():
    return status_mb("VmRSS:")
before = rss_mb()
t0 = time.perf_counter()
study = Study.load(sys.argv[1])
open_s = time.perf_counter() - t0
after_open = rss_mb()
t0 = time.perf_counter()
for k in range(0, study.n_slices, max(1, study.n_slices // int(sys.argv[2]))):
    study.image(k)
browse_s = time.perf_counter() - t0
print(json.dumps({
    "rss_before_open_mb": before, "rss_after_open_mb": after_open,
    "rss_after_browsing_mb": rss_mb(),
    "peak_rss_mb": status_mb("VmHWM:"),
    "open_seconds": open_s, "browse_seconds": browse_s,
    "cache_mb": study.cache.nbytes / 2**20, "cached_slices": len(study.cache),
}))
"""


def make_sparse_raw_study(root: Path, n_slices: int = 1000) -> Study:
    """A study of ``n_slices`` sparse raw 2048x1216 frames in ``root``."""
    layout = RawLayout(2048, 1216, planar=True)
    images = root / "images"
    images.mkdir(parents=True, exist_ok=True)
    files = []
    for k in range(n_slices):
        path = images / f"a_vm{1001 + k}.raw"
        with open(path, "wb") as fh:
            fh.truncate(layout.nbytes)
        files.append(f"images/{path.name}")
    study = Study(
        root=root,
        name="sparse raw benchmark",
        pixel_mm=0.33,
        slice_spacing_mm=1.0,
        image_files=files,
        shape=(1216, 2048),
        raw=layout,
        synthetic=True,
    )
    study.save()
    return study


def run(quick: bool = False) -> dict:
    n = 200 if quick else 1000
    browse = 50 if quick else 200
    with tempfile.TemporaryDirectory(prefix="musclebench-mem-") as tmp:
        t0 = time.perf_counter()
        make_sparse_raw_study(Path(tmp), n)
        made = time.perf_counter() - t0
        env = dict(os.environ)
        out = subprocess.run(
            [sys.executable, "-c", _PROBE, tmp, str(browse)], capture_output=True, text=True, env=env, check=True
        )
        figures = json.loads(out.stdout)
    figures.update(
        {
            "slices": n,
            "browsed_slices": browse,
            "frame_mb": 7_471_104 / 2**20,
            "all_frames_mb": n * 7_471_104 / 2**20,
            "make_seconds": made,
        }
    )
    return figures
