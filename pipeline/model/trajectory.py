"""Dummy origin and insertion trajectories for the muscle model (SPEC 7, 11).

A trajectory maps normalised time t in [0, 1] to an origin, an insertion and
the rotations of the two attachment patches (``None``: the patch follows the
line of action). Three kinds, from a SPEC string:

- ``stretch:A:B``: the insertion moves along the rest line of action from A
  to B times the rest length (at t = 0.5) and back; the origin stays.
- ``flex:PX,PY,PZ:AX,AY,AZ:DEG``: the insertion rotates about the axis A
  through the pivot P from 0 to DEG degrees (at t = 0.5) and back; the
  insertion patch rotates with it.
- a keyframe CSV path: ``time,ox,oy,oz,ix,iy,iz[,orx,ory,orz,irx,iry,irz]``
  (rotations as x-y-z Euler angles in degrees, world axes), linearly
  interpolated (rotations by slerp), times normalised to [0, 1].
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_text

POSITION_COLUMNS = ("time", "ox", "oy", "oz", "ix", "iy", "iz")
ROTATION_COLUMNS = ("orx", "ory", "orz", "irx", "iry", "irz")

#: (origin, insertion, origin_rotation, insertion_rotation); rotations are 3x3 or None.
TrajectoryState = tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]


@dataclass(frozen=True)
class Keyframe:
    """One keyframe: a time (any unit, increasing), origin and insertion
    (mm), and optional patch rotations as x-y-z Euler angles in degrees."""

    time: float
    origin: tuple[float, float, float]
    insertion: tuple[float, float, float]
    origin_euler_deg: tuple[float, float, float] | None = None
    insertion_euler_deg: tuple[float, float, float] | None = None


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A trajectory: ``at(t)`` gives the state at normalised time t in [0, 1].

    Attributes
    ----------
    kind : str
        ``"stretch"``, ``"flex"`` or ``"keyframes"``.
    spec : str
        What it was parsed from.
    """

    kind: str
    spec: str
    _evaluate: Callable[[float], TrajectoryState]

    def at(self, t: float) -> TrajectoryState:
        """Origin, insertion, origin rotation and insertion rotation at ``t``."""
        t = float(t)
        if not (0.0 <= t <= 1.0):
            raise MuscleBenchError(f"trajectory {self.spec!r}: expected a time in [0, 1], got {t}")
        return self._evaluate(t)

    def frames(self, n: int) -> list[tuple[float, TrajectoryState]]:
        """``n`` evenly spaced frames from t = 0 to t = 1 (one frame: t = 0)."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise MuscleBenchError(f"trajectory: expected at least 1 frame, got {n!r}")
        times = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        return [(float(t), self.at(float(t))) for t in times]


def _there_and_back(t: float) -> float:
    """0 at t = 0 and 1, 1 at t = 0.5, linear between."""
    return 1.0 - abs(2.0 * t - 1.0)


def _floats(text: str, count: int, what: str, spec: str) -> np.ndarray:
    parts = text.split(",")
    if len(parts) != count:
        raise MuscleBenchError(f"trajectory {spec!r}: expected {what} as {count} comma-separated numbers, got {text!r}")
    try:
        values = np.array([float(p) for p in parts])
    except ValueError:
        raise MuscleBenchError(f"trajectory {spec!r}: expected {what} as numbers, got {text!r}") from None
    if not np.all(np.isfinite(values)):
        raise MuscleBenchError(f"trajectory {spec!r}: expected finite {what}, got {text!r}")
    return values


def stretch_trajectory(start: float, stop: float, *, rest_origin: np.ndarray, rest_insertion: np.ndarray) -> Trajectory:
    """The insertion moves along the rest line from ``start`` to ``stop``
    times the rest length (t = 0.5) and back; the origin stays."""
    o, i = np.asarray(rest_origin, float), np.asarray(rest_insertion, float)
    line = i - o
    spec = f"stretch:{start}:{stop}"
    for name, value in (("A", start), ("B", stop)):
        if not (math.isfinite(value) and value > 0):
            raise MuscleBenchError(
                f"trajectory {spec!r}: expected {name} a positive fraction of the rest length, got {value}"
            )

    def evaluate(t: float) -> TrajectoryState:
        fraction = start + (stop - start) * _there_and_back(t)
        return o.copy(), o + fraction * line, None, None

    return Trajectory("stretch", spec, evaluate)


def flex_trajectory(
    pivot: np.ndarray, axis: np.ndarray, degrees: float, *, rest_origin: np.ndarray, rest_insertion: np.ndarray
) -> Trajectory:
    """The insertion rotates about ``axis`` through ``pivot`` from 0 to
    ``degrees`` (t = 0.5) and back; its patch rotates with it."""
    p, a = np.asarray(pivot, float), np.asarray(axis, float)
    o, i = np.asarray(rest_origin, float), np.asarray(rest_insertion, float)
    spec = f"flex:{','.join(map(str, p))}:{','.join(map(str, a))}:{degrees}"
    norm = np.linalg.norm(a)
    if not norm > 1e-12:
        raise MuscleBenchError(f"trajectory {spec!r}: expected a non-zero joint axis, got {a.tolist()}")
    unit = a / norm

    def evaluate(t: float) -> TrajectoryState:
        rotation = Rotation.from_rotvec(unit * math.radians(degrees * _there_and_back(t))).as_matrix()
        return o.copy(), p + rotation @ (i - p), None, rotation

    return Trajectory("flex", spec, evaluate)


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
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise FormatError(path, None, f"expected a readable UTF-8 keyframe CSV, got {exc}") from exc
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


def parse_trajectory(spec: str, *, rest_origin: np.ndarray, rest_insertion: np.ndarray) -> Trajectory:
    """A trajectory from its SPEC string (see the module docstring).

    Parameters
    ----------
    spec : str
        ``stretch:A:B``, ``flex:PX,PY,PZ:AX,AY,AZ:DEG`` or a CSV path.
    rest_origin, rest_insertion : (3,) array_like
        The muscle's rest ends (stretch and flex are relative to them).

    Raises
    ------
    MuscleBenchError
        A malformed spec (naming it); :class:`FormatError` for a bad CSV.

    Examples
    --------
    >>> tr = parse_trajectory("stretch:1:1.5", rest_origin=[0, 0, 0], rest_insertion=[0, 0, -100])
    >>> tr.at(0.5)[1].tolist()
    [0.0, 0.0, -150.0]
    """
    if spec.startswith("stretch:"):
        parts = spec.split(":")
        if len(parts) != 3:
            raise MuscleBenchError(f"trajectory {spec!r}: expected stretch:A:B, got {len(parts) - 1} fields")
        a, b = _floats(parts[1], 1, "A", spec)[0], _floats(parts[2], 1, "B", spec)[0]
        return stretch_trajectory(a, b, rest_origin=rest_origin, rest_insertion=rest_insertion)
    if spec.startswith("flex:"):
        parts = spec.split(":")
        if len(parts) != 4:
            raise MuscleBenchError(
                f"trajectory {spec!r}: expected flex:PX,PY,PZ:AX,AY,AZ:DEG, got {len(parts) - 1} fields"
            )
        pivot = _floats(parts[1], 3, "the pivot", spec)
        axis = _floats(parts[2], 3, "the axis", spec)
        degrees = _floats(parts[3], 1, "the angle in degrees", spec)[0]
        return flex_trajectory(pivot, axis, degrees, rest_origin=rest_origin, rest_insertion=rest_insertion)
    path = Path(spec)
    if path.suffix.lower() == ".csv" or path.exists():
        return keyframe_trajectory(read_keyframes_csv(path), spec=spec)
    raise MuscleBenchError(
        f"trajectory: expected stretch:A:B, flex:PX,PY,PZ:AX,AY,AZ:DEG or a keyframe CSV, got {spec!r}"
    )
