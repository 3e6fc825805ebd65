"""What every trajectory type builds on: the :class:`Trajectory`, the
:class:`TrajectoryType` a registry entry is, and the SPEC-string helpers
the type modules share (see :mod:`pipeline.model.trajectory`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from pipeline.errors import MuscleBenchError

#: (origin, insertion, origin_rotation, insertion_rotation); rotations are 3x3 or None.
TrajectoryState = tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]

#: What a trajectory drives.
DRIVES = ("ends", "coordinates")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A trajectory: ``at(t)`` gives the state at normalised time t in [0, 1].

    Attributes
    ----------
    kind : str
        The registry name of its type (``"stretch"``, ``"joint"`` ...).
    spec : str
        Its SPEC string, for labels and reports.
    drives : {"ends", "coordinates"}
        Ends: ``at`` gives a :data:`TrajectoryState`. Coordinates: ``at``
        gives ``{coordinate: value}`` (degrees for rotational coordinates).
    """

    kind: str
    spec: str
    _evaluate: Callable[[float], Any]
    drives: str = "ends"

    def at(self, t: float):
        """The state at ``t``."""
        t = float(t)
        if not (0.0 <= t <= 1.0):
            raise MuscleBenchError(f"trajectory {self.spec!r}: expected a time in [0, 1], got {t}")
        return self._evaluate(t)

    def frames(self, n: int) -> list[tuple[float, Any]]:
        """``n`` evenly spaced frames from t = 0 to t = 1 (one frame: t = 0)."""
        if not isinstance(n, (int, np.integer)) or n < 1:
            raise MuscleBenchError(f"trajectory: expected at least 1 frame, got {n!r}")
        times = np.linspace(0.0, 1.0, n) if n > 1 else np.zeros(1)
        return [(float(t), self.at(float(t))) for t in times]


@dataclass(frozen=True)
class Field:
    """One value a trajectory type takes, as a form shows it.

    Attributes
    ----------
    name : str
        Keyword of the type's builder.
    label : str
        What a form calls it.
    kind : {"float", "vec3", "bool", "file", "coordinate"}
        ``coordinate``: the name of one of the skeleton's coordinates.
    default : object
        The form's starting value.
    minimum, maximum : float, optional
        Bounds of a ``float`` field in a form.
    """

    name: str
    label: str
    kind: str
    default: Any
    minimum: float | None = None
    maximum: float | None = None


@dataclass(frozen=True)
class Context:
    """What a trajectory may be relative to: the muscle's rest ends (mm)."""

    rest_origin: np.ndarray | None = None
    rest_insertion: np.ndarray | None = None

    def ends(self, spec: str) -> tuple[np.ndarray, np.ndarray]:
        if self.rest_origin is None or self.rest_insertion is None:
            raise MuscleBenchError(f"trajectory {spec!r}: expected a muscle's rest origin and insertion, got none")
        return np.asarray(self.rest_origin, float), np.asarray(self.rest_insertion, float)


@dataclass(frozen=True)
class TrajectoryType:
    """One kind of trajectory in the registry.

    Attributes
    ----------
    name : str
        Registry key, also the SPEC prefix of string kinds.
    syntax : str
        The SPEC form shown in help (``stretch:A:B[:loop]``).
    summary : str
        One line for help texts and tooltips.
    drives : {"ends", "coordinates"}
    fields : tuple of Field
        What :attr:`build` takes as keywords.
    build : callable
        ``build(context, **values) -> Trajectory``.
    read_spec : callable
        ``read_spec(spec) -> values``: the field values of a SPEC string
        (raising :class:`MuscleBenchError` naming what is wrong).
    matches : callable
        ``matches(spec) -> bool``: whether a SPEC string is of this kind.
    """

    name: str
    syntax: str
    summary: str
    drives: str
    fields: tuple[Field, ...]
    build: Callable[..., Trajectory]
    read_spec: Callable[[str], dict]
    matches: Callable[[str], bool] = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.drives not in DRIVES:
            raise ValueError(f"trajectory type {self.name!r}: drives must be one of {DRIVES}")
        if self.matches is None:
            object.__setattr__(self, "matches", lambda spec, p=f"{self.name}:": spec.startswith(p))

    def defaults(self) -> dict:
        """The fields' default values."""
        return {f.name: f.default for f in self.fields}


# ---------------------------------------------------------------------------
# Helpers shared by the type modules


def ramp(t: float, loop: bool) -> float:
    """Progress from the start to the end value at ``t``: ``t``, or with
    ``loop`` 0 at t = 0 and 1, 1 at t = 0.5, linear between."""
    return 1.0 - abs(2.0 * t - 1.0) if loop else t


def spec_fields(spec: str, name: str, counts: tuple[int, ...], syntax: str) -> tuple[list[str], bool]:
    """Split ``name:F1:F2...[:loop]`` into its fields and the loop flag,
    checking the number of fields is one of ``counts``."""
    parts = spec.split(":")[1:]
    loop = bool(parts) and parts[-1].strip().lower() == "loop"
    if loop:
        parts = parts[:-1]
    if len(parts) not in counts:
        raise MuscleBenchError(f"trajectory {spec!r}: expected {syntax}, got {len(parts)} fields")
    return parts, loop


def spec_floats(text: str, count: int, what: str, spec: str) -> np.ndarray:
    """``count`` finite comma-separated numbers from ``text`` (a SPEC field)."""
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


def loop_suffix(loop: bool) -> str:
    return ":loop" if loop else ""


def finite(value: float, what: str, spec: str) -> float:
    value = float(value)
    if not math.isfinite(value):
        raise MuscleBenchError(f"trajectory {spec!r}: expected a finite {what}, got {value}")
    return value


def csv_path_matches(spec: str) -> bool:
    path = Path(spec)
    return path.suffix.lower() == ".csv" or (":" not in spec and path.exists())
