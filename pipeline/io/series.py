"""Time series of meshes for ParaView: a ``.vtp`` per part per frame and a
``.pvd`` index, every file written atomically.

The index lists one ``DataSet`` per frame and part, with ``timestep`` the
frame's time and ``part`` the part's number, and file names relative to the
index so the folder can be moved.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Iterable, Sequence
from xml.sax.saxutils import quoteattr

from pipeline.errors import MuscleBenchError
from pipeline.io.atomic import atomic_write_text
from pipeline.io.meshes import write_vtp
from pipeline.io.staging import staged_folder

if TYPE_CHECKING:
    import pyvista as pv


def safe_stem(name: str) -> str:
    """A file-name stem for ``name``: runs of anything but letters, digits,
    ``-``, ``_`` and ``.`` become ``_`` (``teres minor`` -> ``teres_minor``)."""
    stem = re.sub(r"[^A-Za-z0-9._-]+", "_", name).strip("._")
    if not stem:
        raise MuscleBenchError(f"series: expected a name with letters or digits, got {name!r}")
    return stem


def write_pvd(path: str | Path, entries: Iterable[tuple[float, int, str]]) -> Path:
    """Write a ParaView ``.pvd`` index atomically.

    Parameters
    ----------
    path : path
        The index file.
    entries : iterable of (time, part, file)
        ``file`` relative to the index's folder.
    """
    lines = [
        '<?xml version="1.0"?>',
        '<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">',
        "  <Collection>",
    ]
    for time, part, file in entries:
        lines.append(
            f'    <DataSet timestep="{float(time)!r}" group="" part="{int(part)}" file={quoteattr(str(file))}/>'
        )
    lines += ["  </Collection>", "</VTKFile>", ""]
    return atomic_write_text(path, "\n".join(lines))


def write_series(
    folder: str | Path, stem: str, times: Sequence[float], frames: Iterable[Sequence[tuple[str, pv.PolyData]]]
) -> Path:
    """Write a series: per frame, a ``.vtp`` per named part, and the index.

    Parameters
    ----------
    folder : path
        Created if missing.
    stem : str
        Name of the index (``<stem>.pvd``).
    times : sequence of float
        The time of each frame.
    frames : iterable of sequences of (part name, pyvista.PolyData)
        The parts of each frame, in the same order every frame.

    Returns
    -------
    Path
        The ``.pvd`` index; frames are ``<part>_<frame:04d>.vtp`` beside it.

    The series appears whole or not at all (:func:`pipeline.io.staging.staged_folder`):
    ``folder`` must be new, empty, or hold only a previous series, which the
    new one replaces.
    """
    folder = Path(folder)
    with staged_folder(folder, replaces=(".vtp", ".pvd")) as staging:
        _write_frames(staging, stem, times, frames)
    return folder / f"{safe_stem(stem)}.pvd"


def _write_frames(folder: Path, stem: str, times: Sequence[float], frames) -> Path:
    entries = []
    count = 0
    for k, (time, parts) in enumerate(zip(times, frames)):
        for part, (name, mesh) in enumerate(parts):
            file = f"{safe_stem(name)}_{k:04d}.vtp"
            write_vtp(folder / file, mesh)
            entries.append((time, part, file))
        count += 1
    if count != len(times):
        raise MuscleBenchError(f"series: expected {len(times)} frames, got {count}")
    return write_pvd(folder / f"{safe_stem(stem)}.pvd", entries)
