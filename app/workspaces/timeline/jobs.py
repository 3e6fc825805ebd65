"""Worker jobs of the timeline: each runs pipeline calls off the GUI thread
and takes ``progress`` and ``cancelled`` from :func:`app.worker.run_task`."""

from __future__ import annotations

import queue
from pathlib import Path

from pipeline.errors import CancelledError
from pipeline.playback.export import FrameWriter
from pipeline.playback.mesh import prepare_scene_mesh
from pipeline.playback.scene import Scene
from widgets.measure_plots import PlotPicture, render_measure_plots


def default_plotted_slices(n_long: int) -> list[int]:
    """Slices plotted when the user names none: origin, middle and insertion."""
    return sorted({0, n_long // 2, n_long - 1})


def plot_measures(
    scene: Scene, muscle: str, slices: list[int] | None, size_px: tuple[int, int], *, progress=None, cancelled=None
) -> PlotPicture:
    """Worker: ``muscle``'s measures over the whole timeline (areas of
    ``slices``, None: the default ones), drawn as a picture of ``size_px``."""
    if slices is None:
        slices = default_plotted_slices(scene.params.long)
    series = scene.muscle_series(muscle, slices=slices)
    if cancelled is not None and cancelled():
        raise CancelledError("plots cancelled")
    return render_measure_plots(
        series["times"],
        title=muscle,
        length_mm=series["length_mm"],
        volume_mm3=series["volume_mm3"],
        muscle_volume_mm3=series["muscle_volume_mm3"],
        areas_mm2={f"slice {k}": series[f"area {k}"] for k in slices},
        skipped=series["skipped"],
        size_px=size_px,
    )


def prepare_drawing(
    scene: Scene,
    index: int,
    muscle: str | None,
    slices: list[int] | None,
    size_px: tuple[int, int],
    *,
    progress,
    cancelled,
):
    """Worker: the scene mesh of ``scene`` at frame ``index`` and, for the
    plots, ``(muscle, picture)`` (None without a muscle)."""
    mesh = prepare_scene_mesh(scene, index, progress=progress, cancelled=cancelled)
    if muscle is None:
        return mesh, None
    return mesh, (muscle, plot_measures(scene, muscle, slices, size_px, cancelled=cancelled))


def write_frames(frames: queue.Queue, writer: FrameWriter, total: int, *, progress, cancelled) -> list[Path]:
    """Worker: write the images put on ``frames`` until ``None``; abort on cancel."""
    try:
        while True:
            image = frames.get()
            if image is None:
                break
            if cancelled():
                raise CancelledError("export cancelled")
            writer.write(image)
            progress("writing frames", writer.count / total)
        if cancelled():
            raise CancelledError("export cancelled")
        return writer.close()
    except BaseException:
        writer.abort()
        raise
