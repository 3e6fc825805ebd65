"""A keyframe CSV of skeleton coordinates: ``time,COORD1,COORD2,...``
(degrees for rotational coordinates), linearly interpolated, times
normalised to [0, 1]; coordinates not in the file keep their defaults."""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.validate import decode_text, open_regular, read_bytes
from pipeline.model.trajectories.base import Context, Field, Trajectory, TrajectoryType, csv_path_matches

#: Largest trajectory CSV read (a regular file only: see :func:`pipeline.io.validate.read_bytes`).
CSV_MAX_BYTES = 64 * 1024 * 1024


def read_coordinate_csv(path: str | Path) -> tuple[list[str], np.ndarray, np.ndarray]:
    """Read a coordinate keyframe CSV.

    Returns
    -------
    names : list of str
        The coordinate columns, in file order.
    times : (K,) ndarray
        Strictly increasing.
    values : (K, len(names)) ndarray

    Raises
    ------
    FormatError
        With the file and line: unreadable, no ``time`` column or no
        coordinate column, a repeated column, a row of the wrong length, a
        non-number or non-finite value, times not increasing, under two rows.
    """
    path = Path(path)
    text = decode_text(path, read_bytes(path, limit=CSV_MAX_BYTES, what="coordinate CSV"))
    rows = [(n, r) for n, r in enumerate(csv.reader(io.StringIO(text)), start=1) if any(c.strip() for c in r)]
    if not rows:
        raise FormatError(path, 1, "expected a header time,COORD1,COORD2,..., got an empty file")
    line, header = rows[0]
    names = [h.strip() for h in header]
    if not names or names[0].lower() != "time" or len(names) < 2:
        raise FormatError(path, line, f"expected a header time,COORD1,COORD2,..., got {','.join(names)}")
    repeated = sorted({n for n in names if names.count(n) > 1})
    if repeated:
        raise FormatError(path, line, f"expected each column once, got {','.join(repeated)} more than once")
    table: list[list[float]] = []
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise FormatError(path, line, f"expected {len(names)} values, got {len(row)}")
        values = []
        for name, cell in zip(names, row):
            try:
                value = float(cell)
            except ValueError:
                raise FormatError(path, line, f"expected a number in column {name!r}, got {cell.strip()!r}") from None
            if not math.isfinite(value):
                raise FormatError(path, line, f"expected a finite number in column {name!r}, got {cell.strip()!r}")
            values.append(value)
        if table and values[0] <= table[-1][0]:
            raise FormatError(path, line, f"expected a time after {table[-1][0]:g}, got {values[0]:g}")
        table.append(values)
    if len(table) < 2:
        raise FormatError(path, rows[-1][0], f"expected at least 2 keyframe rows, got {len(table)}")
    array = np.array(table, float)
    return names[1:], array[:, 0], array[:, 1:]


def coordinate_keyframe_trajectory(names, times, values, *, spec: str = "coordinate keyframes") -> Trajectory:
    """Coordinates interpolated linearly between keyframes, times normalised to [0, 1]."""
    times, values = np.asarray(times, float), np.asarray(values, float).reshape(len(times), len(names))
    if len(times) < 2 or np.any(np.diff(times) <= 0):
        raise MuscleBenchError(f"trajectory {spec!r}: expected at least 2 strictly increasing times")
    u = (times - times[0]) / (times[-1] - times[0])
    names = list(names)

    def evaluate(t: float) -> dict[str, float]:
        return {n: float(np.interp(t, u, values[:, c])) for c, n in enumerate(names)}

    return Trajectory("coordinates", spec, evaluate, drives="coordinates")


def _build(context: Context, *, path) -> Trajectory:
    if not str(path).strip():
        raise MuscleBenchError("trajectory: expected a coordinate CSV file, got none chosen")
    return coordinate_keyframe_trajectory(*read_coordinate_csv(path), spec=str(path))


def _matches(spec: str) -> bool:
    """A CSV whose header starts with ``time`` and is not the ends' keyframe header."""
    if not csv_path_matches(spec):
        return False
    try:
        with open_regular(spec, what="coordinate CSV", limit=CSV_MAX_BYTES) as f:
            head = f.read(1 << 16).decode("utf-8-sig")
    except (OSError, UnicodeDecodeError, FormatError):
        return False
    first = next((line for line in head.splitlines() if line.strip()), "")
    names = [h.strip().lower() for h in first.split(",")]
    return bool(names) and names[0] == "time" and "ox" not in names


TYPE = TrajectoryType(
    name="coordinates",
    syntax="a coordinate CSV (time,COORD1,COORD2,...)",
    summary="skeleton coordinate keyframes read from a CSV file (needs a model)",
    drives="coordinates",
    fields=(Field("path", "CSV", "file", ""),),
    build=_build,
    read_spec=lambda spec: {"path": spec},
    matches=_matches,
)
