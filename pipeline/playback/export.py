"""Exports of a :class:`~pipeline.playback.scene.Scene`: the per-frame
measures table and CSV, the ``.vtp`` series, and rendered frames as PNGs or
a movie.

They run in a worker, so each takes progress and cancelled callbacks; they
are kept apart from the frame loop, which the live view uses alone.
"""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path
from typing import TYPE_CHECKING, Generator, Iterator, cast

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.atomic import atomic_write_bytes, atomic_write_text, temporary_path
from pipeline.io.series import write_series
from pipeline.model.measures import measure_stack
from pipeline.model.pose import PoseStack
from pipeline.playback.mesh import SceneMesh, _check_cancel

if TYPE_CHECKING:
    from pipeline.playback.scene import CancelledFn, Frame, ProgressFn, Scene

#: Columns of the per-frame measures CSV.
MEASURE_COLUMNS = (
    "frame",
    "time_s",
    "muscle",
    "length_mm",
    "chord_mm",
    "volume_mm3",
    "muscle_volume_mm3",
    "skipped",
)


def measures_table(
    scene: Scene, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> list[dict]:
    """Per frame and chosen muscle: length, volumes, and whether the frame was skipped."""
    rows: list[dict] = []
    f = scene.params.frames
    for i in range(f):
        _check_cancel(cancelled)
        frame = scene.frame(i)
        if frame.skipped:
            rows.extend(
                {
                    "frame": i,
                    "time_s": frame.time_s,
                    "muscle": n,
                    "length_mm": float("nan"),
                    "chord_mm": float(scene.end_paths(n).lengths[i]),
                    "volume_mm3": float("nan"),
                    "muscle_volume_mm3": float("nan"),
                    "skipped": 1,
                }
                for n in scene.chosen
            )
        else:
            for m in measure_stack(cast(PoseStack, frame.poses)):
                rows.append({"frame": i, "time_s": frame.time_s, "muscle": m.name, **m.as_dict(), "skipped": 0})
        if progress is not None:
            progress("measuring frames", (i + 1) / f)
    return rows


def export_measures_csv(
    scene: Scene, path: str | Path, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> Path:
    """Write the measures of every frame and chosen muscle as CSV (atomic).

    Columns :data:`MEASURE_COLUMNS`; one row per frame and muscle; skipped
    frames have empty volumes and ``skipped`` 1.
    """
    rows = measures_table(scene, progress=progress, cancelled=cancelled)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(MEASURE_COLUMNS)
    for r in rows:
        writer.writerow(
            [r["frame"], f"{r['time_s']:.6f}", r["muscle"]]
            + ["" if np.isnan(r[k]) else f"{r[k]:.6f}" for k in MEASURE_COLUMNS[3:7]]
            + [r["skipped"]]
        )
    return atomic_write_text(path, buf.getvalue())


def export_vtp_series(
    scene: Scene,
    folder: str | Path,
    *,
    stem: str = "muscles",
    progress: ProgressFn | None = None,
    cancelled: CancelledFn | None = None,
) -> Path:
    """Write every frame's merged surface as ``.vtp`` and a ``.pvd`` index for ParaView.

    One part per frame, ``<stem>_<frame:04d>.vtp``, at the frame's time in
    seconds, with point data ``Normals``, ``tendon``, ``RGB`` and ``muscle``
    (the index of the muscle among the chosen ones). A skipped frame repeats
    the previous surface, so the series has one step per frame. The index
    is written last: a cancelled export leaves no ``.pvd``.

    Returns
    -------
    Path
        The ``.pvd`` index.
    """
    return write_series(folder, stem, list(scene.times), _frame_meshes(scene, stem, progress, cancelled))


def play_frames(scene: Scene, *, what: str, cancelled: CancelledFn | None = None) -> tuple[SceneMesh, Iterator[Frame]]:
    """A scene mesh and every frame of ``scene`` in order, for exports.

    The mesh starts at the first frame the model can pose; each frame is
    drawn into it as the iterator yields it (a skipped frame leaves the
    last drawing), posed into the arrays of the frame before (so a yielded
    frame's poses are only valid until the next one). ``what`` names the
    export in the error raised when every frame is skipped; ``cancelled``
    is checked before each frame.
    """
    skipped = scene.skipped_frames()
    if skipped.all():
        raise MuscleBenchError(f"{what}: expected at least one frame the model can pose, got every frame skipped")
    first = scene.frame(int(np.argmin(skipped)))
    mesh = SceneMesh(cast(PoseStack, first.poses))

    def frames() -> Iterator[Frame]:
        poses = first.poses
        for i in range(scene.params.frames):
            _check_cancel(cancelled)
            frame = scene.frame(i, out=poses)
            if frame.poses is not None:
                mesh.update(frame.poses)
                poses = frame.poses
            yield frame

    return mesh, frames()


def _frame_meshes(scene: Scene, stem: str, progress: ProgressFn | None, cancelled: CancelledFn | None):
    """Yield each frame's parts for :func:`pipeline.io.series.write_series`."""
    mesh, frames = play_frames(scene, what="series", cancelled=cancelled)
    f = scene.params.frames
    for i, _ in enumerate(frames):
        yield [(stem, mesh.surface.copy(deep=True))]
        if progress is not None:
            progress("writing the .vtp series", (i + 1) / f)


class FrameWriter:
    """Writes rendered frames as numbered PNGs or as an MP4 movie.

    PNG frames are written one by one, each atomically. A movie is encoded
    by imageio-ffmpeg (which ships its own ffmpeg) into a temporary file
    beside the target and renamed on :meth:`close`; :meth:`abort` removes it.

    Parameters
    ----------
    target : str or Path
        A folder for PNG frames, or a ``.mp4`` file.
    fps : float
        Movie frame rate.
    stem : str
        PNG file names: ``<stem>_0000.png``.
    """

    def __init__(self, target: str | Path, *, fps: float = 30.0, stem: str = "frame"):
        self.target = Path(target)
        self.movie = self.target.suffix.lower() == ".mp4"
        self.fps = float(fps)
        self.stem = stem
        self.files: list[Path] = []
        self.count = 0
        self._writer: Generator[None, np.ndarray | None, None] | None = None
        self._tmp: Path | None = None
        if not self.movie:
            self.target.mkdir(parents=True, exist_ok=True)

    def write(self, image: np.ndarray) -> None:
        """Append one ``(H, W, 3) uint8`` frame."""
        image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
        if self.movie:
            if self._writer is None:
                import imageio_ffmpeg

                self._tmp = temporary_path(self.target)
                h, w = image.shape[:2]
                self._size = (w - w % 2, h - h % 2)
                self._writer = imageio_ffmpeg.write_frames(
                    str(self._tmp),
                    self._size,
                    fps=self.fps,
                    codec="libx264",
                    pix_fmt_out="yuv420p",
                    output_params=["-f", "mp4"],
                    macro_block_size=1,
                    ffmpeg_log_level="error",
                )
                self._writer.send(None)
            w, h = self._size
            self._writer.send(np.ascontiguousarray(image[:h, :w]))
        else:
            from PIL import Image

            buf = io.BytesIO()
            Image.fromarray(image).save(buf, format="PNG", compress_level=1)
            path = self.target / f"{self.stem}_{self.count:04d}.png"
            atomic_write_bytes(path, buf.getvalue())
            self.files.append(path)
        self.count += 1

    def close(self) -> list[Path]:
        """Finish; returns the files written."""
        if self.movie and self._writer is not None:
            self._writer.close()
            self._writer = None
            os.replace(cast(Path, self._tmp), self.target)
            self.files = [self.target]
        return list(self.files)

    def abort(self) -> None:
        """Stop and remove a half-written movie (PNGs already written stay)."""
        if self._writer is not None:
            try:
                self._writer.close()
            finally:
                self._writer = None
        if self._tmp is not None and self._tmp.exists():
            self._tmp.unlink()
