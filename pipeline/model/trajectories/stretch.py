"""``stretch:A:B[:loop]``: the insertion moves along the rest line of action
from A to B times the rest length; the origin stays. With ``loop`` it
reaches B at t = 0.5 and comes back to A."""

from __future__ import annotations

import math

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.trajectories.base import (
    Context,
    Field,
    Trajectory,
    TrajectoryState,
    TrajectoryType,
    loop_suffix,
    ramp,
    spec_fields,
    spec_floats,
)

SYNTAX = "stretch:A:B[:loop]"


def stretch_trajectory(
    start: float, stop: float, *, rest_origin: np.ndarray, rest_insertion: np.ndarray, loop: bool = False
) -> Trajectory:
    """The insertion moves along the rest line from ``start`` to ``stop``
    times the rest length (``loop``: at t = 0.5, and back); the origin stays."""
    o, i = np.asarray(rest_origin, float), np.asarray(rest_insertion, float)
    line = i - o
    spec = f"stretch:{start:g}:{stop:g}{loop_suffix(loop)}"
    for name, value in (("A", start), ("B", stop)):
        if not (math.isfinite(value) and value > 0):
            raise MuscleBenchError(
                f"trajectory {spec!r}: expected {name} a positive fraction of the rest length, got {value}"
            )

    def evaluate(t: float) -> TrajectoryState:
        fraction = start + (stop - start) * ramp(t, loop)
        return o.copy(), o + fraction * line, None, None

    return Trajectory("stretch", spec, evaluate)


def _build(context: Context, *, start: float, stop: float, loop: bool) -> Trajectory:
    o, i = context.ends(f"stretch:{start:g}:{stop:g}")
    return stretch_trajectory(float(start), float(stop), rest_origin=o, rest_insertion=i, loop=bool(loop))


def _read(spec: str) -> dict:
    (a, b), loop = spec_fields(spec, "stretch", (2,), SYNTAX)
    return {"start": spec_floats(a, 1, "A", spec)[0], "stop": spec_floats(b, 1, "B", spec)[0], "loop": loop}


TYPE = TrajectoryType(
    name="stretch",
    syntax=SYNTAX,
    summary="the insertion moves along the rest line from A to B times the rest length",
    drives="ends",
    fields=(
        Field("start", "From (x rest length)", "float", 1.0, 0.05, 5.0),
        Field("stop", "To (x rest length)", "float", 0.75, 0.05, 5.0),
        Field("loop", "There and back", "bool", False),
    ),
    build=_build,
    read_spec=_read,
)
