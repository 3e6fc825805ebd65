"""A study's ``.points`` library at a glance: each muscle's planes, length
and volume, and the library posed at a stretch for a preview.

The volume is the rest model's: the closed surface the thesis' model builds
from the planes (:func:`pipeline.model.measures.measure`), the figure a
stretch keeps constant.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.points import PointsMuscle, read_library
from pipeline.model.measures import Measures, measure_stack
from pipeline.model.pose import PoseStack, pose_stack, stack_wireframes
from pipeline.model.wireframe import build_wireframe


@dataclass(frozen=True)
class LibraryEntry:
    """One ``.points`` file of a library.

    Attributes
    ----------
    name : str
    path : Path
    planes : int
    length_mm : float
        Along the planes' centroids, origin to insertion (as ``points info``).
    volume_mm3 : float
        Inside the rest model's closed surface.
    muscle_volume_mm3 : float
        The rest model's volume less its tendon part.
    tendon_fraction : float
        The mean tendon value of the planes.
    """

    name: str
    path: Path
    planes: int
    length_mm: float
    volume_mm3: float
    muscle_volume_mm3: float
    tendon_fraction: float


@dataclass(frozen=True)
class Library:
    """The muscles of a folder of ``.points`` files, the files that did not read, and each muscle's summary."""

    muscles: list[PointsMuscle]
    entries: list[LibraryEntry]
    errors: list[FormatError]


def summarise_library(folder: str | Path, *, lat: int = 20, long: int = 20) -> Library:
    """Read every ``.points`` file of ``folder`` and measure each muscle's rest model.

    A folder that does not exist is an empty library (a study before its
    first export). A file that does not read is listed in ``errors``; the
    others are still summarised.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return Library([], [], [])
    muscles, errors = read_library(folder)
    if not muscles:
        return Library([], [], errors)
    wireframes = [build_wireframe(m, lat=lat, long=long) for m in muscles]
    measures = rest_measures(wireframes)
    entries = [
        LibraryEntry(
            name=m.name,
            path=folder / f"{m.name}.points",
            planes=len(m.planes),
            length_mm=float(m.length_mm),
            volume_mm3=float(me.volume_mm3),
            muscle_volume_mm3=float(me.muscle_volume_mm3),
            tendon_fraction=float(np.mean([p.tendon for p in m.planes])),
        )
        for m, me in zip(muscles, measures)
    ]
    return Library(muscles, entries, errors)


def rest_measures(wireframes) -> list[Measures]:
    """The measures of each wireframe posed at its rest origin and insertion."""
    return measure_stack(pose_library(wireframes, stretch=1.0))


def pose_library(wireframes, *, stretch: float = 1.0, mode: str = "default") -> PoseStack:
    """Pose every wireframe with its insertion moved along its rest line to ``stretch`` times its rest length.

    Raises
    ------
    MuscleBenchError
        A stretch that is not a positive, finite number.
    """
    if not np.isfinite(stretch) or stretch <= 0:
        raise MuscleBenchError(f"stretch: expected a positive number of rest lengths, got {stretch}")
    stack = stack_wireframes(list(wireframes))
    origins = np.array([w.origin for w in stack.wireframes])
    insertions = np.array([w.origin + stretch * (w.insertion - w.origin) for w in stack.wireframes])
    return pose_stack(stack, origins, insertions, mode=mode)
