"""Benchmark: timeline playback and export in the real workspace.

The 31-muscle synthetic library is played in a :class:`TimelineWorkspace`
whose 3D view is 800x600, at 40x40 and at 15x15: first with the timeline
bar's clock set far above the drawing rate so every tick draws a frame (the
most the view can draw), then on a timeline at the target rate (30 and 60
frames per second: does playback keep up, and how many frames were posed
ahead on the worker), and the drawn frames per second are measured, with the model's share of each frame
(posing and the in-place mesh update, against the whole frame with
rendering), the process CPU time per frame (posing, rendering in Mesa's
llvmpipe threads and Qt's composition of the window), and the time of one
render of the unchanged scene. A 10 ms QTimer probe records the longest gap
in the event loop during playback, while the resolution changes during
playback (the new wireframes are built in a worker) and during a PNG
export, and how many gaps were over 100 ms.

Baselines measured in the same run:

- an empty render of the same view (what the machine's OpenGL costs per
  frame with nothing to draw), reported as a ratio;
- the previous drawing path of the timeline: pyvista ``add_mesh`` with smooth
  shading (a filter that copies the mesh every frame), the five-light kit, a
  gradient background, wide lines and sphere points, the whole mesh marked
  modified each frame, and the 3D view composed with the rest of its window
  (a label changing each frame, as the timeline bar's does), in an 800x600
  view of a 1500x760 window, playing the same frames.

The machine's load average is reported: the figures are wall-clock times and
other processes share the cores.

Needs a display (``make bench`` runs it under xvfb-run).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

#: Probe period, ms.
PROBE_MS = 10
#: An event-loop gap longer than this is a stall, ms.
STALL_MS = 100.0


class _GapProbe:
    """Intervals between ticks of a 10 ms QTimer."""

    def __init__(self):
        from PySide6.QtCore import QTimer

        self.timer = QTimer()
        self.timer.setInterval(PROBE_MS)
        self.timer.timeout.connect(self._tick)
        self.gaps: list[float] = []
        self._last = None

    def _tick(self):
        now = time.perf_counter()
        if self._last is not None:
            self.gaps.append(now - self._last)
        self._last = now

    def start(self):
        self.gaps, self._last = [], None
        self.timer.start()

    def stop(self) -> dict:
        """Stop; the longest gap, its 99th percentile and the stalls, ms."""
        self.timer.stop()
        g = np.array(self.gaps or [0.0]) * 1000.0
        return {
            "max_event_gap_ms": float(g.max()),
            "p99_event_gap_ms": float(np.percentile(g, 99)),
            "gaps_over_100ms": int((g > STALL_MS).sum()),
        }


def _spin(app, seconds: float, until=None) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end and not (until and until()):
        app.processEvents()
        time.sleep(0.001)


def _median_ms(fn, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times) * 1000)


def _play(app, ws, res: int, seconds: float, probe: _GapProbe, nominal_fps: float = 1000.0) -> dict:
    """Play at ``res`` x ``res`` for ``seconds`` on a timeline of ``nominal_fps``:
    far above the drawing rate (the default), every tick draws the frame the
    clock has reached, so the drawn rate is the most the view can draw; at a
    target rate it says whether playback keeps up with it."""
    ws.lat_spin.setValue(res)
    ws.long_spin.setValue(res)
    _spin(app, 60, until=lambda: not ws.preparing)
    _spin(app, 0.3)
    render_ms = _median_ms(ws.plotter.render, 15)
    _spin(app, 0.2)
    model, total = [], []
    conn = ws.frameDrawn.connect(lambda i, m, t: (model.append(m), total.append(t)))
    ws.bar.set_timeline(ws.bar.n_frames, nominal_fps)
    ahead = ws.frames_posed_ahead
    probe.start()
    cpu = time.process_time()
    start = time.perf_counter()
    ws.bar.play()
    _spin(app, seconds)
    ws.bar.pause()
    elapsed = time.perf_counter() - start
    cpu = time.process_time() - cpu
    gaps = probe.stop()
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
        "render_ms_median": render_ms,
        "cpu_ms_per_frame": cpu * 1000 / max(len(t), 1),
        "posed_ahead_share": (ws.frames_posed_ahead - ahead) / max(len(t), 1),
        "nominal_fps": nominal_fps,
        **gaps,
    }


def _change_resolution(app, ws, probe: _GapProbe) -> dict:
    """Play at 15x15, switch to 40x40 and back, each time waiting until the
    new meshes are swapped in; the event-loop gaps over the whole run."""
    ws.bar.set_timeline(ws.bar.n_frames, 1000.0)
    probe.start()
    start = time.perf_counter()
    ws.bar.play()
    _spin(app, 0.5)
    waits = []
    for res in (40, 15):
        asked = time.perf_counter()
        ws.lat_spin.setValue(res)
        ws.long_spin.setValue(res)
        _spin(app, 60, until=lambda: not ws.preparing and ws.scene_mesh is not None and ws.scene_mesh.n_lat == res)
        waits.append(time.perf_counter() - asked)
        _spin(app, 0.5)
    ws.bar.pause()
    gaps = probe.stop()
    ws.bar.set_timeline(ws.bar.n_frames, 30.0)
    return {"seconds": time.perf_counter() - start, "swap_in_s_to_40_and_to_15": waits, **gaps}


def _previous_path_fps(app, scene, res: int, seconds: float) -> dict:
    """Play ``scene`` at ``res`` x ``res`` through the previous drawing setup (module docstring)."""
    from PySide6.QtWidgets import QHBoxLayout, QLabel, QWidget
    from pyvistaqt import QtInteractor

    from pipeline.playback.mesh import SceneMesh, actor_material
    from pipeline.playback.scene import PlaybackParams

    scene.set_params(PlaybackParams(lat=res, long=res, frames=scene.params.frames))
    mesh = SceneMesh(scene.frame(0).poses)
    window = QWidget()
    layout = QHBoxLayout(window)
    label = QLabel("frame", window)
    plotter = QtInteractor(window, auto_update=False, multi_samples=0)
    plotter.setFixedSize(800, 600)
    layout.addWidget(label)
    layout.addWidget(plotter.interactor)
    layout.addWidget(QLabel("side panel " * 4, window))
    window.resize(1500, 760)
    window.show()
    _spin(app, 0.5)
    try:
        plotter.set_background((0.07, 0.07, 0.09), top=(0.20, 0.21, 0.24))
        plotter.enable_lightkit()
        plotter.add_mesh(
            mesh.surface, scalars="RGB", rgb=True, smooth_shading=True, reset_camera=False, **actor_material()
        )
        plotter.add_mesh(mesh.lines, color=(1.0, 0.85, 0.1), line_width=3, reset_camera=False, lighting=False)
        plotter.add_mesh(mesh.ends, color="white", point_size=9, render_points_as_spheres=True, reset_camera=False)
        plotter.add_axes(interactive=False, line_width=2, color="white")
        plotter.view_isometric()
        plotter.reset_camera()
        plotter.render()
        _spin(app, 0.3)
        frames = 0
        start = time.perf_counter()
        while time.perf_counter() - start < seconds:
            frame = scene.frame(frames % scene.params.frames)
            mesh.update(frame.poses)
            mesh.surface.Modified()
            label.setText(f"frame {frames}")
            plotter.render()
            app.processEvents()
            frames += 1
        elapsed = time.perf_counter() - start
    finally:
        plotter.close()
        window.close()
        window.deleteLater()
        _spin(app, 0.2)
    return {"frames": frames, "fps": frames / elapsed}


def run(quick: bool = False) -> dict:
    from PySide6.QtWidgets import QApplication

    from app.document import StudyDocument
    from app.main_window import freeze_startup_objects
    from app.workspaces.timeline import TimelineWorkspace
    from pipeline.io.study import Study
    from pipeline.model.synthetic_library import write_synthetic_library

    app = QApplication.instance() or QApplication([])
    seconds = 1.5 if quick else 4.0
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        images = [np.full((32, 32, 3), 40 * k, np.uint8) for k in range(2)]
        study = Study.create(
            tmp / "study", "timeline bench (synthetic)", images, pixel_mm=1.0, slice_spacing_mm=1.0, synthetic=True
        )
        write_synthetic_library(study.points_dir, 31)
        ws = TimelineWorkspace(StudyDocument(study))
        ws.resize(1500, 760)
        ws.show()
        _spin(app, 0.5)
        ws.view.setFixedSize(800, 600)
        _spin(app, 60, until=lambda: not ws.preparing)
        _spin(app, 0.5)
        freeze_startup_objects()  # as the application does once its window is up
        size = ws.plotter.window_size

        ws.set_checked_muscles([])
        empty_ms = _median_ms(ws.plotter.render, 20)
        ws.set_checked_muscles(list(ws.scene.muscles))
        _spin(app, 60, until=lambda: not ws.preparing)
        _spin(app, 0.3)

        probe = _GapProbe()
        results = {
            "view_size": list(size),
            "muscles": len(ws.scene.chosen),
            "cores": os.cpu_count(),
            "empty_render_ms_median": empty_ms,
        }
        for res, target in ((40, 30.0), (15, 60.0)):
            r = _play(app, ws, res, seconds, probe)
            r["fps_ratio_to_empty_render"] = r["fps"] * empty_ms / 1000.0
            results[f"playback_{res}x{res}"] = r
            results[f"playback_{res}x{res}_timeline_at_{target:.0f}fps"] = _play(app, ws, res, seconds, probe, target)

        results["resolution_change_while_playing"] = _change_resolution(app, ws, probe)

        ws.frames_spin.setValue(30 if quick else 90)
        _spin(app, 0.3)
        probe.start()
        start = time.perf_counter()
        task = ws.export_frames(tmp / "frames")
        _spin(app, 600, until=lambda: ws.export_task is None)
        export_s = time.perf_counter() - start
        results["export_png_15x15"] = {
            "frames": ws.scene.params.frames,
            "files": len(list((tmp / "frames").glob("*.png"))),
            "seconds": export_s,
            "fps": ws.scene.params.frames / export_s,
            **probe.stop(),
        }
        del task

        for res in (40, 15):
            base = _previous_path_fps(app, ws.scene.snapshot(), res, seconds)
            base["speedup_of_workspace"] = results[f"playback_{res}x{res}"]["fps"] / base["fps"]
            results[f"baseline_previous_path_{res}x{res}"] = base
        worst = max(
            r["max_event_gap_ms"] for k, r in results.items() if isinstance(r, dict) and "max_event_gap_ms" in r
        )
        results["targets"] = {
            "fps_40x40_at_least_30": results["playback_40x40"]["fps"] >= 30,
            "fps_15x15_at_least_60": results["playback_15x15"]["fps"] >= 60,
            "keeps_up_with_a_30fps_timeline_at_40x40": results["playback_40x40_timeline_at_30fps"]["fps"] >= 29.5,
            "keeps_up_with_a_60fps_timeline_at_15x15": results["playback_15x15_timeline_at_60fps"]["fps"] >= 59,
            "no_gap_over_100ms": worst <= STALL_MS,
        }
        ws.close_workspace()
        ws.deleteLater()
        _spin(app, 0.2)
    results["load_average_before_after"] = [round(load_before[0], 2), round(os.getloadavg()[0], 2)]
    return results
