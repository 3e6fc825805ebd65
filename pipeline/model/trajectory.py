"""Trajectories of the muscle model and their registry.

A trajectory maps normalised time t in [0, 1] to a state. Trajectories that
drive the *ends* give an origin, an insertion and the rotations of the two
attachment patches (``None``: the patch follows the line of action);
trajectories that drive *coordinates* give the values of a skeleton's
coordinates (degrees for rotational ones), which a skeleton model turns into
muscle paths (:mod:`pipeline.skeleton`).

Each kind of trajectory is one :class:`TrajectoryType` in :data:`REGISTRY`,
defined in its own module under :mod:`pipeline.model.trajectories`: its
fields (what a form shows), how it reads its SPEC string, and how it builds
the trajectory from field values. The CLI help (:func:`spec_help`), the
timeline's form and :func:`parse_trajectory` all read the registry, so a new
kind is one module and one :func:`register` call. The built-in kinds:

- ``stretch:A:B[:loop]``: the insertion moves along the rest line of action
  from A to B times the rest length (``loop``: to B at t = 0.5 and back).
- ``flex:PX,PY,PZ:AX,AY,AZ:DEG[:loop]``: the insertion rotates about the
  axis A through the pivot P from 0 to DEG degrees (``loop``: and back).
- ``joint:COORD:FROM:TO[:loop]``: a skeleton coordinate from FROM to TO
  degrees (``loop``: and back); the other coordinates keep their defaults.
- a keyframe CSV of ends: ``time,ox,oy,oz,ix,iy,iz[,orx,...,irz]``.
- a keyframe CSV of coordinates: ``time,COORD1,COORD2,...``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.trajectories import coordinates, flex, joint, keyframes, stretch
from pipeline.model.trajectories.base import (
    DRIVES,
    Context,
    Field,
    Trajectory,
    TrajectoryState,
    TrajectoryType,
)

#: The trajectory types by name, in matching order.
REGISTRY: dict[str, TrajectoryType] = {}


def register(kind: TrajectoryType) -> TrajectoryType:
    """Add a trajectory type to :data:`REGISTRY` (replacing one of the same name)."""
    REGISTRY[kind.name] = kind
    return kind


def trajectory_types(drives: str | None = None) -> list[TrajectoryType]:
    """The registered types (those driving ``drives``, when given)."""
    return [k for k in REGISTRY.values() if drives is None or k.drives == drives]


def spec_help(drives: str | None = None) -> str:
    """The SPEC forms of the registered types, for a CLI help text."""
    return ", ".join(k.syntax for k in trajectory_types(drives))


def type_of(spec: str) -> TrajectoryType:
    """The registered type a SPEC string is of."""
    for kind in REGISTRY.values():
        if kind.matches(spec):
            return kind
    raise MuscleBenchError(f"trajectory: expected {' or '.join(k.syntax for k in REGISTRY.values())}, got {spec!r}")


def build_trajectory(
    name: str,
    values: Mapping[str, Any] | None = None,
    *,
    rest_origin: np.ndarray | None = None,
    rest_insertion: np.ndarray | None = None,
) -> Trajectory:
    """A trajectory of registered type ``name`` from field values (a form's).

    Missing values take the fields' defaults; unknown ones are an error.
    """
    if name not in REGISTRY:
        raise MuscleBenchError(f"trajectory: expected a type among {sorted(REGISTRY)}, got {name!r}")
    kind = REGISTRY[name]
    values = dict(values or {})
    unknown = sorted(set(values) - {f.name for f in kind.fields})
    if unknown:
        raise MuscleBenchError(f"trajectory {name!r}: expected fields {[f.name for f in kind.fields]}, got {unknown}")
    return kind.build(Context(rest_origin, rest_insertion), **{**kind.defaults(), **values})


@dataclass(frozen=True, eq=False)
class TrajectoryChoice:
    """A registered type and its field values, as a form gives them: built
    for each muscle about its own rest ends (:meth:`build`), with no SPEC
    string in between.

    Attributes
    ----------
    kind : str
    values : dict
    """

    kind: str
    values: dict

    def build(self, *, rest_origin=None, rest_insertion=None) -> Trajectory:
        return build_trajectory(self.kind, self.values, rest_origin=rest_origin, rest_insertion=rest_insertion)

    @property
    def drives(self) -> str:
        return REGISTRY[self.kind].drives

    @property
    def spec(self) -> str:
        """The SPEC string it would be written as (for labels)."""
        return self.build(rest_origin=np.zeros(3), rest_insertion=np.array([0.0, 0.0, -1.0])).spec


def parse_trajectory(
    spec: str,
    *,
    rest_origin: np.ndarray | None = None,
    rest_insertion: np.ndarray | None = None,
    drives: str | None = "ends",
) -> Trajectory:
    """A trajectory from its SPEC string (see the module docstring).

    Parameters
    ----------
    spec : str
        A SPEC string of one of the registered types.
    rest_origin, rest_insertion : (3,) array_like, optional
        The muscle's rest ends (stretch and flex are relative to them).
    drives : {"ends", "coordinates", None}
        What the caller can play; a trajectory driving something else is an
        error naming what it needs. None: any.

    Raises
    ------
    MuscleBenchError
        A malformed spec (naming it); :class:`FormatError` for a bad CSV.

    Examples
    --------
    >>> tr = parse_trajectory("stretch:1:1.5", rest_origin=[0, 0, 0], rest_insertion=[0, 0, -100])
    >>> tr.at(1.0)[1].tolist()
    [0.0, 0.0, -150.0]
    """
    kind = type_of(str(spec))
    if drives is not None and kind.drives != drives:
        need = "a skeleton model (--osim)" if kind.drives == "coordinates" else "a muscle's own ends, not a skeleton"
        raise MuscleBenchError(f"trajectory {spec!r}: a {kind.name} trajectory drives {kind.drives} and needs {need}")
    return kind.build(Context(rest_origin, rest_insertion), **kind.read_spec(str(spec)))


for _kind in (stretch.TYPE, flex.TYPE, joint.TYPE, coordinates.TYPE, keyframes.TYPE):
    register(_kind)
Keyframe = keyframes.Keyframe
POSITION_COLUMNS = keyframes.POSITION_COLUMNS
ROTATION_COLUMNS = keyframes.ROTATION_COLUMNS
keyframe_trajectory = keyframes.keyframe_trajectory
read_keyframes_csv = keyframes.read_keyframes_csv
write_keyframes_csv = keyframes.write_keyframes_csv
stretch_trajectory = stretch.stretch_trajectory
flex_trajectory = flex.flex_trajectory
joint_trajectory = joint.joint_trajectory
coordinate_keyframe_trajectory = coordinates.coordinate_keyframe_trajectory
read_coordinate_csv = coordinates.read_coordinate_csv

__all__ = [
    "DRIVES",
    "Context",
    "Field",
    "Keyframe",
    "POSITION_COLUMNS",
    "REGISTRY",
    "ROTATION_COLUMNS",
    "Trajectory",
    "TrajectoryChoice",
    "TrajectoryState",
    "TrajectoryType",
    "build_trajectory",
    "coordinate_keyframe_trajectory",
    "flex_trajectory",
    "joint_trajectory",
    "keyframe_trajectory",
    "parse_trajectory",
    "read_coordinate_csv",
    "read_keyframes_csv",
    "register",
    "spec_help",
    "stretch_trajectory",
    "trajectory_types",
    "type_of",
    "write_keyframes_csv",
]
