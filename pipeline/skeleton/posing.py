"""Pose attached library muscles along a skeleton model's muscle paths.

Per frame: OpenSim poses the model at the frame's coordinate values and
gives each muscle's path (the wrapped points); the path is smoothed into a
C1 curve (its corners rounded by tangent circular arcs, :func:`path_curve`);
the muscle model poses each muscle along that curve
(:func:`pipeline.model.pose.pose_stack` with ``paths``: contraction,
tendons, slices perpendicular to the curve, the solid's volume kept), its
origin and insertion planes riding the bodies that hold the path's ends.

What the model cannot know is the bones: each frame presses every slice
that cuts into a wrap object of its path onto it (its vertices move towards
the slice's centre, so the slice flattens against the bone in its own
plane and nothing folds), restores the solid's volume the
push took by scaling the muscle part of every ring (tendon rigid, as the
model bulges), measures how deep the surface still cuts into them
(:func:`pipeline.skeleton.wrap.wrap_depth`'s measure, in the compiled loops
of :mod:`pipeline.skeleton.kernels`) and warns above
:data:`pipeline.skeleton.wrap.MAX_WRAP_DEPTH_MM`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.model.line_of_action import DENSE
from pipeline.model.measures import measure_stack
from pipeline.model.pose import PoseStack, pose_stack, stack_wireframes, with_surface
from pipeline.model.slabs import slab_volumes
from pipeline.model.trajectory import parse_trajectory
from pipeline.model.wireframe import build_wireframe
from pipeline.skeleton.attach import Attachment
from pipeline.skeleton.model import SkeletonModel, SkeletonPose
from pipeline.skeleton.wrap import MAX_WRAP_DEPTH_MM, WrapObject, kernel_dimensions, wrap_depth

#: First-order moves of a pressed vertex towards its slice's centre.
PUSH_PASSES = 12
#: How deep (mm) a pressed vertex may stay when the moves stop.
PUSH_TOL_MM = 0.01
#: The most of the way to its slice's centre a pressed vertex moves.
PUSH_REACH = 0.97
#: The smallest cosine between a vertex's way to its centre and the bone's
#: normal that a move is scaled by (a bone met edge on).
PUSH_FACING = 0.1
#: Secant steps at most on the volume after the push out of the wrap objects,
#: and the relative volume error they stop at.
FIT_STEPS = 12
FIT_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class PathCurve:
    """A muscle path smoothed into a C1 curve, tabulated by arc length.

    Attributes
    ----------
    arc : (N,) ndarray
        Arc length at each table sample, 0 to :attr:`length_mm`.
    points, tangents : (N, 3) ndarray
        The curve and its unit tangent.
    """

    arc: np.ndarray
    points: np.ndarray
    tangents: np.ndarray

    @property
    def length_mm(self) -> float:
        return float(self.arc[-1])

    def resample(self, count: int) -> np.ndarray:
        """(count, 3) points at evenly spaced arc lengths, both ends included
        (even spacing is what a uniform Cardinal spline through them needs
        not to overshoot)."""
        s = np.linspace(0.0, self.length_mm, max(2, int(count)))
        out = np.stack([np.interp(s, self.arc, self.points[:, c]) for c in range(3)], axis=-1)
        out[0], out[-1] = self.points[0], self.points[-1]
        return out


def path_curve(points: np.ndarray, *, max_shortening: float = 1e-3) -> PathCurve:
    """Smooth a path's points into a C1 curve and tabulate it by arc length.

    Each interior corner of the polyline is rounded by a circular arc
    tangent to its two segments (line, arc, line: C1), as wide as half the
    shorter segment allows, narrowed so the curve is at most
    ``max_shortening`` of the polyline's length shorter than it. Arcs are
    tabulated every 5 degrees at most, lines by their ends.

    Parameters
    ----------
    points : (P, 3) array_like
        The path, mm (zero-length segments are dropped).
    max_shortening : float
        Fraction of the polyline length the rounding may cut.

    Raises
    ------
    MuscleBenchError
        Fewer than two distinct points (a zero-length muscle) or non-finite ones.
    """
    p = np.asarray(points, float).reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise MuscleBenchError("muscle path: expected finite points, got NaN or infinity")
    keep = np.ones(len(p), bool)
    keep[1:] = np.linalg.norm(np.diff(p, axis=0), axis=1) > 1e-9
    p = p[keep]
    if len(p) < 2:
        raise MuscleBenchError("muscle path: expected at least two distinct points, got a zero-length muscle")
    seg = np.diff(p, axis=0)
    lengths = np.linalg.norm(seg, axis=1)
    dirs = seg / lengths[:, None]
    a_in, a_out = dirs[:-1], dirs[1:]
    cos = np.clip(np.sum(a_in * a_out, axis=1), -1.0, 1.0)
    theta = np.arccos(cos)
    bend = theta > 1e-6
    half = np.tan(0.5 * theta)
    d = np.where(bend, 0.5 * np.minimum(lengths[:-1], lengths[1:]), 0.0)
    d = np.where(theta < np.pi - 1e-3, d, 0.0)
    radius = np.where(bend, d / np.where(bend, half, 1.0), 0.0)
    cut = 2.0 * d - radius * theta
    allowed = max_shortening * lengths.sum()
    if cut.sum() > allowed:
        factor = allowed / cut.sum()
        d, radius = d * factor, radius * factor
    axes = np.cross(a_in, a_out)
    norms = np.linalg.norm(axes, axis=1, keepdims=True)
    axes = np.where(norms > 1e-12, axes / np.maximum(norms, 1e-300), 0.0)
    active = bend & (d > 0)
    # Each segment's straight part ends at ``ends``, arc length ``s_end``;
    # then the arc of its corner, every 5 degrees at most.
    cut_end = np.append(d, 0.0)
    ends = p[1:] - cut_end[:, None] * dirs
    arc_lengths = np.where(active, radius * theta, 0.0)
    s_end = np.cumsum(lengths - np.insert(d, 0, 0.0) - cut_end) + np.insert(np.cumsum(arc_lengths), 0, 0.0)
    steps = np.where(active, np.maximum(2, np.ceil(theta / np.radians(5.0))), 0).astype(int)
    corner = np.repeat(np.arange(len(d)), steps)
    step = np.arange(len(corner)) - np.repeat(np.cumsum(steps) - steps, steps) + 1
    phi = theta[corner] * step / np.maximum(steps[corner], 1)
    rot = Rotation.from_rotvec(phi[:, None] * axes[corner]).as_matrix().reshape(-1, 3, 3)
    centre = ends[corner] + radius[corner, None] * np.cross(axes[corner], dirs[corner])
    arc_points = centre + np.einsum("kij,kj->ki", rot, ends[corner] - centre)
    arc_tangents = np.einsum("kij,kj->ki", rot, dirs[corner])
    order = np.lexsort((np.concatenate([np.zeros(len(seg)), step]), np.concatenate([np.arange(len(seg)), corner])))
    return PathCurve(
        arc=np.concatenate([[0.0], np.concatenate([s_end, s_end[corner] + radius[corner] * phi])[order]]),
        points=np.concatenate([p[:1], np.concatenate([ends, arc_points])[order]]),
        tangents=np.concatenate([dirs[:1], np.concatenate([dirs, arc_tangents])[order]]),
    )


def push_out_of_wraps(
    vertices: np.ndarray,
    wraps: Sequence[tuple[WrapObject, np.ndarray]],
    centres: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Vertices inside any of ``wraps`` moved onto its surface; returns them
    and the deepest depth found before.

    A vertex moves along the object's outward normal, or, with ``centres``
    (for each vertex, its slice's point on the path), towards its slice's
    centre, in steps of first-order
    moves onto the surface (:data:`PUSH_PASSES`, never past
    :data:`PUSH_REACH` of the way to the centre): a slice pressed on a bone
    flattens against it, keeps its plane and the order of its vertices
    around its centre, so neither the ring nor consecutive slices fold.
    Towards the centres, each vertex moves on its own, in a compiled loop
    (:func:`pipeline.skeleton.kernels.push_to_centres`).

    With ``centres``, a vertex whose path point is itself more than :data:`MAX_WRAP_DEPTH_MM`
    inside the object stays: OpenSim lets a path cross a wrap object outside
    its active quadrant (or start inside it), and a slice there cannot be
    pushed out around the path.

    Raises
    ------
    MuscleBenchError
        With ``centres``: vertices not (N, 3), or not one centre per vertex.
    """
    out = np.array(vertices, float)
    deepest = 0.0
    if centres is not None:
        from pipeline.skeleton import kernels

        out = np.ascontiguousarray(out)
        centres = np.ascontiguousarray(centres, dtype=float)
        if out.ndim != 2 or out.shape[1] != 3 or centres.shape != out.shape:
            raise MuscleBenchError(
                f"push out of the wrap objects: expected (N, 3) vertices and as many centres, "
                f"got {out.shape} and {centres.shape}"
            )
        for wrap, ground in wraps:
            found = kernels.push_to_centres(
                out,
                centres,
                *kernel_dimensions(wrap),
                np.ascontiguousarray(ground, dtype=float),
                MAX_WRAP_DEPTH_MM,
                PUSH_PASSES,
                PUSH_TOL_MM,
                PUSH_REACH,
                PUSH_FACING,
            )
            deepest = max(deepest, found)
        return out, deepest
    for wrap, ground in wraps:
        depth, normal = wrap_depth(out, wrap, ground)
        if depth.size and depth.max() > 0:
            deepest = max(deepest, float(depth.max()))
            out += depth[:, None] * normal
    return out, deepest


@dataclass(frozen=True, eq=False)
class SkeletonFrame:
    """One frame of attached muscles posed by a skeleton.

    Attributes
    ----------
    values : dict
        Every coordinate's value (degrees or mm).
    skeleton : SkeletonPose
        What OpenSim computed.
    poses : PoseStack
        The attached muscles posed along their paths, in attachment order.
    opensim_length_mm, length_mm : (M,) ndarray
        OpenSim's path length; the arc length of the line of action.
    volume_mm3 : (M,) ndarray
        The volume of the solid (the closed surface with its end caps).
    wrap_depth_mm : (M,) ndarray
        The deepest any surface vertex lies inside a wrap object of its path (0: none).
    warnings : tuple of str
    """

    values: dict[str, float]
    skeleton: SkeletonPose
    poses: PoseStack
    opensim_length_mm: np.ndarray
    length_mm: np.ndarray
    volume_mm3: np.ndarray
    wrap_depth_mm: np.ndarray
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        """The frame's coordinates and per-muscle measures, JSON-ready."""
        return {
            "coordinates": dict(self.values),
            "muscles": {
                w.name: {
                    "opensim_length_mm": float(self.opensim_length_mm[m]),
                    "length_mm": float(self.length_mm[m]),
                    "volume_mm3": float(self.volume_mm3[m]),
                    "wrap_depth_mm": float(self.wrap_depth_mm[m]),
                }
                for m, w in enumerate(self.poses.stack.wireframes)
            },
            "warnings": list(self.warnings),
        }


class SkeletonRig:
    """Library muscles attached to a skeleton model, posed frame by frame.

    Parameters
    ----------
    model : SkeletonModel
    attachments : sequence of Attachment
        From :func:`pipeline.skeleton.attach.attach_library`.
    lat, long : int
        Wireframe resolution.
    mode : {"default"}
        The muscle model's mode: the default one, whose line of action can
        follow a path (thesis mode's is straight).
    fit : bool
        Push the surfaces out of their wrap objects and restore their
        volume (:meth:`_fit`); off, the model's pose as it is (a baseline
        for the benchmark).

    Attributes
    ----------
    rest_volume_mm3 : (M,) ndarray
        The solid's volume at rest (closed surface with its end caps), what
        every frame keeps.
    """

    def __init__(
        self,
        model: SkeletonModel,
        attachments: Sequence[Attachment],
        *,
        lat: int = 20,
        long: int = 20,
        mode: str = "default",
        fit: bool = True,
    ):
        if not attachments:
            raise MuscleBenchError("skeleton: expected at least one attached muscle, got none")
        if mode != "default":
            raise MuscleBenchError(
                f"skeleton: expected the default mode, got {mode!r} (its straight line of action cannot follow a path)"
            )
        self.model = model
        self.attachments = tuple(attachments)
        self.mode = mode
        self.fit = fit
        self.wireframes = [build_wireframe(a.registered, lat=lat, long=long) for a in self.attachments]
        self.stack = stack_wireframes(self.wireframes)
        self.rest_volume_mm3 = self.stack.rest_slab_volumes.sum(axis=1)
        # Each end plane at the reference pose, on the path's tangent, in the
        # frame of the body that holds that end: the end then rides its body.
        paths = [a.reference.paths[a.muscle] for a in self.attachments]
        reference = self._pose_along(paths)
        self._origin_local = (
            np.stack([a.reference.frames[p.origin_frame][:3, :3].T for a, p in zip(self.attachments, paths)])
            @ reference.rotations[:, 0]
        )
        self._insertion_local = (
            np.stack([a.reference.frames[p.insertion_frame][:3, :3].T for a, p in zip(self.attachments, paths)])
            @ reference.rotations[:, -1]
        )

    @property
    def names(self) -> list[str]:
        return [a.library for a in self.attachments]

    def _pose_along(self, paths, origin_rotations=None, insertion_rotations=None) -> PoseStack:
        """The model's pose along the smoothed ``paths`` (one per muscle),
        each given as :data:`~pipeline.model.line_of_action.DENSE` evenly spaced
        points per slice gap."""
        count = DENSE * (self.stack.axial.shape[2] - 1) + 1
        curves = [path_curve(p.points).resample(count) for p in paths]
        return pose_stack(
            self.stack,
            np.stack([c[0] for c in curves]),
            np.stack([c[-1] for c in curves]),
            origin_rotations=origin_rotations,
            insertion_rotations=insertion_rotations,
            mode=self.mode,
            paths=curves,
        )

    def frame(self, values: Mapping[str, float] | None = None) -> SkeletonFrame:
        """Pose the model at ``values`` and the muscles along its paths."""
        skeleton = self.model.pose(values or {})
        paths = [skeleton.paths[a.muscle] for a in self.attachments]
        origin_bodies = np.stack([skeleton.frames[p.origin_frame][:3, :3] for p in paths])
        insertion_bodies = np.stack([skeleton.frames[p.insertion_frame][:3, :3] for p in paths])
        poses = self._pose_along(
            paths,
            list(origin_bodies @ self._origin_local),
            list(insertion_bodies @ self._insertion_local),
        )
        if self.fit:
            poses, depth = self._fit(poses, skeleton)
        else:
            depth = self._depths(poses.grid, skeleton)
        measures = measure_stack(poses)
        volume = np.array([mm.volume_mm3 for mm in measures])
        warnings = [w for ws in poses.warnings for w in ws]
        if self.fit:
            error = np.abs(volume / self.rest_volume_mm3 - 1.0)
            warnings.extend(
                f"{a.library}: volume kept only to {100 * error[m]:.3g}% after the push out of the wrap objects"
                for m, a in enumerate(self.attachments)
                if error[m] > 1e-5
            )
        for m, a in enumerate(self.attachments):
            if depth[m] > MAX_WRAP_DEPTH_MM:
                warnings.append(
                    f"{a.library}: the surface cuts {depth[m]:.2f} mm into a wrap object of {a.muscle} "
                    f"(more than {MAX_WRAP_DEPTH_MM:g} mm)"
                )
        return SkeletonFrame(
            values=skeleton.values,
            skeleton=skeleton,
            poses=poses,
            opensim_length_mm=np.array([p.length_mm for p in paths]),
            length_mm=np.array([mm.length_mm for mm in measures]),
            volume_mm3=volume,
            wrap_depth_mm=depth,
            warnings=tuple(warnings),
        )

    def _fit(self, poses: PoseStack, skeleton: SkeletonPose) -> tuple[PoseStack, np.ndarray]:
        """Push the posed surfaces out of their wrap objects and restore the
        solid's volume the push took.

        Vertices inside a wrap object of the muscle's path go onto its
        surface (the muscle lies on the bone), unless the path itself runs
        inside there (see :func:`push_out_of_wraps`). The muscle part of
        every ring (across the slice's axis, the model's radial offsets) is
        scaled by ``1 + k (1 - tendon)`` before the push, tendon rigid as in
        the model's bulge, with ``k`` per muscle solved by secant steps so
        the pushed solid (:func:`pipeline.model.slabs.slab_volumes`, end caps
        included) holds :attr:`rest_volume_mm3`. Returns the fitted poses
        and each muscle's remaining depth.
        """
        wraps = self._wraps(skeleton)
        pushed = [m for m, ws in enumerate(wraps) if ws]
        if not pushed:
            return poses, self._depths(poses.grid, skeleton)
        stack = poses.stack
        n_lat = poses.grid.shape[-1]
        centres = np.moveaxis(poses.centres, -1, 1)[..., None]
        axis = np.moveaxis(np.einsum("msij,msj->msi", poses.rotations, stack.rest_tangents), -1, 1)[..., None]
        offsets = poses.grid - centres
        along = np.sum(offsets * axis, axis=1, keepdims=True) * axis
        radial = offsets - along
        muscle = (1.0 - stack.tendon)[:, None, :, None]
        centres_rel = poses.centres - poses.origins[:, None, :]
        target = self.rest_volume_mm3

        def solid(k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            grid = centres + along + (1.0 + k[:, None, None, None] * muscle) * radial
            for m in pushed:
                flat = np.moveaxis(grid[m], 0, -1).reshape(-1, 3)
                flat, _ = push_out_of_wraps(flat, wraps[m], np.repeat(poses.centres[m], n_lat, axis=0))
                grid[m] = np.moveaxis(flat.reshape(grid.shape[2], n_lat, 3), -1, 0)
            rel = grid - poses.origins[:, :, None, None]
            volume = slab_volumes(rel, centres_rel, poses.slice_normals, stack.cap_heights).sum(axis=1)
            return grid, volume

        k0 = np.zeros(len(target))
        grid, v0 = solid(k0)
        k1 = 0.5 * (target / v0 - 1.0)
        for _ in range(FIT_STEPS):
            if np.all(np.abs(v0 / target - 1.0) < FIT_TOL):
                break
            grid, v1 = solid(k1)
            slope = np.where(np.abs(v1 - v0) > 1e-12 * target, (v1 - v0) / np.where(k1 != k0, k1 - k0, 1.0), 0.0)
            step = np.where(slope != 0.0, (target - v1) / np.where(slope != 0.0, slope, 1.0), 0.0)
            k0, v0, k1 = k1, v1, k1 + step
        fitted = with_surface(poses, grid)
        factor = 1.0 + k0[:, None] * (1.0 - stack.tendon)
        fitted = dataclasses.replace(fitted, scales=poses.scales * factor)
        return fitted, self._depths(grid, skeleton)

    def _wraps(self, skeleton: SkeletonPose) -> list[list[tuple[WrapObject, np.ndarray]]]:
        """Each muscle's active wrap objects with their transforms in ``skeleton``."""
        return [
            [
                (w, skeleton.wraps[w.name])
                for w in (self.model.wrap_object(n) for n in self.model.muscle_wraps(a.muscle))
                if w.active
            ]
            for a in self.attachments
        ]

    def _depths(self, grid: np.ndarray, skeleton: SkeletonPose) -> np.ndarray:
        """Each muscle's deepest vertex inside one of its wrap objects (mm)."""
        from pipeline.skeleton import kernels

        depth = np.zeros(len(self.attachments))
        for m, ws in enumerate(self._wraps(skeleton)):
            vertices = np.ascontiguousarray(np.moveaxis(grid[m], 0, -1).reshape(-1, 3), dtype=float)
            depth[m] = max(
                (kernels.deepest(vertices, *kernel_dimensions(w), np.ascontiguousarray(g, dtype=float)) for w, g in ws),
                default=0.0,
            )
        return depth


def build_rig(
    library: Sequence,
    model: SkeletonModel,
    mapping: Mapping[str, str] | None = None,
    *,
    reference_values: Mapping[str, float] | None = None,
    lat: int = 20,
    long: int = 20,
    mode: str = "default",
    fit: bool = True,
) -> SkeletonRig:
    """Attach a library to a model (:func:`pipeline.skeleton.attach.attach_library`) and rig it."""
    from pipeline.skeleton.attach import attach_library

    attachments = attach_library(library, model, mapping, reference_values=reference_values)
    return SkeletonRig(model, attachments, lat=lat, long=long, mode=mode, fit=fit)


def play_skeleton(
    rig: SkeletonRig,
    trajectory,
    frames: int,
    *,
    progress: Callable[[str, float], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> list[tuple[float, SkeletonFrame]]:
    """Every frame of a coordinate trajectory posed on ``rig``.

    Parameters
    ----------
    rig : SkeletonRig
    trajectory : Trajectory or str
        One that drives coordinates (``joint:...`` or a coordinate CSV), or
        its SPEC string.
    frames : int
        Frames from t = 0 to t = 1.
    progress, cancelled : callable, optional, keyword-only
        Worker callbacks; cancelling raises :class:`CancelledError`.

    Returns
    -------
    list of (t, SkeletonFrame)
    """
    if isinstance(trajectory, str):
        trajectory = parse_trajectory(trajectory, drives="coordinates")
    if trajectory.drives != "coordinates":
        raise MuscleBenchError(f"trajectory {trajectory.spec!r}: expected one that drives coordinates")
    states = trajectory.frames(frames)
    out = []
    for k, (t, values) in enumerate(states):
        if cancelled is not None and cancelled():
            raise CancelledError("skeleton playback cancelled")
        out.append((t, rig.frame(values)))
        if progress is not None:
            progress(f"frame {k + 1} of {len(states)}", (k + 1) / len(states))
    return out
