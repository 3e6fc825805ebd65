"""``flex:PX,PY,PZ:AX,AY,AZ:DEG[:loop]``: the insertion rotates about the
axis A through the pivot P from 0 to DEG degrees, its patch with it (with
``loop``: DEG at t = 0.5, and back)."""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial.transform import Rotation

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

SYNTAX = "flex:PX,PY,PZ:AX,AY,AZ:DEG[:loop]"


def flex_trajectory(
    pivot: np.ndarray,
    axis: np.ndarray,
    degrees: float,
    *,
    rest_origin: np.ndarray,
    rest_insertion: np.ndarray,
    loop: bool = False,
) -> Trajectory:
    """The insertion rotates about ``axis`` through ``pivot`` from 0 to
    ``degrees`` (``loop``: at t = 0.5, and back); its patch rotates with it."""
    p, a = np.asarray(pivot, float), np.asarray(axis, float)
    o, i = np.asarray(rest_origin, float), np.asarray(rest_insertion, float)
    spec = f"flex:{','.join(f'{v:g}' for v in p)}:{','.join(f'{v:g}' for v in a)}:{degrees:g}{loop_suffix(loop)}"
    norm = np.linalg.norm(a)
    if not norm > 1e-12:
        raise MuscleBenchError(f"trajectory {spec!r}: expected a non-zero joint axis, got {a.tolist()}")
    if not math.isfinite(degrees):
        raise MuscleBenchError(f"trajectory {spec!r}: expected a finite angle, got {degrees}")
    unit = a / norm

    def evaluate(t: float) -> TrajectoryState:
        rotation = Rotation.from_rotvec(unit * math.radians(degrees * ramp(t, loop))).as_matrix()
        return o.copy(), p + rotation @ (i - p), None, rotation

    return Trajectory("flex", spec, evaluate)


def _build(context: Context, *, pivot, axis, degrees: float, loop: bool) -> Trajectory:
    o, i = context.ends("flex")
    return flex_trajectory(
        np.asarray(pivot, float), np.asarray(axis, float), float(degrees), rest_origin=o, rest_insertion=i, loop=loop
    )


def _read(spec: str) -> dict:
    (p, a, d), loop = spec_fields(spec, "flex", (3,), SYNTAX)
    return {
        "pivot": spec_floats(p, 3, "the pivot", spec),
        "axis": spec_floats(a, 3, "the axis", spec),
        "degrees": spec_floats(d, 1, "the angle in degrees", spec)[0],
        "loop": loop,
    }


TYPE = TrajectoryType(
    name="flex",
    syntax=SYNTAX,
    summary="the insertion rotates about an axis through a pivot from 0 to DEG degrees",
    drives="ends",
    fields=(
        Field("pivot", "Pivot (mm)", "vec3", (0.0, 0.0, 0.0)),
        Field("axis", "Axis", "vec3", (1.0, 0.0, 0.0)),
        Field("degrees", "Angle (deg)", "float", 60.0, -360.0, 360.0),
        Field("loop", "There and back", "bool", False),
    ),
    build=_build,
    read_spec=_read,
)
