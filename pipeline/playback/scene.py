"""Playback of a ``.points`` library through the muscle model.

A :class:`Scene` holds the library's muscles, the chosen ones, their
wireframes at the current resolution (built once per resolution and cached),
a trajectory per muscle, and computes frame ``i``: every chosen muscle posed
together (:func:`pipeline.model.pose.pose_stack`). The meshes a view
draws it with are in :mod:`pipeline.playback.mesh`, the exports in
:mod:`pipeline.playback.export`; their public names are importable from here
too.

The workspace, ``musclebench render``, the exports and the benchmark all go
through this frame loop, so they draw the same frames.

A frame where some muscle's origin and insertion meet (length under
:data:`MIN_LENGTH_MM`) cannot be posed: it is *skipped* (no poses, a warning
naming the muscle and time), and the view keeps the previous frame.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Callable, Iterable, Sequence

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.points import PointsMuscle
from pipeline.model.measures import measure_stack
from pipeline.model.pose import (
    MODES,
    PoseStack,
    WireframeStack,
    pose_stack,
    stack_wireframes,
)
from pipeline.model.trajectory import TrajectoryChoice, parse_trajectory
from pipeline.model.wireframe import Wireframe, build_wireframe
from pipeline.playback.export import MEASURE_COLUMNS as MEASURE_COLUMNS
from pipeline.playback.export import FrameWriter as FrameWriter
from pipeline.playback.export import export_measures_csv as export_measures_csv
from pipeline.playback.export import export_vtp_series as export_vtp_series
from pipeline.playback.export import measures_table as measures_table
from pipeline.playback.export import play_frames as play_frames
from pipeline.playback.mesh import SceneMesh as SceneMesh
from pipeline.playback.mesh import actor_material as actor_material
from pipeline.playback.mesh import path_polydata as path_polydata
from pipeline.playback.mesh import prepare_scene_mesh as prepare_scene_mesh

#: A muscle shorter than this (mm) in a frame makes the frame skipped.
MIN_LENGTH_MM = 1e-3
#: The trajectory a scene starts with: from rest length, shorten to 0.75 of
#: it and back (``stretch:A:B:loop``).
DEFAULT_TRAJECTORY = "stretch:1:0.75:loop"

ProgressFn = Callable[[str, float], None]
CancelledFn = Callable[[], bool]


@dataclass(frozen=True)
class PlaybackParams:
    """How a scene is played.

    Attributes
    ----------
    lat, long : int
        Wireframe resolution (LATITUDINAL, LONGITUDINAL), >= 3; the thesis
        used 15 to 40.
    mode : {"default", "thesis"}
        Posing mode (see :func:`pipeline.model.pose.pose_stack`).
    frames : int
        Frames in the timeline, >= 2.
    fps : float
        Nominal frames per second: frame ``i`` is at time ``i / fps``.
    """

    lat: int = 20
    long: int = 20
    mode: str = "default"
    frames: int = 120
    fps: float = 30.0

    def __post_init__(self) -> None:
        for name in ("lat", "long"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or not 3 <= value <= 400:
                raise MuscleBenchError(f"playback: expected {name} resolution an integer in [3, 400], got {value!r}")
        if self.mode not in MODES:
            raise MuscleBenchError(f"playback: expected mode one of {MODES}, got {self.mode!r}")
        if not isinstance(self.frames, (int, np.integer)) or isinstance(self.frames, bool) or self.frames < 2:
            raise MuscleBenchError(f"playback: expected at least 2 frames, got {self.frames!r}")
        if not (isinstance(self.fps, (int, float)) and np.isfinite(self.fps) and self.fps > 0):
            raise MuscleBenchError(f"playback: expected a positive frame rate, got {self.fps!r}")


@dataclass(frozen=True, eq=False)
class EndPaths:
    """Where one muscle's origin and insertion are at every frame.

    Attributes
    ----------
    origins, insertions : (F, 3) ndarray
        mm.
    origin_rotations, insertion_rotations : (F, 3, 3) ndarray or None
        Rotations of the attachment patches from rest, when the trajectory
        gives them.
    """

    origins: np.ndarray
    insertions: np.ndarray
    origin_rotations: np.ndarray | None = None
    insertion_rotations: np.ndarray | None = None

    @property
    def lengths(self) -> np.ndarray:
        """(F,) straight origin-to-insertion distance per frame."""
        return np.linalg.norm(self.insertions - self.origins, axis=1)


@dataclass(frozen=True, eq=False)
class Frame:
    """One frame of a scene.

    Attributes
    ----------
    index : int
    time_s : float
    poses : PoseStack or None
        The chosen muscles posed; None when the frame is skipped.
    warnings : tuple of str
        What the model had to bend, or why the frame was skipped.
    """

    index: int
    time_s: float
    poses: PoseStack | None
    warnings: tuple[str, ...] = ()

    @property
    def skipped(self) -> bool:
        return self.poses is None


def trajectory_end_paths(spec, wireframe: Wireframe, frames: int) -> EndPaths:
    """Evaluate a trajectory for one muscle at ``frames`` frames.

    Parameters
    ----------
    spec : str, Path, TrajectoryChoice or Trajectory
        A trajectory (``stretch:A:B``, ``flex:P:A:DEG`` or a
        keyframe CSV path) parsed, or a form's
        :class:`pipeline.model.trajectory.TrajectoryChoice` built, about the
        muscle's rest origin and insertion; or a
        :class:`pipeline.model.trajectory.Trajectory` used as it is.
    wireframe : Wireframe
        The muscle (its rest origin and insertion).
    frames : int
        Frames wanted.

    Returns
    -------
    EndPaths
    """
    if isinstance(spec, (str, os.PathLike)):
        traj = parse_trajectory(str(spec), rest_origin=wireframe.origin, rest_insertion=wireframe.insertion)
    elif isinstance(spec, TrajectoryChoice):
        traj = spec.build(rest_origin=wireframe.origin, rest_insertion=wireframe.insertion)
    else:
        traj = spec
    return _as_end_paths(traj.frames(frames), frames)


def _as_end_paths(states, frames: int) -> EndPaths:
    """EndPaths from a trajectory's ``frames(n)``: ``(t, (origin, insertion,
    origin rotation, insertion rotation))`` per frame, rotations 3x3 or None."""
    if len(states) != frames:
        raise MuscleBenchError(f"playback: expected {frames} trajectory frames, got {len(states)}")
    origins = np.array([s[1][0] for s in states], float)
    insertions = np.array([s[1][1] for s in states], float)
    return EndPaths(origins, insertions, _rotations([s[1][2] for s in states]), _rotations([s[1][3] for s in states]))


def _rotations(values: list) -> np.ndarray | None:
    """(F, 3, 3) rotations, identity where a frame has none; None when no frame has one."""
    if all(v is None for v in values):
        return None
    return np.stack([np.eye(3) if v is None else np.asarray(v, float) for v in values])


class Scene:
    """A library played through the model: muscles, their trajectories and
    the frames they make.

    Parameters
    ----------
    muscles : sequence of PointsMuscle
        The library (names must be unique).
    params : PlaybackParams
        Resolution, mode, frame count and rate.
    trajectory : str or trajectory
        The trajectory of every muscle that has none of its own.
    chosen : iterable of str, optional
        The muscles played; default all.

    Examples
    --------
    >>> from pipeline.model.synthetic_library import make_synthetic_library
    >>> scene = Scene(make_synthetic_library(2), params=PlaybackParams(lat=12, long=12, frames=10))
    >>> frame = scene.frame(3)
    >>> frame.poses.vertices.shape
    (2, 12, 12, 3)
    """

    def __init__(
        self,
        muscles: Sequence[PointsMuscle],
        *,
        params: PlaybackParams = PlaybackParams(),
        trajectory=DEFAULT_TRAJECTORY,
        chosen: Iterable[str] | None = None,
    ):
        names = [m.name for m in muscles]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise MuscleBenchError(f"playback: expected muscles with unique names, got {dup} more than once")
        self.muscles: dict[str, PointsMuscle] = {m.name: m for m in muscles}
        self._params = params
        self._default_trajectory = trajectory
        self._trajectories: dict[str, object] = {}
        self._wireframes: dict[tuple[str, int, int], Wireframe] = {}
        self._chosen: list[str] = []
        self._stack = None
        self._paths: dict[str, EndPaths] = {}
        self.set_chosen(names if chosen is None else chosen)

    # -- settings -----------------------------------------------------------
    @property
    def params(self) -> PlaybackParams:
        return self._params

    def set_params(self, params: PlaybackParams) -> None:
        """Change resolution, mode, frames or rate; only what depends on them is redone."""
        old, self._params = self._params, params
        if (old.lat, old.long) != (params.lat, params.long):
            self._stack = None
        if old.frames != params.frames:
            self._paths.clear()

    @property
    def chosen(self) -> list[str]:
        """The muscles played, in library order."""
        return list(self._chosen)

    def set_chosen(self, names: Iterable[str]) -> None:
        """Choose the muscles played (at least one)."""
        wanted = set(names)
        unknown = sorted(wanted - set(self.muscles))
        if unknown:
            raise MuscleBenchError(f"playback: expected muscles of the library, got unknown {unknown}")
        if not wanted:
            raise MuscleBenchError("playback: expected at least one muscle chosen, got none")
        chosen = [n for n in self.muscles if n in wanted]
        if chosen != self._chosen:
            self._chosen = chosen
            self._stack = None

    def trajectory_of(self, name: str):
        """The trajectory played by muscle ``name`` (its own, else the scene's)."""
        return self._trajectories.get(name, self._default_trajectory)

    def set_trajectory(self, trajectory, muscle: str | None = None) -> None:
        """Give ``muscle`` (None: every muscle, dropping their own) a trajectory.

        It is evaluated at once for the muscles concerned, so a bad
        specification is reported here, with nothing changed.
        """
        names = list(self.muscles) if muscle is None else [muscle]
        if muscle is not None and muscle not in self.muscles:
            raise MuscleBenchError(f"playback: expected a muscle of the library, got {muscle!r}")
        fresh = {
            n: trajectory_end_paths(trajectory, self.wireframe(n), self._params.frames)
            for n in names
            if n in self._chosen
        }
        if muscle is None:
            self._default_trajectory = trajectory
            self._trajectories.clear()
            self._paths.clear()
        else:
            self._trajectories[muscle] = trajectory
            self._paths.pop(muscle, None)
        self._paths.update(fresh)

    def snapshot(self) -> "Scene":
        """An independent copy with the same muscles, settings, choice and
        trajectories (sharing the immutable wireframes), for a worker to
        read while this one keeps changing."""
        copy = Scene(
            list(self.muscles.values()), params=self._params, trajectory=self._default_trajectory, chosen=self._chosen
        )
        copy._trajectories = dict(self._trajectories)
        copy._wireframes = dict(self._wireframes)
        copy._paths = dict(self._paths)
        return copy

    def adopt_wireframes(self, other: "Scene") -> None:
        """Take the wireframes ``other`` (a :meth:`snapshot` a worker filled,
        see :func:`pipeline.playback.mesh.prepare_scene_mesh`) has built, so this scene need not
        build them again."""
        self._wireframes.update(other._wireframes)

    # -- model --------------------------------------------------------------
    def wireframe(self, name: str) -> Wireframe:
        """Muscle ``name``'s wireframe at the current resolution (cached)."""
        key = (name, self._params.lat, self._params.long)
        if key not in self._wireframes:
            self._wireframes[key] = build_wireframe(self.muscles[name], lat=self._params.lat, long=self._params.long)
        return self._wireframes[key]

    @property
    def stack(self):
        """The chosen muscles' wireframes stacked for posing."""
        if self._stack is None:
            self._stack = stack_wireframes([self.wireframe(n) for n in self._chosen])
        return self._stack

    def end_paths(self, name: str) -> EndPaths:
        """Muscle ``name``'s origin and insertion at every frame."""
        if name not in self._paths:
            self._paths[name] = trajectory_end_paths(
                self.trajectory_of(name), self.wireframe(name), self._params.frames
            )
        return self._paths[name]

    @property
    def times(self) -> np.ndarray:
        """(F,) frame times, s."""
        return np.arange(self._params.frames) / self._params.fps

    def skipped_frames(self) -> np.ndarray:
        """(F,) bool: frames where some chosen muscle's length is under :data:`MIN_LENGTH_MM`."""
        return np.any([self.end_paths(n).lengths < MIN_LENGTH_MM for n in self._chosen], axis=0)

    def frame_inputs(self, index: int) -> "FrameInputs":
        """What posing frame ``index`` needs, gathered from the scene (cheap):
        :func:`pose_frame` turns it into the frame without touching the scene,
        so a worker thread can pose a frame while the scene keeps changing."""
        f = self._params.frames
        if not 0 <= int(index) < f:
            raise MuscleBenchError(f"playback: expected a frame index in [0, {f - 1}], got {index!r}")
        index = int(index)
        paths = [self.end_paths(n) for n in self._chosen]
        return FrameInputs(
            index=index,
            time_s=index / self._params.fps,
            names=tuple(self._chosen),
            stack=self.stack,
            origins=np.stack([p.origins[index] for p in paths]),
            insertions=np.stack([p.insertions[index] for p in paths]),
            origin_rotations=_frame_rotations([p.origin_rotations for p in paths], index),
            insertion_rotations=_frame_rotations([p.insertion_rotations for p in paths], index),
            mode=self._params.mode,
        )

    def frame(self, index: int, *, out: PoseStack | None = None) -> Frame:
        """Frame ``index``: the chosen muscles posed, or skipped with a warning.

        ``out``: the poses of a frame the caller is done with, overwritten and
        reused when they belong to the current muscles and resolution (see
        :func:`pipeline.model.pose.pose_stack`); a player passes the frame
        it last drew.
        """
        return pose_frame(self.frame_inputs(index), out=out)

    def muscle_series(self, name: str, *, slices: Sequence[int] = ()) -> dict[str, np.ndarray]:
        """One muscle's measures at every frame, posed all at once.

        Parameters
        ----------
        name : str
            A muscle of the library.
        slices : sequence of int
            Slices (0 = origin, at the current LONGITUDINAL resolution)
            whose cross-section areas are wanted.

        Returns
        -------
        dict
            ``times``, ``length_mm`` (arc length of the line of action),
            ``chord_mm``, ``volume_mm3`` (the solid), ``muscle_volume_mm3``
            ((F,) arrays, NaN on frames where the
            muscle cannot be posed), ``skipped`` ((F,) bool) and
            ``area <k>`` for each requested slice.
        """
        wf = self.wireframe(name)
        bad = [k for k in slices if not 0 <= int(k) < wf.long]
        if bad:
            raise MuscleBenchError(f"playback: expected slices in [0, {wf.long - 1}], got {bad}")
        paths = self.end_paths(name)
        f = self._params.frames
        ok = paths.lengths >= MIN_LENGTH_MM
        out = {key: np.full(f, np.nan) for key in ("length_mm", "chord_mm", "volume_mm3", "muscle_volume_mm3")}
        areas = np.full((f, wf.long), np.nan)
        rows = np.flatnonzero(ok)
        if len(rows):
            stacked = stack_wireframes([wf] * len(rows))
            poses = pose_stack(
                stacked,
                paths.origins[rows],
                paths.insertions[rows],
                origin_rotations=None if paths.origin_rotations is None else list(paths.origin_rotations[rows]),
                insertion_rotations=None
                if paths.insertion_rotations is None
                else list(paths.insertion_rotations[rows]),
                mode=self._params.mode,
            )
            measures = measure_stack(poses)
            for key in out:
                out[key][rows] = [getattr(m, key) for m in measures]
            areas[rows] = np.stack([m.areas for m in measures])
        out["times"] = self.times
        out["skipped"] = ~ok
        for k in slices:
            out[f"area {int(k)}"] = areas[:, int(k)]
        return out


@dataclass(frozen=True, eq=False)
class FrameInputs:
    """Everything posing one frame reads (see :meth:`Scene.frame_inputs`).

    The stack is never changed once built (a scene builds a new one when its
    muscles or resolution change) and the arrays are the frame's own, so
    these inputs stay valid however the scene changes afterwards.
    """

    index: int
    time_s: float
    names: tuple[str, ...]
    stack: WireframeStack
    origins: np.ndarray
    insertions: np.ndarray
    origin_rotations: list | None
    insertion_rotations: list | None
    mode: str

    def same_as(self, other: "FrameInputs") -> bool:
        """Whether ``other`` poses to the same frame (same stack, ends, rotations and mode)."""

        def same_rotations(a, b) -> bool:
            if a is None or b is None:
                return a is b
            return len(a) == len(b) and all(
                (x is None and y is None)
                or (x is not None and y is not None and np.array_equal(np.asarray(x), np.asarray(y)))
                for x, y in zip(a, b)
            )

        return (
            self.index == other.index
            and self.stack is other.stack
            and self.mode == other.mode
            and np.array_equal(self.origins, other.origins)
            and np.array_equal(self.insertions, other.insertions)
            and same_rotations(self.origin_rotations, other.origin_rotations)
            and same_rotations(self.insertion_rotations, other.insertion_rotations)
        )


def pose_frame(inputs: FrameInputs, *, out: PoseStack | None = None) -> Frame:
    """Pose one frame from its inputs: the chosen muscles, or skipped with a
    warning when a muscle's origin meets its insertion. Reads nothing but
    ``inputs`` (and writes nothing but ``out``), so it may run on a worker
    thread."""
    lengths = np.linalg.norm(inputs.insertions - inputs.origins, axis=1)
    short = np.flatnonzero(lengths < MIN_LENGTH_MM)
    if len(short):
        names = ", ".join(f"{inputs.names[k]} ({lengths[k]:.3g} mm)" for k in short)
        return Frame(
            inputs.index,
            inputs.time_s,
            None,
            (f"frame {inputs.index + 1} (t = {inputs.time_s:.2f} s) skipped: origin meets insertion for {names}",),
        )
    poses = pose_stack(
        inputs.stack,
        inputs.origins,
        inputs.insertions,
        origin_rotations=inputs.origin_rotations,
        insertion_rotations=inputs.insertion_rotations,
        mode=inputs.mode,
        out=out,
    )
    return Frame(
        inputs.index,
        inputs.time_s,
        poses,
        tuple(f"frame {inputs.index + 1} (t = {inputs.time_s:.2f} s): {w}" for ws in poses.warnings for w in ws),
    )


def _frame_rotations(per_muscle: list[np.ndarray | None], index: int):
    if all(r is None for r in per_muscle):
        return None
    return [None if r is None else r[index] for r in per_muscle]
