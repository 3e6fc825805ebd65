"""A keyframe CSV of the ends: ``time,ox,oy,oz,ix,iy,iz`` and optionally
``orx,ory,orz,irx,iry,irz`` (patch rotations as x-y-z Euler angles in
degrees, world axes), linearly interpolated (rotations by slerp), times
normalised to [0, 1]."""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_text
from pipeline.io.validate import decode_text, read_bytes
from pipeline.model.trajectories.base import (
    Context,
    Field,
    Trajectory,
    TrajectoryState,
    TrajectoryType,
    csv_path_matches,
)

#: Largest trajectory CSV read (a regular file only: see :func:`pipeline.io.validate.read_bytes`).
CSV_MAX_BYTES = 64 * 1024 * 1024

POSITION_COLUMNS = ("time", "ox", "oy", "oz", "ix", "iy", "iz")
ROTATION_COLUMNS = ("orx", "ory", "orz", "irx", "iry", "irz")


@dataclass(frozen=True)
class Keyframe:
    """One keyframe: a time (any unit, increasing), origin and insertion
    (mm), and optional patch rotations as x-y-z Euler angles in degrees."""

    time: float
    origin: tuple[float, float, float]
    insertion: tuple[float, float, float]
    origin_euler_deg: tuple[float, float, float] | None = None
    insertion_euler_deg: tuple[float, float, float] | None = None


def keyframe_trajectory(keyframes: list[Keyframe], *, spec: str = "keyframes") -> Trajectory:
    """Linear interpolation between keyframes (slerp for rotations), times
    normalised to [0, 1]. Keyframes without rotations give ``None``."""
    if len(keyframes) < 2:
        raise MuscleBenchError(f"trajectory {spec!r}: expected at least 2 keyframes, got {len(keyframes)}")
    times = np.array([k.time for k in keyframes], float)
    if np.any(np.diff(times) <= 0):
        raise MuscleBenchError(
            f"trajectory {spec!r}: expected strictly increasing keyframe times, got {times.tolist()}"
        )
    u = (times - times[0]) / (times[-1] - times[0])
    origins = np.array([k.origin for k in keyframes], float)
    insertions = np.array([k.insertion for k in keyframes], float)
    has_rotations = keyframes[0].origin_euler_deg is not None
    if any(
        (k.origin_euler_deg is not None) != has_rotations or (k.insertion_euler_deg is not None) != has_rotations
        for k in keyframes
    ):
        raise MuscleBenchError(f"trajectory {spec!r}: expected rotations on every keyframe or on none")
    slerps = None
    if has_rotations:
        slerps = [
            Slerp(u, Rotation.from_euler("xyz", [getattr(k, attr) for k in keyframes], degrees=True))
            for attr in ("origin_euler_deg", "insertion_euler_deg")
        ]

    def evaluate(t: float) -> TrajectoryState:
        o = np.array([np.interp(t, u, origins[:, c]) for c in range(3)])
        i = np.array([np.interp(t, u, insertions[:, c]) for c in range(3)])
        if slerps is None:
            return o, i, None, None
        return o, i, slerps[0]([t]).as_matrix()[0], slerps[1]([t]).as_matrix()[0]

    return Trajectory("keyframes", spec, evaluate)


def read_keyframes_csv(path: str | Path) -> list[Keyframe]:
    """Read keyframes from a CSV file (header ``time,ox,oy,oz,ix,iy,iz``
    and optionally all six of ``orx,ory,orz,irx,iry,irz``).

    Raises
    ------
    FormatError
        With the file and line: an unreadable file, missing columns, a row
        of the wrong length, a non-number or non-finite value, times not
        strictly increasing, fewer than two rows.
    """
    path = Path(path)
    text = decode_text(path, read_bytes(path, limit=CSV_MAX_BYTES, what="keyframe CSV"))
    rows = [
        (n, row) for n, row in enumerate(csv.reader(io.StringIO(text)), start=1) if any(cell.strip() for cell in row)
    ]
    if not rows:
        raise FormatError(path, 1, f"expected a header {','.join(POSITION_COLUMNS)}, got an empty file")
    header_line, header = rows[0]
    names = [h.strip().lower() for h in header]
    missing = [c for c in POSITION_COLUMNS if c not in names]
    if missing:
        raise FormatError(
            path,
            header_line,
            f"expected columns {','.join(POSITION_COLUMNS)}, got {','.join(names)} (missing {','.join(missing)})",
        )
    present = [c for c in ROTATION_COLUMNS if c in names]
    if present and len(present) != len(ROTATION_COLUMNS):
        absent = [c for c in ROTATION_COLUMNS if c not in names]
        raise FormatError(
            path,
            header_line,
            f"expected all rotation columns {','.join(ROTATION_COLUMNS)} or none, got no {','.join(absent)}",
        )
    index = {name: names.index(name) for name in POSITION_COLUMNS + tuple(present)}
    keyframes: list[Keyframe] = []
    previous = None
    for line, row in rows[1:]:
        if len(row) != len(names):
            raise FormatError(path, line, f"expected {len(names)} values, got {len(row)}")
        values = {}
        for name, col in index.items():
            cell = row[col].strip()
            try:
                value = float(cell)
            except ValueError:
                raise FormatError(path, line, f"expected a number in column {name!r}, got {cell!r}") from None
            if not math.isfinite(value):
                raise FormatError(path, line, f"expected a finite number in column {name!r}, got {cell!r}")
            values[name] = value
        if previous is not None and values["time"] <= previous:
            raise FormatError(path, line, f"expected a time after {previous:g}, got {values['time']:g}")
        previous = values["time"]
        keyframes.append(
            Keyframe(
                time=values["time"],
                origin=(values["ox"], values["oy"], values["oz"]),
                insertion=(values["ix"], values["iy"], values["iz"]),
                origin_euler_deg=(values["orx"], values["ory"], values["orz"]) if present else None,
                insertion_euler_deg=(values["irx"], values["iry"], values["irz"]) if present else None,
            )
        )
    if len(keyframes) < 2:
        raise FormatError(path, rows[-1][0], f"expected at least 2 keyframe rows, got {len(keyframes)}")
    return keyframes


def write_keyframes_csv(path: str | Path, keyframes: list[Keyframe]) -> Path:
    """Write keyframes as CSV atomically; rotation columns are written when
    the keyframes have rotations. :func:`read_keyframes_csv` reads it back."""
    if not keyframes:
        raise MuscleBenchError("keyframes: expected at least 1 keyframe to write, got none")
    with_rotations = keyframes[0].origin_euler_deg is not None
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(POSITION_COLUMNS + (ROTATION_COLUMNS if with_rotations else ()))
    for k in keyframes:
        row = [k.time, *k.origin, *k.insertion]
        if with_rotations:
            if k.origin_euler_deg is None or k.insertion_euler_deg is None:
                raise MuscleBenchError(f"keyframes: expected rotations on every keyframe, got none at time {k.time}")
            row += [*k.origin_euler_deg, *k.insertion_euler_deg]
        writer.writerow([repr(float(v)) for v in row])
    return atomic_write_text(path, out.getvalue())


def _build(context: Context, *, path) -> Trajectory:
    if not str(path).strip():
        raise MuscleBenchError("trajectory: expected a keyframe CSV file, got none chosen")
    return keyframe_trajectory(read_keyframes_csv(path), spec=str(path))


TYPE = TrajectoryType(
    name="keyframes",
    syntax="a keyframe CSV (time,ox,oy,oz,ix,iy,iz[,orx,ory,orz,irx,iry,irz])",
    summary="origin and insertion keyframes read from a CSV file",
    drives="ends",
    fields=(Field("path", "CSV", "file", ""),),
    build=_build,
    read_spec=lambda spec: {"path": spec},
    matches=csv_path_matches,
)
