"""Benchmark: is the slice editor's image view smooth while a vertex is dragged?

On a 2048x1216 slice (the Visible Human's full size) with a large outline
of a few thousand vertices, a vertex is dragged through the real
:class:`~app.workspaces.slice_editor.SliceEditorWorkspace`: each frame is one
mouse move delivered to the view plus a synchronous repaint of its viewport,
timed together. The baseline, measured in the same run, is a repaint of the
same view with no drag (the image and overlays alone), so the ratio shows
what dragging costs on top of drawing. The bar is no frame over 50 ms.

Needs a display (run under Xvfb, as ``make bench`` does).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

SHAPE = (1216, 2048)


def _slice_image(shape=SHAPE, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """A synthetic slice: blue ice, a yellow limb, a dark red lobed muscle; and the muscle's mask."""
    h, w = shape
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    image = np.empty((h, w, 3), np.uint8)
    image[:] = (40, 90, 160)
    limb = ((xx - w / 2) / (0.42 * w)) ** 2 + ((yy - h / 2) / (0.45 * h)) ** 2 < 1
    image[limb] = (205, 180, 120)
    theta = np.arctan2(yy - h / 2, xx - w / 2)
    radius = np.hypot((xx - w / 2) / 1.4, yy - h / 2)
    lobes = 330 + 35 * np.sin(5 * theta) + 18 * np.sin(11 * theta + 1.0)
    muscle = radius < lobes
    image[muscle] = (70, 30, 25)
    noise = rng.integers(-8, 9, size=image.shape, dtype=np.int16)
    return np.clip(image.astype(np.int16) + noise, 0, 255).astype(np.uint8), muscle


def measure_drag(*, frames: int = 120, shape=SHAPE) -> dict:
    """Drag one vertex of a large outline for ``frames`` mouse moves; return frame times in ms.

    Returns
    -------
    dict
        ``drag_max_frame_ms``, ``drag_mean_frame_ms`` (move + repaint per
        frame), ``baseline_repaint_ms`` (mean repaint without a drag),
        ``drag_over_baseline`` (ratio of means), ``vertices`` of the outline,
        ``image`` size, ``frames``, ``drag_p95_frame_ms``, ``frames_over_50ms``
        and the machine's ``load_average`` (other work on the cores shows up
        as single slow frames).
    """
    from PySide6.QtCore import QPoint, Qt
    from PySide6.QtTest import QTest
    from PySide6.QtWidgets import QApplication

    from app.document import StudyDocument
    from app.workspaces.slice_editor import SliceEditorWorkspace
    from pipeline.io.study import Study
    from pipeline.outline.raster import outline_from_mask

    app = QApplication.instance() or QApplication([])
    image, muscle = _slice_image(shape)
    with tempfile.TemporaryDirectory(prefix="musclebench-bench-") as tmp:
        study = Study.create(
            Path(tmp) / "study",
            "drag benchmark (synthetic)",
            [image],
            pixel_mm=0.33,
            slice_spacing_mm=1.0,
            synthetic=True,
        )
        document = StudyDocument(study)
        ws = SliceEditorWorkspace(document)
        try:
            ws.resize(1500, 950)
            ws.show()
            QTest.qWaitForWindowExposed(ws)
            document.set_muscle("benchmark muscle")
            outline = outline_from_mask(muscle)
            if not ws.commit(0, outline, "benchmark outline"):
                raise RuntimeError(f"could not set the benchmark outline: {ws.messages[-1:]}")
            ws.set_tool("vertex")
            ws.view.set_zoom(0.9)
            ring = outline.regions[0].outer
            vx, vy = ring[np.argmin(ring[:, 1])]
            ws.view.centerOn(float(vx), float(vy) + 150)
            app.processEvents()
            viewport = ws.view.viewport()

            def at(x, y):
                p = ws.view.view_pos(x + 0.5, y + 0.5)
                return QPoint(p.x(), p.y())

            baseline = []
            for _ in range(max(10, frames // 4)):
                t0 = time.perf_counter()
                viewport.repaint()
                baseline.append(time.perf_counter() - t0)
            QTest.mousePress(viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, at(vx, vy))
            times = []
            for i in range(frames):
                angle = 2 * np.pi * i / frames
                target = at(vx + 60 * np.sin(angle), vy + 40 * (1 - np.cos(angle)))
                t0 = time.perf_counter()
                QTest.mouseMove(viewport, target)
                viewport.repaint()
                times.append(time.perf_counter() - t0)
            QTest.mouseRelease(viewport, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, target)
            app.processEvents()
            if not ws.outline_item.dragging and document.undo_stack.count() != 2:
                raise RuntimeError("the drag did not end in one undo step")
        finally:
            ws.close_workspace()
            ws.close()
            ws.deleteLater()
            app.processEvents()
    ms = np.asarray(times) * 1e3
    base = np.asarray(baseline) * 1e3
    return {
        "drag_max_frame_ms": round(float(ms.max()), 2),
        "drag_mean_frame_ms": round(float(ms.mean()), 2),
        "drag_p95_frame_ms": round(float(np.percentile(ms, 95)), 2),
        "frames_over_50ms": int((ms > 50).sum()),
        "baseline_repaint_ms": round(float(base.mean()), 2),
        "drag_over_baseline": round(float(ms.mean() / max(base.mean(), 1e-6)), 2),
        "vertices": int(outline.n_points),
        "image": f"{shape[1]}x{shape[0]}",
        "frames": frames,
        "load_average": round(os.getloadavg()[0], 2),
    }


def run(quick: bool = False) -> dict:
    """The drag benchmark (30 frames when ``quick``, else 200)."""
    return measure_drag(frames=30 if quick else 200)


if __name__ == "__main__":
    import json

    print(json.dumps(run(), indent=1))
