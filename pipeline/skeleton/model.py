"""An OpenSim model read through the ``opensim`` package.

:func:`load_model` reads an ``.osim`` file (any 4.x model: its bodies,
coordinates, muscles, wrap objects and bone meshes are listed from the
model, nothing is assumed about them). :meth:`SkeletonModel.pose` sets
coordinate values and returns what OpenSim computes at them: every body's
and bone mesh's transform in ground and every muscle's path after wrapping,
with OpenSim's own length. Everything leaves this module in mm (OpenSim
works in metres) and in degrees for rotational coordinates.

OpenSim computes; nothing here reimplements joint kinematics, path points
or wrapping.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.skeleton.wrap import WrapObject

#: OpenSim lengths are metres; the workbench works in mm.
MM_PER_M = 1000.0

_WRAP_KINDS = {
    "WrapCylinder": "cylinder",
    "WrapSphere": "sphere",
    "WrapEllipsoid": "ellipsoid",
    "WrapTorus": "torus",
}


def _opensim():
    import opensim

    opensim.Logger.setLevelString("Off")
    return opensim


@dataclass(frozen=True)
class Coordinate:
    """One generalised coordinate of the model.

    Attributes
    ----------
    name : str
    motion : {"rotational", "translational", "coupled"}
    minimum, maximum, default : float
        Degrees for a rotational coordinate, mm for a translational one.
    locked : bool
        Locked by default in the model (it keeps its default value).
    """

    name: str
    motion: str
    minimum: float
    maximum: float
    default: float
    locked: bool = False

    @property
    def unit(self) -> str:
        return {"rotational": "deg", "translational": "mm"}.get(self.motion, "")

    def to_opensim(self, value: float) -> float:
        """``value`` in OpenSim's unit (radians, metres)."""
        if self.motion == "rotational":
            return math.radians(value)
        if self.motion == "translational":
            return value / MM_PER_M
        return value

    def from_opensim(self, value: float) -> float:
        if self.motion == "rotational":
            return math.degrees(value)
        if self.motion == "translational":
            return value * MM_PER_M
        return value


@dataclass(frozen=True)
class BoneMesh:
    """A mesh the model attaches to a frame (a bone).

    Attributes
    ----------
    name : str
        The geometry's component name.
    frame : str
        Its frame's path in the model (what :attr:`SkeletonPose.meshes` is keyed by, with the name).
    file : Path or None
        The mesh file found next to the model (``Geometry/`` or the model's
        folder); None when it is not there.
    mesh_file : str
        The file name the model gives.
    scale : (3,) tuple
        The geometry's scale factors.
    """

    name: str
    frame: str
    file: Path | None
    mesh_file: str
    scale: tuple[float, float, float]


@dataclass(frozen=True, eq=False)
class MusclePath:
    """A muscle's path at one pose, as OpenSim computes it.

    Attributes
    ----------
    name : str
    points : (P, 3) ndarray
        Ground, mm: the path points in order from origin to insertion with
        the points OpenSim lays along each wrap surface in between.
    length_mm : float
        OpenSim's path length.
    wraps : tuple of str
        The wrap objects the path may wrap over (its wrap set).
    origin_frame, insertion_frame : str
        The frames of the first and last path points.
    """

    name: str
    points: np.ndarray
    length_mm: float
    wraps: tuple[str, ...]
    origin_frame: str
    insertion_frame: str

    @property
    def polyline_length_mm(self) -> float:
        return float(np.linalg.norm(np.diff(self.points, axis=0), axis=1).sum())


@dataclass(frozen=True, eq=False)
class SkeletonPose:
    """What OpenSim computes at a set of coordinate values.

    Attributes
    ----------
    values : dict
        Every coordinate's value (degrees or mm).
    frames : dict
        ``{frame path: (4, 4) transform in ground}``, mm, for every body
        and every frame a mesh, wrap object or path point hangs on.
    paths : dict
        ``{muscle: MusclePath}``.
    wraps : dict
        ``{wrap object name: (4, 4) transform in ground}``, mm.
    """

    values: dict[str, float]
    frames: dict[str, np.ndarray]
    paths: dict[str, MusclePath]
    wraps: dict[str, np.ndarray]


def _transform(t) -> np.ndarray:
    """A SimTK Transform as a 4x4 array, translation in mm."""
    r = t.R().asMat33()
    out = np.eye(4)
    out[:3, :3] = [[r.get(i, j) for j in range(3)] for i in range(3)]
    out[:3, 3] = t.p().to_numpy() * MM_PER_M
    return out


def _vec3(values) -> tuple[float, float, float]:
    x, y, z = (float(v) for v in values)
    return x, y, z


def _find_mesh(model_path: Path, name: str) -> Path | None:
    for folder in (model_path.parent / "Geometry", model_path.parent):
        candidate = folder / name
        if candidate.is_file():
            return candidate
    return None


class SkeletonModel:
    """An OpenSim model: its coordinates, muscles, wrap objects and bones,
    posed by :meth:`pose`.

    Use :func:`load_model` to make one. The OpenSim model and its state
    live inside; :meth:`pose` is serialised by a lock, so threads may share
    one model.
    """

    def __init__(self, path: Path, model, state):
        osim = _opensim()
        self.path = path
        self._model = model
        self._state = state
        self._lock = threading.Lock()
        self.name = model.getName()
        coordinates = []
        cs = model.getCoordinateSet()
        motions = {1: "rotational", 2: "translational", 3: "coupled"}
        for k in range(cs.getSize()):
            c = cs.get(k)
            motion = motions.get(int(c.getMotionType()), "coupled")
            coordinate = Coordinate(c.getName(), motion, 0.0, 0.0, 0.0, bool(c.get_locked()))
            coordinates.append(
                Coordinate(
                    c.getName(),
                    motion,
                    coordinate.from_opensim(c.getRangeMin()),
                    coordinate.from_opensim(c.getRangeMax()),
                    coordinate.from_opensim(c.getDefaultValue()),
                    bool(c.get_locked()),
                )
            )
        self.coordinates: tuple[Coordinate, ...] = tuple(coordinates)
        muscles = model.getMuscles()
        self.muscles: tuple[str, ...] = tuple(muscles.get(k).getName() for k in range(muscles.getSize()))
        bodies = model.getBodySet()
        self.bodies: tuple[str, ...] = tuple(bodies.get(k).getName() for k in range(bodies.getSize()))
        wraps, meshes = [], []
        self._frames: dict[str, Any] = {"/ground": model.getGround()}
        for k in range(bodies.getSize()):
            self._frames[bodies.get(k).getAbsolutePathString()] = bodies.get(k)
        self._wrap_frames: dict[str, tuple[Any, np.ndarray]] = {}
        for component in model.getComponentsList():
            wrap = osim.WrapObject.safeDownCast(component)
            if wrap is not None:
                wraps.append(self._wrap_object(osim, wrap))
                self._wrap_frames[wrap.getName()] = (wrap.getFrame(), wraps[-1].transform)
                continue
            mesh = osim.Mesh.safeDownCast(component)
            if mesh is not None:
                frame = mesh.getFrame()
                key = frame.getAbsolutePathString()
                self._frames[key] = frame
                meshes.append(
                    BoneMesh(
                        mesh.getName(),
                        key,
                        _find_mesh(path, mesh.get_mesh_file()),
                        mesh.get_mesh_file(),
                        _vec3(mesh.get_scale_factors().to_numpy()),
                    )
                )
        self.wrap_objects: tuple[WrapObject, ...] = tuple(wraps)
        self.bone_meshes: tuple[BoneMesh, ...] = tuple(meshes)
        self._muscle_wraps = {}
        for k in range(muscles.getSize()):
            gp = muscles.get(k).getGeometryPath()
            pps = gp.getPathPointSet()
            for j in range(pps.getSize()):
                frame = pps.get(j).getParentFrame()
                self._frames[frame.getAbsolutePathString()] = frame
            ws = gp.getWrapSet()
            self._muscle_wraps[self.muscles[k]] = tuple(
                ws.get(j).getWrapObject().getName() for j in range(ws.getSize())
            )

    @staticmethod
    def _wrap_object(osim, wrap) -> WrapObject:
        kind = _WRAP_KINDS.get(wrap.getConcreteClassName())
        if kind is None:
            raise MuscleBenchError(
                f"wrap object {wrap.getName()!r}: expected one of {sorted(_WRAP_KINDS)}, "
                f"got {wrap.getConcreteClassName()}"
            )
        typed = getattr(osim, wrap.getConcreteClassName()).safeDownCast(wrap)
        if kind == "cylinder":
            dims = {"radius": typed.get_radius() * MM_PER_M, "length": typed.get_length() * MM_PER_M}
        elif kind == "sphere":
            dims = {"radius": typed.get_radius() * MM_PER_M}
        elif kind == "ellipsoid":
            dims = {"radii": typed.get_dimensions().to_numpy() * MM_PER_M}
        else:
            dims = {
                "inner_radius": typed.get_inner_radius() * MM_PER_M,
                "outer_radius": typed.get_outer_radius() * MM_PER_M,
            }
        return WrapObject(
            name=wrap.getName(),
            kind=kind,
            body=wrap.getFrame().getName(),
            transform=_transform(wrap.getTransform()),
            dimensions=dims,
            quadrant=str(wrap.get_quadrant()),
            active=bool(wrap.get_active()),
        )

    # -- queries -------------------------------------------------------------
    def coordinate(self, name: str) -> Coordinate:
        for c in self.coordinates:
            if c.name == name:
                return c
        raise MuscleBenchError(
            f"{self.path}: expected a coordinate among {[c.name for c in self.coordinates]}, got {name!r}"
        )

    def wrap_object(self, name: str) -> WrapObject:
        for w in self.wrap_objects:
            if w.name == name:
                return w
        raise MuscleBenchError(f"{self.path}: expected a wrap object among {[w.name for w in self.wrap_objects]}")

    def muscle_wraps(self, muscle: str) -> tuple[str, ...]:
        """The wrap objects in ``muscle``'s wrap set."""
        return self._muscle_wraps[muscle]

    def default_values(self) -> dict[str, float]:
        return {c.name: c.default for c in self.coordinates}

    def check_values(self, values: Mapping[str, float]) -> dict[str, float]:
        """Every coordinate's value: the given ones (checked against their
        ranges, finite, known, not locked) and the others' defaults."""
        out = self.default_values()
        for name, value in values.items():
            c = self.coordinate(name)
            value = float(value)
            if not math.isfinite(value):
                raise MuscleBenchError(f"{self.path}: coordinate {name!r}: expected a finite value, got {value}")
            span = c.maximum - c.minimum
            if not (c.minimum - 1e-9 * span <= value <= c.maximum + 1e-9 * span):
                raise MuscleBenchError(
                    f"{self.path}: coordinate {name!r}: expected a value in [{c.minimum:g}, {c.maximum:g}] "
                    f"{c.unit}, got {value:g}"
                )
            if c.locked and abs(value - c.default) > 1e-9 * max(1.0, span):
                raise MuscleBenchError(f"{self.path}: coordinate {name!r} is locked at {c.default:g} {c.unit}")
            out[name] = value
        return out

    # -- posing ------------------------------------------------------------------
    def pose(self, values: Mapping[str, float] | None = None) -> SkeletonPose:
        """What OpenSim computes with the coordinates at ``values`` (the
        others at their defaults; degrees or mm)."""
        osim = _opensim()
        full = self.check_values(values or {})
        with self._lock:
            model, state = self._model, self._state
            cs = model.getCoordinateSet()
            for c in self.coordinates:
                if not c.locked:
                    cs.get(c.name).setValue(state, c.to_opensim(full[c.name]), False)
            if model.getConstraintSet().getSize():
                model.assemble(state)
            model.realizePosition(state)
            frames = {key: _transform(f.getTransformInGround(state)) for key, f in self._frames.items()}
            wraps = {
                name: _transform(frame.getTransformInGround(state)) @ local
                for name, (frame, local) in self._wrap_frames.items()
            }
            paths = {}
            muscles = model.getMuscles()
            for k, name in enumerate(self.muscles):
                gp = muscles.get(k).getGeometryPath()
                current = gp.getCurrentPath(state)
                points: list[np.ndarray] = []
                for j in range(current.getSize()):
                    point = current.get(j)
                    wrap_point = osim.PathWrapPoint.safeDownCast(point)
                    if wrap_point is not None:
                        # The points OpenSim lays along the wrap surface, in the wrap point's frame.
                        surface = wrap_point.getWrapPath(state)
                        frame = wrap_point.getParentFrame()
                        points.extend(
                            frame.findStationLocationInGround(state, surface.get(i)).to_numpy()
                            for i in range(surface.getSize())
                        )
                    points.append(point.getLocationInGround(state).to_numpy())
                array = np.array(points, float) * MM_PER_M
                keep = np.ones(len(array), bool)
                keep[1:] = np.linalg.norm(np.diff(array, axis=0), axis=1) > 1e-9
                paths[name] = MusclePath(
                    name=name,
                    points=array[keep],
                    length_mm=float(gp.getLength(state)) * MM_PER_M,
                    wraps=self._muscle_wraps[name],
                    origin_frame=current.get(0).getParentFrame().getAbsolutePathString(),
                    insertion_frame=current.get(current.getSize() - 1).getParentFrame().getAbsolutePathString(),
                )
        return SkeletonPose(values=full, frames=frames, paths=paths, wraps=wraps)


def load_model(path: str | Path) -> SkeletonModel:
    """Read an OpenSim ``.osim`` model.

    Raises
    ------
    FormatError
        The file is missing, or OpenSim cannot load it or build its system
        (with OpenSim's message).
    """
    path = Path(path)
    if not path.is_file():
        raise FormatError(path, None, "expected an OpenSim .osim model, got no such file")
    osim = _opensim()
    try:
        model = osim.Model(str(path))
        state = model.initSystem()
    except Exception as exc:  # OpenSim raises RuntimeError for every std::exception
        message = " ".join(str(exc).split())
        raise FormatError(path, None, f"OpenSim cannot load this model: {message}") from exc
    return SkeletonModel(path, model, state)
