"""Pose attached library muscles along a skeleton model's muscle paths.

Per frame: OpenSim poses the model at the frame's coordinate values and
gives each muscle's path (the wrapped points); the path is smoothed into a
C1 curve (its corners rounded by tangent circular arcs, :func:`path_curve`);
the muscle model poses the muscle for the curve's arc length
(:func:`pipeline.model.pose.pose_stack`: contraction, tendons, bulging and
the volume it keeps); then each slice is carried from the straight line onto
the curve, perpendicular to its tangent at the slice's arc length. The
slices' turn about the curve follows a rotation-minimising frame from the
origin's body, with the twist the insertion's body adds spread along the
length, so the origin and insertion planes ride their bodies. Carrying each
slice rigidly keeps its area, and with its centroid on the curve the bent
volume is the straight one (Pappus' theorem).

Each frame also measures how deep each posed surface cuts into the wrap
objects its path wraps over (:func:`pipeline.skeleton.wrap.wrap_depth`) and
warns above :data:`pipeline.skeleton.wrap.MAX_WRAP_DEPTH_MM`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Callable, Mapping, Sequence

import numpy as np

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.model.measures import measure_stack
from pipeline.model.pose import PoseStack, _extend, _normals_soa, pose_stack, rotation_between, stack_wireframes
from pipeline.model.trajectory import parse_trajectory
from pipeline.model.wireframe import build_wireframe
from pipeline.skeleton.attach import Attachment
from pipeline.skeleton.model import SkeletonModel, SkeletonPose
from pipeline.skeleton.wrap import MAX_WRAP_DEPTH_MM, WrapObject, wrap_depth

#: Rounds of pushing out of wrap objects and restoring each band's volume per frame.
FIT_ROUNDS = 4
#: Then rounds of pushing out and restoring the total volume (every ring alike).
FINISH_ROUNDS = 3


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _perpendicular(v: np.ndarray, axis: np.ndarray) -> np.ndarray:
    """``v`` made perpendicular to the unit ``axis`` and unit."""
    w = v - (v @ axis) * axis
    return w / np.linalg.norm(w)


def _riding(body: np.ndarray, tangent_local: np.ndarray, normal_local: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    """An end's normal riding its body: the reference end frame turned with
    the body, then by the smallest rotation taking its tangent onto the
    path's present ``tangent`` (the twist about the path is the body's)."""
    swing = rotation_between((body @ tangent_local)[None], tangent[None])[0]
    return _perpendicular(swing @ body @ normal_local, tangent)


@dataclass(frozen=True, eq=False)
class PathCurve:
    """A muscle path smoothed into a C1 curve, tabulated by arc length.

    Attributes
    ----------
    arc : (N,) ndarray
        Arc length at each table sample, 0 to :attr:`length_mm`.
    points, tangents, normals : (N, 3) ndarray
        The curve, its unit tangent and a rotation-minimising normal
        starting from ``start_normal``.
    """

    arc: np.ndarray
    points: np.ndarray
    tangents: np.ndarray
    normals: np.ndarray

    @property
    def length_mm(self) -> float:
        return float(self.arc[-1])

    def turned_to(self, start_normal: np.ndarray) -> "PathCurve":
        """The same curve with the frame starting from ``start_normal``: two
        rotation-minimising frames differ by one turn about the tangent."""
        n0 = _perpendicular(np.asarray(start_normal, float), self.tangents[0])
        angle = np.arctan2(np.cross(self.normals[0], n0) @ self.tangents[0], self.normals[0] @ n0)
        normals = np.cos(angle) * self.normals + np.sin(angle) * np.cross(self.tangents, self.normals)
        return dataclasses.replace(self, normals=normals)

    def sample(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Points, unit tangents and unit normals (perpendicular to the
        tangents) at arc lengths ``s``."""
        s = np.clip(np.asarray(s, float), 0.0, self.length_mm)
        interp = [
            np.stack([np.interp(s, self.arc, a[:, c]) for c in range(3)], axis=-1)
            for a in (self.points, self.tangents, self.normals)
        ]
        t = _unit(interp[1])
        n = interp[2] - np.sum(interp[2] * t, axis=-1, keepdims=True) * t
        return interp[0], t, _unit(n)


def _axis_rotations(axes: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """(K, 3, 3) rotations by ``angles`` about unit ``axes`` (Rodrigues)."""
    k = np.zeros((len(axes), 3, 3))
    k[:, 0, 1], k[:, 0, 2], k[:, 1, 2] = -axes[:, 2], axes[:, 1], -axes[:, 0]
    k -= np.swapaxes(k, 1, 2)
    s, c = np.sin(angles)[:, None, None], np.cos(angles)[:, None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def path_curve(
    points: np.ndarray, start_normal: np.ndarray | None = None, *, max_shortening: float = 1e-3
) -> PathCurve:
    """Smooth a path's points into a C1 curve and tabulate it by arc length.

    Each interior corner of the polyline is rounded by a circular arc
    tangent to its two segments (line, arc, line: C1), as wide as half the
    shorter segment allows, narrowed so the curve is at most
    ``max_shortening`` of the polyline's length shorter than it. The frame
    is rotation-minimising: a normal carried along the lines unchanged and
    turned about each arc's axis with its tangent.

    Parameters
    ----------
    points : (P, 3) array_like
        The path, mm (zero-length segments are dropped).
    start_normal : (3,) array_like, optional
        The normal at the start (made perpendicular to the tangent).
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
    if start_normal is None:
        start_normal = np.eye(3)[np.argmin(np.abs(dirs[0]))]
    normal = _perpendicular(np.asarray(start_normal, float), dirs[0])
    pts, tans, nors, arc = [p[0]], [dirs[0]], [normal], [0.0]
    s = 0.0
    for k in range(len(seg)):
        start_cut = d[k - 1] if k > 0 else 0.0
        end_cut = d[k] if k < len(d) else 0.0
        s += lengths[k] - start_cut - end_cut
        end = p[k + 1] - end_cut * dirs[k]
        pts.append(end)
        tans.append(dirs[k])
        nors.append(normal)
        arc.append(s)
        if k < len(d) and active[k]:
            steps = max(2, int(np.ceil(theta[k] / np.radians(5.0))))
            phi = np.linspace(0.0, theta[k], steps + 1)[1:]
            rot = _axis_rotations(np.repeat(axes[k][None], len(phi), axis=0), phi)
            centre = end + radius[k] * np.cross(axes[k], dirs[k])
            pts.extend(centre + rot @ (end - centre))
            tans.extend(rot @ dirs[k])
            nors.extend(rot @ normal)
            arc.extend(s + radius[k] * phi)
            s += radius[k] * theta[k]
            normal = rot[-1] @ normal
        elif k < len(d) and bend[k]:
            # An unrounded corner (a reversal): the frame turns there at once.
            normal = _perpendicular(normal, dirs[k + 1])
    return PathCurve(arc=np.array(arc), points=np.array(pts), tangents=np.array(tans), normals=np.array(nors))


def band_volumes(grid: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Volume between consecutive slices of closed muscle surfaces.

    Parameters
    ----------
    grid : (M, 3, S, L) ndarray
        Component-first posed grids (as :class:`~pipeline.model.pose.PoseStack` holds them).
    centres : (M, S, 3) ndarray
        Slice centres, the apexes of the fans that close each band.

    Returns
    -------
    (M, S - 1) ndarray
        mm^3; each row sums to the closed surface's volume (the fans
        inside cancel), by tetrahedra from each band's first centre.
    """
    v = np.moveaxis(grid, 1, -1) - centres[:, :, None, :]
    apex = (centres[:, 1:] - centres[:, :-1])[:, :, None, :]
    p00, p10 = v[:, :-1], v[:, 1:] + apex
    p01, p11 = np.roll(p00, -1, axis=2), np.roll(p10, -1, axis=2)
    side = np.einsum("mslc,mslc->msl", p00, np.cross(p01 - p10, p11)).sum(axis=2)
    cap = np.einsum("mslc,mslc->msl", np.broadcast_to(apex, p10.shape), np.cross(p10, p11)).sum(axis=2)
    return (side + cap) / 6.0


def push_out_of_wraps(
    vertices: np.ndarray,
    wraps: Sequence[tuple[WrapObject, np.ndarray]],
    centres: np.ndarray | None = None,
) -> tuple[np.ndarray, float]:
    """Vertices inside any of ``wraps`` moved onto its surface along its
    outward normal; returns them and the deepest depth found before.

    With ``centres`` (for each vertex, its slice's point on the path), a
    vertex whose path point is itself more than :data:`MAX_WRAP_DEPTH_MM`
    inside the object stays: OpenSim lets a path cross a wrap object outside
    its active quadrant (or start inside it), and a slice there cannot be
    pushed out around the path.
    """
    out = np.array(vertices, float)
    deepest = 0.0
    for wrap, ground in wraps:
        depth, normal = wrap_depth(out, wrap, ground)
        if centres is not None:
            depth[wrap_depth(centres, wrap, ground)[0] > MAX_WRAP_DEPTH_MM] = 0.0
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
    mode : {"default", "thesis"}
        The muscle model's mode.
    fit : bool
        Push the surfaces out of their wrap objects and keep their closed
        volume (:meth:`_fit`); off, the slices are only carried onto the
        curve (a baseline for the benchmark).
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
        self.model = model
        self.attachments = tuple(attachments)
        self.mode = mode
        self.fit = fit
        self.wireframes = [build_wireframe(a.registered, lat=lat, long=long) for a in self.attachments]
        self.stack = stack_wireframes(self.wireframes)
        self._rest_dir = self.stack.direction
        rest = pose_stack(
            self.stack,
            np.zeros((len(self.wireframes), 3)),
            self.stack.rest_length[:, None] * self.stack.direction,
            mode=mode,
        )
        #: (M,) mm^3: the closed surface's volume of each muscle straight at its rest length.
        self.rest_volume_mm3 = band_volumes(rest.grid, rest.centres).sum(axis=1)
        helper = np.eye(3)[np.argmin(np.abs(self._rest_dir), axis=1)]
        self._rest_normal = _unit(np.cross(self._rest_dir, helper))
        self._origin_local, self._insertion_local = [], []
        for m, a in enumerate(self.attachments):
            ref = a.reference
            path = ref.paths[a.muscle]
            t0 = path_curve(path.points).tangents[0]
            u0 = rotation_between(self._rest_dir[m][None], t0[None])[0] @ self._rest_normal[m]
            curve = path_curve(path.points, u0)
            r_o = ref.frames[path.origin_frame][:3, :3]
            r_i = ref.frames[path.insertion_frame][:3, :3]
            # Each end's tangent and normal in its body's frame: the end rides the body.
            self._origin_local.append((r_o.T @ curve.tangents[0], r_o.T @ curve.normals[0]))
            self._insertion_local.append((r_i.T @ curve.tangents[-1], r_i.T @ curve.normals[-1]))

    @property
    def names(self) -> list[str]:
        return [a.library for a in self.attachments]

    def curves(self, skeleton: SkeletonPose) -> list[PathCurve]:
        """Each attached muscle's path at ``skeleton`` as a curve whose frame
        starts from the origin body's."""
        out = []
        for m, a in enumerate(self.attachments):
            path = skeleton.paths[a.muscle]
            curve = path_curve(path.points)
            start = _riding(skeleton.frames[path.origin_frame][:3, :3], *self._origin_local[m], curve.tangents[0])
            out.append(curve.turned_to(start))
        return out

    def frame(self, values: Mapping[str, float] | None = None) -> SkeletonFrame:
        """Pose the model at ``values`` and the muscles along its paths."""
        skeleton = self.model.pose(values or {})
        curves = self.curves(skeleton)
        m_count = len(self.attachments)
        lengths = np.array([c.length_mm for c in curves])
        straight = pose_stack(
            self.stack,
            np.zeros((m_count, 3)),
            lengths[:, None] * self._rest_dir,
            mode=self.mode,
        )
        positions = straight.positions
        n_long = positions.shape[1]
        carry = np.empty((m_count, n_long, 3, 3))
        points = np.empty((m_count, n_long, 3))
        for m, (a, curve) in enumerate(zip(self.attachments, curves)):
            path = skeleton.paths[a.muscle]
            c, t, n = curve.sample(positions[m])
            rotation = skeleton.frames[path.insertion_frame][:3, :3]
            end_n = _riding(rotation, *self._insertion_local[m], curve.tangents[-1])
            twist = np.arctan2(np.cross(curve.normals[-1], end_n) @ curve.tangents[-1], curve.normals[-1] @ end_n)
            angle = twist * positions[m] / curve.length_mm
            b = np.cross(t, n)
            n = np.cos(angle)[:, None] * n + np.sin(angle)[:, None] * b
            b = np.cross(t, n)
            rest = np.stack(
                [self._rest_dir[m], self._rest_normal[m], np.cross(self._rest_dir[m], self._rest_normal[m])], axis=-1
            )
            carry[m] = np.stack([t, n, b], axis=-1) @ rest.T
            points[m] = c
        # Each slice of the straight pose (its ring about position * direction) carried onto the curve.
        on_line = positions[..., None] * self._rest_dir[:, None, :]
        grid = np.einsum("msij,mjsl->misl", carry, straight.grid - np.moveaxis(on_line, -1, 1)[..., None])
        grid += np.moveaxis(points, -1, 1)[..., None]
        centres = np.einsum("msij,msj->msi", carry, straight.centres - on_line) + points
        if self.fit:
            grid, depth = self._fit(grid, centres, points, straight, skeleton)
        else:
            depth = self._depths(grid, skeleton)
        origins, insertions = points[:, 0].copy(), points[:, -1].copy()
        relative = _extend(grid - origins[:, :, None, None])
        poses = dataclasses.replace(
            straight,
            origins=origins,
            insertions=insertions,
            relative=relative,
            grid=grid,
            normal_grid=_normals_soa(relative),
            centres=centres,
            rotations=carry @ straight.rotations,
            slice_normals=np.einsum("msij,msj->msi", carry, straight.slice_normals),
        )
        measures = measure_stack(poses)
        warnings = [w for ws in poses.warnings for w in ws]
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
            opensim_length_mm=np.array([skeleton.paths[a.muscle].length_mm for a in self.attachments]),
            length_mm=lengths,
            volume_mm3=np.array([mm.volume_mm3 for mm in measures]),
            wrap_depth_mm=depth,
            warnings=tuple(warnings),
        )

    def _fit(
        self, grid: np.ndarray, centres: np.ndarray, on_path: np.ndarray, straight: PoseStack, skeleton: SkeletonPose
    ):
        """Keep the carried surfaces out of their wrap objects and their
        volume the straight pose's.

        Vertices inside a wrap object of the muscle's path go onto its
        surface (the muscle lies on the bone), unless the path itself runs
        inside there (``on_path``: each slice's point on the curve, see
        :func:`push_out_of_wraps`); then each slice's ring is
        scaled about its centre so the volume between slices is the
        straight pose's (mean of the ratios of its two bands), which undoes
        both the volume pressed out at the bone and the chords' shortening
        of bent bands; :data:`FIT_ROUNDS` rounds. Then :data:`FINISH_ROUNDS`
        rounds of the push out and one scale of every ring alike so the
        closed surface holds :attr:`rest_volume_mm3` (the bands keep the
        model's distribution of the bulge, the total is the rest volume). Returns the grids and each
        muscle's remaining depth, measured last.
        """
        wraps = self._wraps(skeleton)
        target = band_volumes(straight.grid, straight.centres)
        target *= (self.rest_volume_mm3 / target.sum(axis=1))[:, None]
        grid = np.array(grid)
        c = np.moveaxis(centres, -1, 1)[..., None]
        n_lat = grid.shape[-1]

        def push(grid):
            for m, ws in enumerate(wraps):
                if ws:
                    shape = grid[m].shape
                    flat = np.moveaxis(grid[m], 0, -1).reshape(-1, 3)
                    flat, _ = push_out_of_wraps(flat, ws, np.repeat(on_path[m], n_lat, axis=0))
                    grid[m] = np.moveaxis(flat.reshape(shape[1], shape[2], 3), -1, 0)
            return grid

        def keep_total(grid):
            volume = band_volumes(grid, centres).sum(axis=1)
            total = np.sqrt(np.where(volume > 0, self.rest_volume_mm3 / np.where(volume > 0, volume, 1.0), 1.0))
            return c + total[:, None, None, None] * (grid - c)

        for _ in range(FIT_ROUNDS):
            grid = push(grid)
            bands = band_volumes(grid, centres)
            # A band folded or pressed flat (no volume left) is left as it is;
            # the others change by at most a factor of two a round.
            ratio = np.where(bands > 1e-6 * np.abs(target), target / np.where(bands > 0, bands, 1.0), 1.0)
            ratio = np.clip(ratio, 0.5, 2.0)
            area = np.empty(centres.shape[:2])
            area[:, 0], area[:, -1] = ratio[:, 0], ratio[:, -1]
            area[:, 1:-1] = 0.5 * (ratio[:, :-1] + ratio[:, 1:])
            grid = c + np.sqrt(np.clip(area, 0.0, None))[:, None, :, None] * (grid - c)
        for _ in range(FINISH_ROUNDS):
            grid = push(grid)
            grid = keep_total(grid)
        return grid, self._depths(grid, skeleton)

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
        depth = np.zeros(len(self.attachments))
        for m, ws in enumerate(self._wraps(skeleton)):
            vertices = np.moveaxis(grid[m], 0, -1).reshape(-1, 3)
            depth[m] = max((float(wrap_depth(vertices, w, g)[0].max()) for w, g in ws), default=0.0)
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
