"""The dynamic muscle model, the thesis' ``domuscles`` (thesis 4.4 to 4.7):
pose a wireframe for a new origin and insertion.

Per frame and muscle: slices are placed along the new line of action
(contraction, tendon keeping its length), their radii scaled so each slice's
area times depth is kept (bulging), their planes rotated by the end patches'
rotations distributed over the length, then normals by the thesis' 3x3 rule
and the Table 4.1 materials mixed by tendon value.

Posing is vectorised over slices, vertices and muscles: muscles of one
resolution are stacked (:func:`stack_wireframes`) and posed together
(:func:`pose_stack`); :func:`pose` is the one-muscle form. This module holds
the two modes' posing; the pieces it is made of live beside it, each
importing only those below it: :mod:`~pipeline.model.rotations`,
:mod:`~pipeline.model.materials`, :mod:`~pipeline.model.normals`,
:mod:`~pipeline.model.line_of_action`, :mod:`~pipeline.model.slabs`,
:mod:`~pipeline.model.stack`, :mod:`~pipeline.model.bulge`,
:mod:`~pipeline.model.crossing` and :mod:`~pipeline.model.posed`.
"""

from __future__ import annotations

import dataclasses
from functools import lru_cache
from typing import Sequence

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle
from pipeline.model.bulge import bulge_scales, slab_polynomials, slab_values, solve_bulge
from pipeline.model.crossing import TURN_SHARES, _crossing, fan_limited
from pipeline.model.line_of_action import (
    _along,
    _arc_table,
    _hermite_offset,
    _path_curves,
    centre_tangents,
    hermite_tangents,
)
from pipeline.model.materials import load_materials
from pipeline.model.normals import _extend, _normals_soa
from pipeline.model.posed import Pose, PoseStack
from pipeline.model.rotations import (
    _cross,
    _end_matrices,
    _end_rotations,
    _rodrigues,
    _rotation_between_far,
    _slice_rotations,
    rotation_between,
)
from pipeline.model.slabs import padded_slab_volumes
from pipeline.model.stack import WireframeStack, stack_wireframes
from pipeline.model.wireframe import Wireframe, slice_depths

__all__ = [
    "MODES",
    "Pose",
    "PoseStack",
    "WireframeStack",
    "load_materials",
    "pose",
    "pose_stack",
    "pose_to_points",
    "stack_wireframes",
    "with_surface",
]


MODES = ("default", "thesis")


def pose_stack(
    stack: WireframeStack,
    origins: np.ndarray,
    insertions: np.ndarray,
    *,
    origin_rotations=None,
    insertion_rotations=None,
    mode: str = "default",
    paths: Sequence[np.ndarray | None] | None = None,
    out: PoseStack | None = None,
) -> PoseStack:
    """Pose stacked muscles for new origins and insertions.

    Default mode: the line of action is a curve from origin to insertion
    that leaves the origin along the rest line's (rotated) tangent there and
    reaches the insertion along the insertion's
    (:func:`~pipeline.model.line_of_action.hermite_curve`, the rest line
    being the smooth Hermite curve that best fits the rest slice centres,
    :func:`~pipeline.model.line_of_action.fitted_end_tangents`, plus the
    centres' own bow off it carried with the ends' rotations), or the given
    ``paths``. Slices are placed along its arc length by the contraction
    (tendon keeping its length), turned by the smallest rotation that takes
    the smooth curve's rest tangent at each slice to its posed tangent (a
    path's own tangent) after the ends' rotations are shared out by arc
    length, so slices wandering sideways off the line do not swing against
    each other, and their radii scaled: first each slice by
    its change of depth (:func:`~pipeline.model.bulge.bulge_scales`, tendon rigid), then the
    muscle part of every slice by one factor per muscle, the root of a cubic
    (:func:`~pipeline.model.bulge.slab_polynomials`, :func:`~pipeline.model.bulge.solve_bulge`), so that the closed
    surface (:func:`~pipeline.model.slabs.slab_volumes`, end caps included) keeps its rest volume.
    Radii scale in each slice's own plane, so slices tilted off the line stay
    flat. Where consecutive slices would cross inside the muscle (a bend too
    tight for a wide muscle), its slices turn less of the way from the ends'
    shared-out rotations towards the tangent (:data:`~pipeline.model.crossing.TURN_SHARES`, keeping
    the share whose slices reach least past each other's planes); slices
    that still cross give a warning naming the muscle.

    Parameters
    ----------
    stack : WireframeStack
        From :func:`stack_wireframes`.
    origins, insertions : (M, 3) array_like
        New ends, mm.
    origin_rotations, insertion_rotations : None, a rotation, or M of them
        Rotation of each attachment patch from its rest orientation, world
        axes (3x3 matrices or :class:`scipy.spatial.transform.Rotation`). A
        ``None`` entry: in default mode the patch keeps its rest orientation
        (the bone holds it), in thesis mode it follows the line of action.
        The end slice ends up rotated by it; the slices between get the
        rotations distributed by their fraction of length from the origin.
    mode : {"default", "thesis"}
        Thesis: the thesis' formulas (a straight line of action, every slice
        bulging by ``sqrt(depth0 / depth)``, Euler angles interpolated).
        Default: as above.
    paths : sequence of (P, 3) array_like or None, optional
        Default mode: one entry per muscle, ``None`` or a polyline in world mm
        from that muscle's origin to its insertion. The line of action then
        follows it (a Cardinal spline through its points, C1), slices are
        placed along its arc length perpendicular to its tangent (as at rest)
        and the volume is kept as above. Thesis mode rejects paths.
    out : PoseStack, optional
        A previous result of the same stack that the caller is done with: its
        grids are overwritten and reused (as numpy's ``out=``), which spares
        the page faults of fresh arrays in a frame loop. Views of it, and
        measures made from it, change with it.

    Returns
    -------
    PoseStack

    Raises
    ------
    MuscleBenchError
        Bad mode, NaN or infinite positions, origin equal to insertion,
        wrong shapes or rotations.
    """
    from pipeline.model import kernels

    if mode not in MODES:
        raise MuscleBenchError(f"pose: expected mode one of {MODES}, got {mode!r}")
    m = len(stack.wireframes)
    o = np.asarray(origins, float).reshape(-1, 3) if np.size(origins) else np.empty((0, 3))
    i = np.asarray(insertions, float).reshape(-1, 3) if np.size(insertions) else np.empty((0, 3))
    if o.shape != (m, 3) or i.shape != (m, 3):
        raise MuscleBenchError(f"pose: expected origins and insertions of shape ({m}, 3), got {o.shape} and {i.shape}")
    bad = ~(np.isfinite(o).all(axis=1) & np.isfinite(i).all(axis=1))
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise MuscleBenchError(
            f"pose {stack.wireframes[k].name!r}: expected finite origin and insertion, got {o[k].tolist()} "
            f"and {i[k].tolist()}"
        )
    o, i = np.ascontiguousarray(o), np.ascontiguousarray(i)
    line = i - o
    length = np.linalg.norm(line, axis=1)
    short = length < 1e-9
    if np.any(short):
        k = int(np.flatnonzero(short)[0])
        raise MuscleBenchError(
            f"pose {stack.wireframes[k].name!r}: expected origin and insertion apart, got both at {o[k].tolist()}"
        )
    direction = line / length[:, None]
    r_o = _end_rotations(origin_rotations, m, "origin rotation")
    r_i = _end_rotations(insertion_rotations, m, "insertion rotation")
    if mode == "default":
        return PoseStack(
            stack=stack, mode=mode, origins=o, insertions=i, **_pose_default(stack, o, i, r_o, r_i, paths, out)
        )
    if paths is not None and any(p is not None for p in paths):
        raise MuscleBenchError("pose: expected no paths in thesis mode (its line of action is straight)")

    positions = stack.placement[:, 0] + stack.placement[:, 1] * length[:, None]
    warnings: list[tuple[str, ...]] = [()] * m
    folded = np.any(np.diff(positions, axis=1) <= 0, axis=1)
    if np.any(folded):
        for k in np.flatnonzero(folded).tolist():
            warnings[k] = (
                f"{stack.wireframes[k].name}: the tendons ({stack.tendon_length[k]:.2f} mm at rest) do not fit in the "
                f"new length {length[k]:.2f} mm; every slice was scaled to it",
            )
        positions[folded] = stack.rest_positions[folded] * (length[folded] / stack.rest_length[folded])[:, None]
    depths = slice_depths(positions)
    scales = bulge_scales(stack.rest_depths / depths, stack.tendon, mode)

    line_rotation = rotation_between(stack.direction, direction)
    centres_rel = positions[..., None] * direction[:, None, :] + stack.offsets @ np.swapaxes(line_rotation, 1, 2)
    n_long, n_lat = positions.shape[1], stack.in_plane.shape[-1]
    ext, grid, normal_grid = _buffers(stack, out, m, n_long, n_lat)
    if all(r is None for r in r_o + r_i):
        rotations = np.broadcast_to(line_rotation[:, None], (m, n_long, 3, 3))
    else:
        start = np.stack([line_rotation[k] if r is None else r for k, r in enumerate(r_o)])
        end = np.stack([line_rotation[k] if r is None else r for k, r in enumerate(r_i)])
        rotations = _slice_rotations(start, end, positions / length[:, None], mode)
    kernels.place_thesis(
        np.ascontiguousarray(rotations),
        scales,
        stack.in_plane,
        stack.off_plane,
        np.ascontiguousarray(centres_rel),
        ext,
    )
    kernels.pad(ext, grid, o)
    kernels.normals(ext, normal_grid)
    slice_normals = np.einsum("msij,msj->msi", rotations, stack.rest_normals)
    arc = np.linalg.norm(np.diff(centres_rel, axis=1), axis=2).sum(axis=1)
    volumes = padded_slab_volumes(ext, centres_rel, slice_normals, stack.cap_heights)
    poses = PoseStack(
        stack=stack,
        mode=mode,
        origins=o,
        insertions=i,
        relative=ext,
        grid=grid,
        normal_grid=normal_grid,
        centres=centres_rel + o[:, None, :],
        rotations=rotations,
        positions=positions,
        depths=depths,
        scales=scales,
        slice_normals=slice_normals,
        warnings=tuple(warnings),
        lengths=arc,
        slab_volumes=volumes,
    )
    return poses


def _pose_default(stack, o, i, r_o, r_i, paths, out):
    """Default-mode posing (see :func:`pose_stack`)."""
    from pipeline.model import kernels

    m, n_long, n_lat = len(stack.wireframes), stack.axial.shape[2], stack.axial.shape[3]
    names = stack.names
    rot_o, rot_i = _end_matrices(r_o), _end_matrices(r_i)
    t0 = np.einsum("mij,mj->mi", rot_o, stack.line_tangents[:, 0])
    t1 = np.einsum("mij,mj->mi", rot_i, stack.line_tangents[:, -1])
    if all(r is None for r in r_o + r_i):
        twist = np.zeros((m, 3))
    else:
        twist = kernels.rotation_vectors(np.ascontiguousarray(rot_i @ np.swapaxes(rot_o, 1, 2)))
    sigma = stack.dense_sigma
    offsets = stack.dense_offsets
    if any(r is not None for r in r_o):
        offsets = np.einsum("mij,mnj->mni", rot_o, offsets)
    turned = np.any(twist != 0.0)
    if turned:
        offsets = kernels.rotate_shared(sigma, twist, np.ascontiguousarray(offsets))
    curve = _hermite_offset(o, i, t0, t1, stack.dense_basis, offsets)
    given = _path_curves(paths, m, o, i, sigma.shape[1], names)
    for k, c in given.items():
        curve[k] = c
    arc = _arc_table(curve)
    length = arc[:, -1]
    warnings: list[list[str]] = [[] for _ in range(m)]
    targets = stack.arc_placement[:, 0] + stack.arc_placement[:, 1] * length[:, None]
    folded = np.any(np.diff(targets, axis=1) <= 0, axis=1)
    for k in np.flatnonzero(folded):
        warnings[k].append(
            f"{names[k]}: the tendons ({stack.tendon_length[k]:.2f} mm at rest) do not fit in the new length "
            f"{length[k]:.2f} mm; every slice was scaled to it"
        )
        targets[k] = stack.arc_positions[k] * (length[k] / stack.arc_length[k])
    placed = _along(np.concatenate([curve, sigma[..., None]], axis=2), arc, targets)
    centres = np.ascontiguousarray(placed[..., :3])
    # slices turn with the smooth curve's tangent (the bow carried along), a
    # given path's slices with the path's own
    tangents = hermite_tangents(o, i, t0, t1, placed[..., 3])
    rest_tangents = np.array(stack.line_tangents)
    for k in given:
        tangents[k] = centre_tangents(centres[k : k + 1])[0]
        ends = curve[k, [1, -1]] - curve[k, [0, -2]]
        tangents[k, [0, -1]] = ends / np.linalg.norm(ends, axis=1, keepdims=True)
        rest_tangents[k] = stack.rest_tangents[k]
    fractions = targets / length[:, None]
    if turned:
        base = kernels.shared_rotations(fractions, twist, np.ascontiguousarray(rot_o))
    else:
        base = np.broadcast_to(rot_o[:, None], (m, n_long, 3, 3))
    base = np.ascontiguousarray(base)
    rotations, far = kernels.turned_onto(base, rest_tangents, np.ascontiguousarray(tangents))
    if np.any(far):
        carried = np.einsum("nij,nj->ni", base[far], rest_tangents[far])
        rotations[far] = _rotation_between_far(carried, tangents[far]) @ base[far]
    depths = slice_depths(targets)
    depth_ratio = stack.arc_depths / depths
    scales = bulge_scales(depth_ratio, stack.tendon, "default")
    rotations = fan_limited(
        rotations,
        centres,
        stack.rest_normals,
        stack.rest_fan,
        stack.radial,
        scales,
        stack.rest_radius * np.maximum(scales, 1.0),
        stack.axial,
    )
    centres_rel = centres - o[:, None, :]
    bulged, level, steer = scales, np.zeros(m, int), None
    counts = np.full((m, len(TURN_SHARES)), np.inf)
    settled = np.zeros(m, bool)
    while True:
        frames, normals = kernels.frames_and_normals(
            np.ascontiguousarray(rotations), stack.rest_frames, stack.rest_normals
        )
        shape = bulged * (1.0 - stack.tendon)
        coefficients = slab_polynomials(frames, centres_rel, stack)
        x, error = solve_bulge(coefficients, bulged, shape, stack.rest_slab_volumes.sum(axis=1))
        scales = bulged + x[:, None] * shape
        depth = np.where(stack.rest_crossing, -np.inf, _crossing(frames, centres_rel, normals, scales, stack))
        crossing = depth >= 0.0
        pairs = crossing.sum(axis=1)
        counts[np.arange(m), level] = np.maximum(depth, 0.0).max(axis=1)
        change = (pairs > 0) & ~settled & (level < len(TURN_SHARES) - 1)
        if np.any(change):
            level[change] += 1
        else:
            # every share tried: each muscle keeps the one whose slices reach least past each other
            best = np.argmin(counts, axis=1)
            change = (pairs > 0) & ~settled & (best != level)
            settled |= pairs > 0
            if not np.any(change):
                break
            level[change] = best[change]
        # slices that cross turn less of the way from the ends' shared-out
        # rotations towards the line's tangent, as a wide muscle must
        if steer is None:
            rotations = np.array(rotations)
            steer = kernels.rotation_vectors((rotations @ np.swapaxes(base, 2, 3)).reshape(-1, 3, 3))
            steer = steer.reshape(m, n_long, 3)
        share = np.array(TURN_SHARES)[level[change]]
        rotations[change] = _rodrigues(share[:, None, None] * steer[change]) @ base[change]
    volumes = slab_values(coefficients, scales)
    for k in np.flatnonzero(error > 1e-5):
        warnings[k].append(f"{names[k]}: volume kept only to {100 * error[k]:.3g}%")
    for k in np.flatnonzero(crossing.any(axis=1)):
        pairs = np.flatnonzero(crossing[k])
        warnings[k].append(
            f"{names[k]}: slices {pairs[0]} and {pairs[0] + 1}"
            + (f" (and {len(pairs) - 1} more pairs)" if len(pairs) > 1 else "")
            + " cross inside the muscle: the bend is too tight for its width"
        )
    ext, grid, normal_grid = _buffers(stack, out, m, n_long, n_lat)
    kernels.place_default(frames, scales, centres_rel, stack.local, ext)
    kernels.pad(ext, grid, o)
    kernels.normals(ext, normal_grid)
    return dict(
        relative=ext,
        grid=grid,
        normal_grid=normal_grid,
        centres=centres,
        rotations=rotations,
        positions=targets,
        depths=depths,
        scales=scales,
        slice_normals=normals,
        warnings=tuple(tuple(w) for w in warnings),
        lengths=length,
        slab_volumes=volumes,
    )


def _buffers(stack: WireframeStack, out: PoseStack | None, m: int, n_long: int, n_lat: int):
    """The padded relative grid, the grid and the normals a pose writes:
    ``out``'s when it is a pose of ``stack``, else fresh."""
    if out is not None and out.stack is stack:
        return out.relative, out.grid, out.normal_grid
    return np.empty((m, 3, n_long + 2, n_lat + 2)), np.empty((m, 3, n_long, n_lat)), np.empty((m, 3, n_long, n_lat))


@lru_cache(maxsize=64)
def _single_stack(wireframe: Wireframe) -> WireframeStack:
    return stack_wireframes([wireframe])


def pose(
    wireframe: Wireframe,
    origin: np.ndarray,
    insertion: np.ndarray,
    *,
    origin_rotation=None,
    insertion_rotation=None,
    mode: str = "default",
    path: np.ndarray | None = None,
) -> Pose:
    """Pose one muscle for a new origin and insertion.

    See :func:`pose_stack` for the parameters; rotations are single 3x3
    matrices or :class:`scipy.spatial.transform.Rotation` (or ``None``),
    ``path`` one centreline (or ``None``).

    Examples
    --------
    >>> from pipeline.model.synthetic_library import make_synthetic_library
    >>> from pipeline.model.wireframe import build_wireframe
    >>> wf = build_wireframe(make_synthetic_library(1)[0], lat=15, long=15)
    >>> p = pose(wf, wf.origin, wf.origin + 1.2 * (wf.insertion - wf.origin))
    >>> round(p.chord_mm / wf.rest_length_mm, 6)
    1.2
    """
    return pose_stack(
        _single_stack(wireframe),
        np.asarray(origin, float)[None],
        np.asarray(insertion, float)[None],
        origin_rotations=None if origin_rotation is None else [origin_rotation],
        insertion_rotations=None if insertion_rotation is None else [insertion_rotation],
        mode=mode,
        paths=None if path is None else [path],
    ).poses[0]


def pose_to_points(p: Pose) -> PointsMuscle:
    """The posed muscle as a ``.points`` muscle: one plane per posed slice.

    Each plane's points are the slice's vertices with the first repeated at
    the end (the thesis' file layout), its offset their mean, its centroid
    the area-weighted centroid of the slice's fan tessellation, its matrix
    the posed slice frame (rows: reference axis, second axis, normal) and
    its tendon value the slice's.
    """
    frames = p.rotations @ np.swapaxes(p.wireframe.frames, 1, 2)
    planes = []
    for s in range(p.vertices.shape[0]):
        ring = p.vertices[s]
        normal = frames[s][:, 2]
        a, b = ring - p.centres[s], np.roll(ring, -1, axis=0) - p.centres[s]
        areas = 0.5 * _cross(a, b) @ normal
        centroid = p.centres[s] + (areas[:, None] * (a + b) / 3.0).sum(axis=0) / areas.sum()
        matrix = np.eye(4)
        matrix[:3, :3] = frames[s].T
        points = np.vstack([ring, ring[:1]])
        planes.append(
            Plane(
                points=points, offset=points.mean(axis=0), matrix=matrix, centroid=centroid, tendon=float(p.tendon[s])
            )
        )
    return PointsMuscle(name=p.name, planes=planes)


def with_surface(poses: PoseStack, grid: np.ndarray) -> PoseStack:
    """``poses`` with its surfaces moved to ``grid``, its line of action and
    slice planes kept: the padded relative grid, the normals and the slab
    volumes (:func:`~pipeline.model.slabs.slab_volumes`, end caps included) follow the new grid.

    For callers that move posed vertices themselves (off a bone, say) and
    then measure the solid as the model does.

    Parameters
    ----------
    poses : PoseStack
    grid : (M, 3, S, L) array_like
        Component-first posed grids, world mm.
    """
    grid = np.array(grid, float)
    if grid.shape != poses.grid.shape:
        raise MuscleBenchError(f"pose: expected a grid of shape {poses.grid.shape}, got {grid.shape}")
    ext = _extend(grid - poses.origins[:, :, None, None])
    centres_rel = poses.centres - poses.origins[:, None, :]
    volumes = padded_slab_volumes(ext, centres_rel, poses.slice_normals, poses.stack.cap_heights)
    return dataclasses.replace(poses, relative=ext, grid=grid, normal_grid=_normals_soa(ext), slab_volumes=volumes)
