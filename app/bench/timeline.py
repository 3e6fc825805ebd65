"""Benchmark: timeline playback and export in the real workspace.

The 31-muscle synthetic library is played in a :class:`TimelineWorkspace`
whose 3D view is 800x600, at 40x40 and at 15x15: the timeline bar's clock
is set far above the drawing rate so every tick draws a frame, and the
drawn frames per second are measured, with the model's share of each frame
(posing and the in-place mesh update, against the whole frame with
rendering). A 10 ms QTimer probe records the longest gap in the event loop
during playback and during a PNG export. The baseline measured in the same
run is an empty render of the same view (what the machine's OpenGL costs
per frame with nothing to draw), reported as a ratio.

Needs a display (``make bench`` runs it under xvfb-run).
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

#: Probe period, ms.
PROBE_MS = 10


class _GapProbe:
    """Longest interval between ticks of a 10 ms QTimer."""

    def __init__(self):
        from PySide6.QtCore import QTimer

        self.timer = QTimer()
        self.timer.setInterval(PROBE_MS)
        self.timer.timeout.connect(self._tick)
        self.max_gap_s = 0.0
        self._last = None

    def _tick(self):
        now = time.perf_counter()
        if self._last is not None:
            self.max_gap_s = max(self.max_gap_s, now - self._last)
        self._last = now

    def start(self):
        self.max_gap_s, self._last = 0.0, None
        self.timer.start()

    def stop(self) -> float:
        self.timer.stop()
        return self.max_gap_s


def _spin(app, seconds: float, until=None) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end and not (until and until()):
        app.processEvents()
        time.sleep(0.001)


def _play(app, ws, res: int, seconds: float, probe: _GapProbe) -> dict:
    ws.lat_spin.setValue(res)
    ws.long_spin.setValue(res)
    _spin(app, 0.3)
    model, total = [], []
    conn = ws.frameDrawn.connect(lambda i, m, t: (model.append(m), total.append(t)))
    ws.bar.set_timeline(ws.bar.n_frames, 1000.0)
    probe.start()
    start = time.perf_counter()
    ws.bar.play()
    _spin(app, seconds)
    ws.bar.pause()
    elapsed = time.perf_counter() - start
    gap = probe.stop()
    ws.frameDrawn.disconnect(conn)
    ws.bar.set_timeline(ws.bar.n_frames, 30.0)
    m, t = np.array(model), np.array(total)
    return {
        "frames": len(t),
        "fps": len(t) / elapsed,
        "fps_bar": ws.bar.measured_fps,
        "frame_ms_median": float(np.median(t) * 1000) if len(t) else None,
        "model_ms_median": float(np.median(m) * 1000) if len(m) else None,
        "model_share": float(m.sum() / t.sum()) if len(t) else None,
        "max_event_gap_ms": gap * 1000,
    }


def run(quick: bool = False) -> dict:
    from PySide6.QtWidgets import QApplication

    from app.document import StudyDocument
    from app.workspaces.timeline import TimelineWorkspace
    from pipeline.study import Study
    from pipeline.synthetic_library import write_synthetic_library

    app = QApplication.instance() or QApplication([])
    seconds = 1.5 if quick else 4.0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        images = [np.full((32, 32, 3), 40 * k, np.uint8) for k in range(2)]
        study = Study.create(tmp / "study", "timeline bench (synthetic)", images, pixel_mm=1.0, slice_spacing_mm=1.0, synthetic=True)
        write_synthetic_library(study.points_dir, 31)
        ws = TimelineWorkspace(StudyDocument(study))
        ws.resize(1500, 760)
        ws.show()
        _spin(app, 0.5)
        ws.view.setFixedSize(800, 600)
        _spin(app, 0.5)
        size = ws.plotter.window_size

        ws.set_checked_muscles([])
        empty = []
        for _ in range(20):
            t = time.perf_counter()
            ws.plotter.render()
            empty.append(time.perf_counter() - t)
        ws.set_checked_muscles(list(ws.scene.muscles))
        _spin(app, 0.3)

        probe = _GapProbe()
        results = {"view_size": list(size), "muscles": len(ws.scene.chosen),
                   "empty_render_ms_median": float(np.median(empty) * 1000)}
        for res in (40, 15):
            r = _play(app, ws, res, seconds, probe)
            r["fps_ratio_to_empty_render"] = r["fps"] * results["empty_render_ms_median"] / 1000.0
            results[f"playback_{res}x{res}"] = r

        ws.frames_spin.setValue(30 if quick else 90)
        _spin(app, 0.3)
        probe.start()
        start = time.perf_counter()
        task = ws.export_frames(tmp / "frames")
        _spin(app, 600, until=lambda: ws.export_task is None)
        export_s = time.perf_counter() - start
        results["export_png"] = {
            "frames": ws.scene.params.frames,
            "files": len(list((tmp / "frames").glob("*.png"))),
            "seconds": export_s,
            "fps": ws.scene.params.frames / export_s,
            "max_event_gap_ms": probe.stop() * 1000,
        }
        del task
        results["targets"] = {
            "fps_40x40_at_least_30": results["playback_40x40"]["fps"] >= 30,
            "fps_15x15_at_least_60": results["playback_15x15"]["fps"] >= 60,
            "no_gap_over_100ms": max(results["playback_40x40"]["max_event_gap_ms"], results["playback_15x15"]["max_event_gap_ms"],
                                     results["export_png"]["max_event_gap_ms"]) <= 100,
        }
        ws.close_workspace()
        ws.deleteLater()
        _spin(app, 0.2)
    return results
