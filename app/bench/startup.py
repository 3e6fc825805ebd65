"""Benchmark: the time to the first window, and where the memory goes after using every tab.

A fresh Python process (so the figures are its own, not the benchmark's)
opens the workbench on the default phantom study (40 slices of 400x400
px) as ``musclebench`` does, and reports:

- the seconds from the process' start to the window on screen, split into
  the imports, loading the study and building the window;
- its resident memory (``VmRSS``) after each step, then after using every
  tab as a student does in the first hour: a seed click on the Outline
  tab, a reconstruction on the Surface tab, the mesh on the Slice planes
  tab, a seven-muscle library on the Library tab, and the 31-muscle
  synthetic library played for 60 frames on the Timeline tab; with the slice cache's share and the peak (``VmHWM``).

The baseline, measured the same way in the same run: a bare PySide6
``QMainWindow`` (what any Qt program costs here), as a ratio.

Needs a display (``make bench`` runs it under xvfb-run).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

#: The targets: seconds to the first window, resident MB after using every tab.
TARGET_SECONDS = 2.0
TARGET_MB = 500.0

_COMMON = r"""
import json, sys, time
T0 = time.perf_counter()
def mb(key="VmRSS:"):
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith(key):
                return round(int(line.split()[1]) / 1024, 1)
def emit(**obj):
    print(json.dumps(obj), flush=True)
"""

_BARE = (
    _COMMON
    + r"""
from PySide6.QtWidgets import QApplication, QMainWindow
app = QApplication(sys.argv[:1])
w = QMainWindow()
w.resize(1200, 700)
w.show()
while not w.windowHandle() or not w.windowHandle().isExposed():
    app.processEvents()
app.processEvents()
emit(step="window", seconds=time.perf_counter() - T0, rss_mb=mb())
"""
)

_PROBE = (
    _COMMON
    + r"""
from pathlib import Path
root, work = Path(sys.argv[1]), Path(sys.argv[2])
from PySide6.QtWidgets import QApplication
from app.main_window import APPLICATION, ORGANISATION, MainWindow, freeze_startup_objects
app = QApplication(sys.argv[:1])
app.setOrganizationName(ORGANISATION)
app.setApplicationName(APPLICATION)
t_imports = time.perf_counter() - T0
from pipeline.io.study import Study
study = Study.load(root)
t_study = time.perf_counter() - T0
w = MainWindow(study)
w.resize(1366, 740)
w.show()
while not w.windowHandle() or not w.windowHandle().isExposed():
    app.processEvents()
app.processEvents()
t_window = time.perf_counter() - T0
freeze_startup_objects()
emit(step="window", seconds=t_window, imports_seconds=t_imports, study_seconds=t_study - t_imports,
     window_seconds=t_window - t_study, rss_mb=mb(), modules=len(sys.modules))

def settle(predicate=lambda: True, timeout=120.0):
    end = time.perf_counter() + timeout
    while not predicate() and time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.005)
    for _ in range(20):
        app.processEvents()

def open_tab(class_name):
    for i in range(w.tabs.count()):
        page = w.tabs.widget(i)
        if class_name in (getattr(page, "class_name", None), type(page).__name__):
            w.tabs.setCurrentIndex(i)
            settle()
            return w.tabs.currentWidget()
    raise SystemExit(f"no {class_name} tab")

from pipeline.phantom.truth import load_truth
truth = load_truth(study)
m = truth.muscle("biceps")
ws = open_tab("SliceEditorWorkspace")
w.document.set_muscle("biceps")
w.document.set_slice(m.seed["slice"])
ws.set_step(1)
ws.place_seed(m.seed["x"], m.seed["y"])
settle(lambda: ws.current_outline() is not None)
emit(step="outline", rss_mb=mb(), cache_mb=round(study.cache.nbytes / 2**20, 1))

ws = open_tab("ReconstructWorkspace")
emit(step="surface tab opened", rss_mb=mb())
ws.refresh_muscles()
ws.set_muscle("biceps")
ws.start_reconstruction(["biceps"])
settle(lambda: ws.task is None)
emit(step="surface", rss_mb=mb())

ws = open_tab("SlicerWorkspace")
emit(step="slice planes tab opened", rss_mb=mb())
ws.refresh_muscles()
ws.load_muscle("biceps")
settle()
emit(step="slice planes", rss_mb=mb())

from pipeline.model.synthetic_library import write_synthetic_library
write_synthetic_library(study.points_dir, 7)
ws = open_tab("LibraryWorkspace")
emit(step="library", rss_mb=mb())

ws = open_tab("TimelineWorkspace")
emit(step="timeline tab opened", rss_mb=mb())
ws.make_synthetic_library(work / "synthetic")
settle(lambda: len(ws.checked_muscles()) > 0)
for k in range(60):
    ws.show_frame(k % ws.bar.n_frames)
    app.processEvents()
settle()
emit(step="timeline", rss_mb=mb(), peak_rss_mb=mb("VmHWM:"), cache_mb=round(study.cache.nbytes / 2**20, 1),
     modules=len(sys.modules))
w.close()
"""
)


def _run_probe(code: str, *args: str, config: Path | None = None) -> tuple[list[dict], float]:
    """Run ``code`` in a fresh interpreter (with its settings in ``config``);
    its JSON lines and the wall seconds to its first line."""
    env = dict(os.environ)
    if config is not None:
        env["XDG_CONFIG_HOME"] = str(config)
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # start as an installed program does, from compiled modules
    env.setdefault("QT_API", "pyside6")
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(Path(__file__).resolve().parents[2]), env.get("PYTHONPATH")]))
    t0 = time.perf_counter()
    proc = subprocess.Popen(
        [sys.executable, "-c", code, *args], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env
    )
    first = proc.stdout.readline()
    first_wall = time.perf_counter() - t0
    rest, err = proc.communicate(timeout=600)
    if proc.returncode != 0:
        raise RuntimeError(f"the start-up probe failed (exit {proc.returncode}):\n{err[-3000:]}")
    return [json.loads(line) for line in (first + rest).splitlines() if line.startswith("{")], first_wall


def run(quick: bool = False) -> dict:
    from app.bench.outline import has_display

    if not has_display():
        return {"note": "no display (DISPLAY is unset): run under xvfb-run, as make bench does"}
    from pipeline.phantom.generate import make_phantom_study

    with tempfile.TemporaryDirectory(prefix="musclebench-startup-") as tmp:
        tmp = Path(tmp)
        study = make_phantom_study(tmp / "phantom", seed=0)
        bare, bare_wall = _run_probe(_BARE, config=tmp / "bare")
        runs = []
        for _ in range(2 if quick else 3):  # the first compiles what is not compiled yet
            work = tmp / f"work-{len(runs)}"
            root = shutil.copytree(study.root, work / "phantom")  # each run starts from the untouched study
            steps, wall = _run_probe(_PROBE, str(root), str(work), config=work / "settings")
            runs.append((steps, wall))
    steps, wall = min(runs[1:], key=lambda r: r[1])
    by_step = {s["step"]: s for s in steps}
    first = by_step["window"]
    last = by_step["timeline"]
    return {
        "seconds_to_window": round(wall, 2),
        "seconds_to_window_runs": [round(w, 2) for _, w in runs[1:]],
        "seconds_to_window_first_run": round(runs[0][1], 2),
        "imports_seconds": round(first["imports_seconds"], 2),
        "study_seconds": round(first["study_seconds"], 2),
        "window_seconds": round(first["window_seconds"], 2),
        "bare_qt_seconds_to_window": round(bare_wall, 2),
        "ratio_to_bare_qt": round(wall / bare_wall, 1),
        "rss_mb": {s["step"]: s["rss_mb"] for s in steps},
        "bare_qt_rss_mb": bare[0]["rss_mb"],
        "peak_rss_mb": last["peak_rss_mb"],
        "slice_cache_mb": last["cache_mb"],
        "modules_at_window": first["modules"],
        "modules_after_every_tab": last["modules"],
        "target_seconds": TARGET_SECONDS,
        "target_mb": TARGET_MB,
        "load_average": round(os.getloadavg()[0], 2),
    }


if __name__ == "__main__":  # pragma: no cover
    print(json.dumps(run(quick="--quick" in sys.argv), indent=2))
