"""``joint:COORD:FROM:TO[:loop]``: one coordinate of a skeleton model goes
from FROM to TO (degrees for a rotational coordinate, the model's length
unit for a translational one); the others keep their default values. With
``loop`` it reaches TO at t = 0.5 and comes back."""

from __future__ import annotations

from pipeline.errors import MuscleBenchError
from pipeline.model.trajectories.base import (
    Context,
    Field,
    Trajectory,
    TrajectoryType,
    finite,
    loop_suffix,
    ramp,
    spec_fields,
    spec_floats,
)

SYNTAX = "joint:COORD:FROM:TO[:loop]"


def joint_trajectory(coordinate: str, start: float, stop: float, *, loop: bool = False) -> Trajectory:
    """Coordinate ``coordinate`` from ``start`` to ``stop`` (``loop``: at t = 0.5, and back).

    Examples
    --------
    >>> joint_trajectory("r_elbow_flex", 0, 130).at(0.5)
    {'r_elbow_flex': 65.0}
    """
    spec = f"joint:{coordinate}:{start:g}:{stop:g}{loop_suffix(loop)}"
    if not str(coordinate).strip():
        raise MuscleBenchError(f"trajectory {spec!r}: expected a coordinate name, got none")
    start, stop = finite(start, "FROM", spec), finite(stop, "TO", spec)

    def evaluate(t: float) -> dict[str, float]:
        return {coordinate: start + (stop - start) * ramp(t, loop)}

    return Trajectory("joint", spec, evaluate, drives="coordinates")


def _build(context: Context, *, coordinate: str, start: float, stop: float, loop: bool) -> Trajectory:
    return joint_trajectory(str(coordinate), float(start), float(stop), loop=bool(loop))


def _read(spec: str) -> dict:
    (name, a, b), loop = spec_fields(spec, "joint", (3,), SYNTAX)
    return {
        "coordinate": name.strip(),
        "start": spec_floats(a, 1, "FROM", spec)[0],
        "stop": spec_floats(b, 1, "TO", spec)[0],
        "loop": loop,
    }


TYPE = TrajectoryType(
    name="joint",
    syntax=SYNTAX,
    summary="a skeleton coordinate from FROM to TO degrees (needs a model)",
    drives="coordinates",
    fields=(
        Field("coordinate", "Coordinate", "coordinate", ""),
        Field("start", "From (deg)", "float", 0.0, -360.0, 360.0),
        Field("stop", "To (deg)", "float", 90.0, -360.0, 360.0),
        Field("loop", "There and back", "bool", False),
    ),
    build=_build,
    read_spec=_read,
)
