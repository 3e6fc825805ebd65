"""Playback of a ``.points`` library through the muscle model.

A :class:`Scene` holds the library's muscles, the chosen ones, their
wireframes at the current resolution (built once per resolution and cached),
a trajectory per muscle, and computes frame ``i``: every chosen muscle posed
together (:func:`pipeline.model.pose.pose_stack`). A :class:`SceneMesh`
holds the merged surface and the lines of action as
:class:`pyvista.PolyData` whose points and normals are overwritten in place
each frame, so a view keeps one actor per layer for the whole playback.

The workspace, ``musclebench render``, the exports and the benchmark all go
through this module, so they draw the same frames.

A frame where some muscle's origin and insertion meet (length under
:data:`MIN_LENGTH_MM`) cannot be posed: it is *skipped* (no poses, a warning
naming the muscle and time), and the view keeps the previous frame.
"""

from __future__ import annotations

import csv
import io
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Generator, Iterable, Iterator, Sequence, cast

import numpy as np

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.io.atomic import atomic_write_bytes, atomic_write_text, temporary_path
from pipeline.io.points import PointsMuscle
from pipeline.io.series import write_series
from pipeline.model.measures import measure_stack, pose_mesh
from pipeline.model.pose import (
    MODES,
    PoseStack,
    WireframeStack,
    load_materials,
    pose_stack,
    stack_wireframes,
)
from pipeline.model.trajectory import TrajectoryChoice, parse_trajectory
from pipeline.model.wireframe import Wireframe, build_wireframe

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
        see :func:`prepare_scene_mesh`) has built, so this scene need not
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


# ---------------------------------------------------------------------------
# Meshes updated in place


def actor_material() -> dict[str, float]:
    """Lighting coefficients of the muscle surface from thesis Table 4.1.

    The per-vertex colour (point data ``"RGB"``, the diffuse mix by tendon
    value) carries the muscle-to-tendon colour; VTK has one specular colour
    and power per actor, so these are the muscle material's (the tendon
    parts are a minority of each muscle). Shading is smooth from the model's
    own normals (point data ``"Normals"``), never recomputed by VTK.

    Returns
    -------
    dict
        ``ambient``, ``diffuse``, ``specular`` (0 to 1) and
        ``specular_power``, as :meth:`pyvista.Plotter.add_mesh` names them.
    """
    m = load_materials()["muscle"]
    diffuse = m["diffuse"]
    ambient_ratio = float(np.mean(m["ambient"]) / max(np.mean(diffuse), 1e-9))
    return {
        "ambient": float(np.clip(0.25 * ambient_ratio, 0.0, 1.0)),
        "diffuse": 0.85,
        "specular": float(np.clip(np.mean(m["specular"]), 0.0, 1.0)),
        "specular_power": float(m["shininess"]),
    }


class SceneMesh:
    """The merged surface of the chosen muscles and their lines of action,
    as PolyData overwritten in place by :meth:`update`.

    ``surface`` has the layout of :func:`pipeline.model.measures.pose_mesh` per
    muscle (LONG x LAT grid vertices, then the two end centres), muscles one
    after another; point data ``Normals``, ``tendon`` and ``RGB``.
    ``grid`` shares the surface's points and draws the wireframe: each
    slice's closed loop and each longitudinal strip. ``lines`` holds one
    polyline per muscle through its slice centres; ``ends`` the origins and
    insertions.

    Parameters
    ----------
    poses : PoseStack
        A frame's poses; fixes the number of muscles and the resolution.
    """

    def __init__(self, poses: PoseStack):
        import pyvista as pv

        self.n_muscles, self.n_long, self.n_lat = poses.vertices.shape[:3]
        per = [pose_mesh(p) for p in poses.poses]
        self.points_per_muscle = per[0].n_points
        faces = [
            m.faces.reshape(-1, 4)
            + np.array([0, k * self.points_per_muscle, k * self.points_per_muscle, k * self.points_per_muscle])
            for k, m in enumerate(per)
        ]
        self.surface = pv.PolyData(np.vstack([m.points for m in per]), np.vstack(faces).ravel())
        for key in ("Normals", "tendon", "RGB"):
            self.surface.point_data[key] = np.concatenate([m.point_data[key] for m in per])
        self.surface.point_data["muscle"] = np.repeat(np.arange(self.n_muscles, dtype=np.int32), self.points_per_muscle)
        self.surface.point_data.active_normals_name = "Normals"
        centres = poses.centres.reshape(-1, 3)
        cells = np.hstack(
            [
                np.full((self.n_muscles, 1), self.n_long),
                np.arange(self.n_muscles * self.n_long).reshape(self.n_muscles, self.n_long),
            ]
        )
        self.lines = pv.PolyData(centres.copy(), lines=cells.ravel())
        self.grid = pv.PolyData()
        self.grid.SetPoints(self.surface.GetPoints())
        self.grid.lines = _grid_lines(self.n_muscles, self.n_long, self.n_lat, self.points_per_muscle)
        self.ends = pv.PolyData(np.vstack([poses.origins, poses.insertions]))
        # Plain numpy views of the VTK arrays: writing through them costs no
        # per-call wrapper work; the arrays are marked modified once per frame.
        self._points = np.asarray(self.surface.points).reshape(self.n_muscles, self.points_per_muscle, 3)
        self._normals = np.asarray(self.surface.point_data["Normals"]).reshape(
            self.n_muscles, self.points_per_muscle, 3
        )
        self._centres = np.asarray(self.lines.points)
        self._ends = np.asarray(self.ends.points)
        self.update(poses)

    def matches(self, poses: PoseStack) -> bool:
        """Whether ``poses`` has this mesh's muscles count and resolution."""
        return poses.vertices.shape[:3] == (self.n_muscles, self.n_long, self.n_lat)

    def update(self, poses: PoseStack) -> None:
        """Overwrite points and normals with ``poses`` (same shape)."""
        if not self.matches(poses):
            raise MuscleBenchError(
                f"scene mesh: expected poses of shape {(self.n_muscles, self.n_long, self.n_lat)}, got "
                f"{poses.vertices.shape[:3]}"
            )
        grid = self.n_long * self.n_lat
        self._points[:, :grid] = poses.vertices.reshape(self.n_muscles, grid, 3)
        self._points[:, grid] = poses.cap_points[:, 0]
        self._points[:, grid + 1] = poses.cap_points[:, 1]
        self._normals[:, :grid] = poses.normals.reshape(self.n_muscles, grid, 3)
        self._normals[:, grid] = -poses.slice_normals[:, 0]
        self._normals[:, grid + 1] = poses.slice_normals[:, -1]
        # Only the two arrays that changed are marked: the mapper then
        # re-uploads their buffers and keeps the triangle index buffer.
        self.surface.GetPoints().Modified()
        self.surface.GetPointData().GetNormals().Modified()
        self._centres[:] = poses.centres.reshape(-1, 3)
        self.lines.GetPoints().Modified()
        n = self.n_muscles
        self._ends[:n] = poses.origins
        self._ends[n:] = poses.insertions
        self.ends.GetPoints().Modified()


def prepare_scene_mesh(
    scene: Scene, index: int = 0, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> SceneMesh | None:
    """Build everything drawing ``scene`` needs after its resolution or its
    chosen muscles changed, off the GUI thread.

    Builds (and caches in ``scene``) each chosen muscle's wireframe, their
    stack, and a :class:`SceneMesh` of frame ``index``, or of the first frame
    the model can pose when that one is skipped. Building the wireframes of
    31 muscles takes about half a second, so a view runs this in a worker on
    a :meth:`Scene.snapshot` and then adopts the result
    (:meth:`Scene.adopt_wireframes`).

    Parameters
    ----------
    scene : Scene
        A scene nobody else is changing meanwhile (a snapshot).
    index : int
        The frame to draw first.
    progress, cancelled : callable, optional, keyword-only
        Worker callbacks; cancelling raises :class:`CancelledError`.

    Returns
    -------
    SceneMesh or None
        None when every frame is skipped.
    """
    names = scene.chosen
    for k, name in enumerate(names):
        _check_cancel(cancelled)
        scene.wireframe(name)
        if progress is not None:
            progress("building wireframes", (k + 1) / len(names))
    _check_cancel(cancelled)
    skipped = scene.skipped_frames()
    if skipped.all():
        return None
    index = min(max(int(index), 0), scene.params.frames - 1)
    if skipped[index]:
        index = int(np.argmin(skipped))
    return SceneMesh(cast(PoseStack, scene.frame(index).poses))


def _grid_lines(n_muscles: int, n_long: int, n_lat: int, stride: int) -> np.ndarray:
    """VTK line cells of the wireframe grids: per muscle, a closed loop per
    slice and an open strip per latitudinal index."""
    cells = []
    for m in range(n_muscles):
        index = m * stride + np.arange(n_long * n_lat).reshape(n_long, n_lat)
        loops = np.hstack([np.full((n_long, 1), n_lat + 1), index, index[:, :1]])
        strips = np.hstack([np.full((n_lat, 1), n_long), index.T])
        cells += [loops.ravel(), strips.ravel()]
    return np.concatenate(cells)


def path_polydata(paths: Sequence[EndPaths]):
    """The origin and insertion paths of muscles as polylines (two per muscle),
    with point data ``end`` (0 origin, 1 insertion)."""
    import pyvista as pv

    pts, cells, ends = [], [], []
    n = 0
    for p in paths:
        for k, track in enumerate((p.origins, p.insertions)):
            pts.append(track)
            cells.append(np.concatenate([[len(track)], n + np.arange(len(track))]))
            ends.append(np.full(len(track), k))
            n += len(track)
    if not pts:
        return pv.PolyData()
    mesh = pv.PolyData(np.vstack(pts), lines=np.concatenate(cells))
    mesh.point_data["end"] = np.concatenate(ends)
    return mesh


# ---------------------------------------------------------------------------
# Exports (run in a worker: they take progress and cancelled callbacks)

#: Columns of the per-frame measures CSV.
MEASURE_COLUMNS = (
    "frame",
    "time_s",
    "muscle",
    "length_mm",
    "chord_mm",
    "volume_mm3",
    "muscle_volume_mm3",
    "skipped",
)


def _check_cancel(cancelled: CancelledFn | None) -> None:
    if cancelled is not None and cancelled():
        raise CancelledError("export cancelled")


def measures_table(
    scene: Scene, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> list[dict]:
    """Per frame and chosen muscle: length, volumes, and whether the frame was skipped."""
    rows: list[dict] = []
    f = scene.params.frames
    for i in range(f):
        _check_cancel(cancelled)
        frame = scene.frame(i)
        if frame.skipped:
            rows.extend(
                {
                    "frame": i,
                    "time_s": frame.time_s,
                    "muscle": n,
                    "length_mm": float("nan"),
                    "chord_mm": float(scene.end_paths(n).lengths[i]),
                    "volume_mm3": float("nan"),
                    "muscle_volume_mm3": float("nan"),
                    "skipped": 1,
                }
                for n in scene.chosen
            )
        else:
            for m in measure_stack(cast(PoseStack, frame.poses)):
                rows.append({"frame": i, "time_s": frame.time_s, "muscle": m.name, **m.as_dict(), "skipped": 0})
        if progress is not None:
            progress("measuring frames", (i + 1) / f)
    return rows


def export_measures_csv(
    scene: Scene, path: str | Path, *, progress: ProgressFn | None = None, cancelled: CancelledFn | None = None
) -> Path:
    """Write the measures of every frame and chosen muscle as CSV (atomic).

    Columns :data:`MEASURE_COLUMNS`; one row per frame and muscle; skipped
    frames have empty volumes and ``skipped`` 1.
    """
    rows = measures_table(scene, progress=progress, cancelled=cancelled)
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(MEASURE_COLUMNS)
    for r in rows:
        writer.writerow(
            [r["frame"], f"{r['time_s']:.6f}", r["muscle"]]
            + ["" if np.isnan(r[k]) else f"{r[k]:.6f}" for k in MEASURE_COLUMNS[3:7]]
            + [r["skipped"]]
        )
    return atomic_write_text(path, buf.getvalue())


def export_vtp_series(
    scene: Scene,
    folder: str | Path,
    *,
    stem: str = "muscles",
    progress: ProgressFn | None = None,
    cancelled: CancelledFn | None = None,
) -> Path:
    """Write every frame's merged surface as ``.vtp`` and a ``.pvd`` index for ParaView.

    One part per frame, ``<stem>_<frame:04d>.vtp``, at the frame's time in
    seconds, with point data ``Normals``, ``tendon``, ``RGB`` and ``muscle``
    (the index of the muscle among the chosen ones). A skipped frame repeats
    the previous surface, so the series has one step per frame. The index
    is written last: a cancelled export leaves no ``.pvd``.

    Returns
    -------
    Path
        The ``.pvd`` index.
    """
    return write_series(folder, stem, list(scene.times), _frame_meshes(scene, stem, progress, cancelled))


def play_frames(scene: Scene, *, what: str, cancelled: CancelledFn | None = None) -> tuple[SceneMesh, Iterator[Frame]]:
    """A scene mesh and every frame of ``scene`` in order, for exports.

    The mesh starts at the first frame the model can pose; each frame is
    drawn into it as the iterator yields it (a skipped frame leaves the
    last drawing), posed into the arrays of the frame before (so a yielded
    frame's poses are only valid until the next one). ``what`` names the
    export in the error raised when every frame is skipped; ``cancelled``
    is checked before each frame.
    """
    skipped = scene.skipped_frames()
    if skipped.all():
        raise MuscleBenchError(f"{what}: expected at least one frame the model can pose, got every frame skipped")
    first = scene.frame(int(np.argmin(skipped)))
    mesh = SceneMesh(cast(PoseStack, first.poses))

    def frames() -> Iterator[Frame]:
        poses = first.poses
        for i in range(scene.params.frames):
            _check_cancel(cancelled)
            frame = scene.frame(i, out=poses)
            if frame.poses is not None:
                mesh.update(frame.poses)
                poses = frame.poses
            yield frame

    return mesh, frames()


def _frame_meshes(scene: Scene, stem: str, progress: ProgressFn | None, cancelled: CancelledFn | None):
    """Yield each frame's parts for :func:`pipeline.io.series.write_series`."""
    mesh, frames = play_frames(scene, what="series", cancelled=cancelled)
    f = scene.params.frames
    for i, _ in enumerate(frames):
        yield [(stem, mesh.surface.copy(deep=True))]
        if progress is not None:
            progress("writing the .vtp series", (i + 1) / f)


class FrameWriter:
    """Writes rendered frames as numbered PNGs or as an MP4 movie.

    PNG frames are written one by one, each atomically. A movie is encoded
    by imageio-ffmpeg (which ships its own ffmpeg) into a temporary file
    beside the target and renamed on :meth:`close`; :meth:`abort` removes it.

    Parameters
    ----------
    target : str or Path
        A folder for PNG frames, or a ``.mp4`` file.
    fps : float
        Movie frame rate.
    stem : str
        PNG file names: ``<stem>_0000.png``.
    """

    def __init__(self, target: str | Path, *, fps: float = 30.0, stem: str = "frame"):
        self.target = Path(target)
        self.movie = self.target.suffix.lower() == ".mp4"
        self.fps = float(fps)
        self.stem = stem
        self.files: list[Path] = []
        self.count = 0
        self._writer: Generator[None, np.ndarray | None, None] | None = None
        self._tmp: Path | None = None
        if not self.movie:
            self.target.mkdir(parents=True, exist_ok=True)

    def write(self, image: np.ndarray) -> None:
        """Append one ``(H, W, 3) uint8`` frame."""
        image = np.ascontiguousarray(image[..., :3], dtype=np.uint8)
        if self.movie:
            if self._writer is None:
                import imageio_ffmpeg

                self._tmp = temporary_path(self.target)
                h, w = image.shape[:2]
                self._size = (w - w % 2, h - h % 2)
                self._writer = imageio_ffmpeg.write_frames(
                    str(self._tmp),
                    self._size,
                    fps=self.fps,
                    codec="libx264",
                    pix_fmt_out="yuv420p",
                    output_params=["-f", "mp4"],
                    macro_block_size=1,
                    ffmpeg_log_level="error",
                )
                self._writer.send(None)
            w, h = self._size
            self._writer.send(np.ascontiguousarray(image[:h, :w]))
        else:
            from PIL import Image

            buf = io.BytesIO()
            Image.fromarray(image).save(buf, format="PNG", compress_level=1)
            path = self.target / f"{self.stem}_{self.count:04d}.png"
            atomic_write_bytes(path, buf.getvalue())
            self.files.append(path)
        self.count += 1

    def close(self) -> list[Path]:
        """Finish; returns the files written."""
        if self.movie and self._writer is not None:
            self._writer.close()
            self._writer = None
            os.replace(cast(Path, self._tmp), self.target)
            self.files = [self.target]
        return list(self.files)

    def abort(self) -> None:
        """Stop and remove a half-written movie (PNGs already written stay)."""
        if self._writer is not None:
            try:
                self._writer.close()
            finally:
                self._writer = None
        if self._tmp is not None and self._tmp.exists():
            self._tmp.unlink()
