"""Automatic slicing: N planes at equal arc length along a muscle's smoothed centreline.

The planes' centroids refit the centreline until they stop moving. The end
planes sit near the tips, each where the end cap the model puts over it (a
cone of a fixed share of its area times a fixed fraction of the line) holds
the surface's volume beyond it, so the model built from the planes holds the
whole surface's volume; a tip whose area falls linearly gets its plane about
5% of the tip-to-tip length inside it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.geometry import loop_moments
from pipeline.io.points import Plane, PointsMuscle
from pipeline.slicing.axis import principal_axis
from pipeline.slicing.centreline import END_STEPS, SAMPLES, Centreline, fit_centreline
from pipeline.slicing.planes import (
    MeshSlice,
    Surface,
    check_slice_order,
    cut_plane,
    line_of_action,
    plane_loops,
    prepare_surface,
    unit_vector,
)

#: The model's end caps (:data:`pipeline.model.wireframe.TIP_FRACTION` and
#: :data:`~pipeline.model.wireframe.TIP_SHAPE`; slicing may not import the
#: model): the cone over an end plane holds ``TIP_SHAPE`` times its area
#: times ``TIP_FRACTION`` of the line between the end planes.
TIP_FRACTION = 0.05 / 0.9
TIP_SHAPE = 0.5
#: End planes are looked for up to this fraction of the tip-to-tip length
#: from each tip (about four times a linear tip's depth).
END_REACH = 0.2


@dataclass(frozen=True)
class AutoSliceParams:
    """Options of :func:`auto_slice`, checked on creation.

    Attributes
    ----------
    n_planes : int
        Number of planes, >= 2.
    origin : {"superior", "inferior"}
        Which end comes first (the origin): the one with the larger z
        (superior, the default) or the smaller.
    tol_mm : float
        Refinement stops when no centroid moves more than this, > 0.
    max_iter : int
        At most this many refinements, >= 1.
    size : float
        Scale of the plane matrices, > 0.
    degree : int
        Degree of the polynomial (in chord length) that smooths the first
        centreline, through slab centroids of the surface, 1 to 9.
    smoothing : float
        Weight of the bending penalty of the refined centreline, >= 0
        (see :func:`auto_slice`); larger is straighter. Bending is penalised
        by the tilt it gives the planes across each section (``r^2`` times
        the curvature, ``r`` the section radius but not less than the
        muscle's area-weighted mean one, so thin tips bend no more easily
        than the body): a thin bent tube's centroids stay on its arc, while
        a wide muscle's centreline does not follow the sideways steps of its
        centroids where a neighbour or a bone clips it, which would tilt its
        wide planes into each other.
    axis_weight : float
        With an ``axis`` given to :func:`auto_slice`, the weight of the
        penalty on the centreline's local tilt away from the muscle's
        overall direction in the stack (``r^2`` times the squared sine of the
        tilt, against the centroids' misfit), >= 0. That direction is the
        area-weighted line through the centroids of the surface's sections
        across the axis, which are fixed planes; the refined centreline's
        area-weighted mean tangent is held parallel to it. A muscle wider
        than about a third of its length has no stable perpendicular: tilted
        planes reach towards its belly on one side and its tip on the other,
        so their centroids slide the way that tilts the refitted line
        further; the mean-tangent condition stops that turn. Pulling towards
        the axis itself would tilt a muscle whose line is off the axis, and
        with no penalty a thin origin's planes follow its sideways centroids.
        When some plane across the axis cuts the surface in two or more
        pieces (a muscle bending back along the axis) there is no such
        direction: the penalty then pulls towards the axis itself, without
        the mean-tangent condition, and the result carries a warning.
    """

    n_planes: int
    origin: str = "superior"
    tol_mm: float = 0.1
    max_iter: int = 20
    size: float = 1.0
    degree: int = 4
    smoothing: float = 3.0
    axis_weight: float = 1.0

    def __post_init__(self):
        checks = [
            (isinstance(self.n_planes, (int, np.integer)) and self.n_planes >= 2, "n_planes >= 2", self.n_planes),
            (self.origin in ("superior", "inferior"), "origin 'superior' or 'inferior'", self.origin),
            (math.isfinite(self.tol_mm) and self.tol_mm > 0, "tol_mm > 0", self.tol_mm),
            (isinstance(self.max_iter, (int, np.integer)) and self.max_iter >= 1, "max_iter >= 1", self.max_iter),
            (math.isfinite(self.size) and self.size > 0, "size > 0", self.size),
            (isinstance(self.degree, (int, np.integer)) and 1 <= self.degree <= 9, "degree from 1 to 9", self.degree),
            (math.isfinite(self.smoothing) and self.smoothing >= 0, "smoothing >= 0", self.smoothing),
            (math.isfinite(self.axis_weight) and self.axis_weight >= 0, "axis_weight >= 0", self.axis_weight),
        ]
        for ok, expected, got in checks:
            if not ok:
                raise MuscleBenchError(f"auto-slice: expected {expected}, got {got!r}")


@dataclass(frozen=True)
class AutoSliceResult:
    """The planes :func:`auto_slice` placed.

    Attributes
    ----------
    slices : list of MeshSlice
        Origin to insertion.
    iterations : int
        Refinements made.
    history : list of dict
        Per refinement: ``iteration``, ``max_move_mm`` (the largest move of
        a plane inside its cross-section: the shift of its origin plus the
        section's radius times the change of its unit normal), ``length_mm``
        (tip to tip along the centreline).
    converged : bool
        Whether the last move was under the tolerance.
    centreline : (M, 3) ndarray
        The final smoothed centreline, tip to tip, origin first.
    """

    slices: list[MeshSlice]
    iterations: int
    history: list[dict]
    converged: bool
    centreline: np.ndarray
    warnings: tuple[str, ...] = field(default=())

    @property
    def planes(self) -> list[Plane]:
        """The slices as ``.points`` planes (tendon 0)."""
        return [s.to_plane() for s in self.slices]

    @property
    def line_of_action(self) -> np.ndarray:
        """(P, 3) centroids, origin to insertion."""
        return line_of_action(self.slices)

    def to_muscle(self, name: str, tendon=None) -> PointsMuscle:
        """A :class:`PointsMuscle` of these slices, with per-plane tendon
        fractions (default all 0)."""
        t = np.zeros(len(self.slices)) if tendon is None else np.asarray(tendon, float).reshape(-1)
        if len(t) != len(self.slices):
            raise MuscleBenchError(f"auto-slice: expected {len(self.slices)} tendon values, got {len(t)}")
        return PointsMuscle(name=name, planes=[s.to_plane(float(v)) for s, v in zip(self.slices, t)])


def _initial_points(surface: Surface, slabs: int, axis: np.ndarray | None) -> np.ndarray:
    """Area-weighted centroids of the surface in slabs across ``axis``,
    by default its principal axis (the direction it is longest in)."""
    f = surface.faces
    a, b, c = (surface.points[f[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    centre = (a + b + c) / 3.0
    principal = principal_axis(surface.points, f)
    mean = principal.centre
    if axis is None:
        axis = principal.direction
    proj = (centre - mean) @ axis
    edges = np.linspace(proj.min(), proj.max(), slabs + 1)
    which = np.clip(np.searchsorted(edges, proj, side="right") - 1, 0, slabs - 1)
    weight = np.bincount(which, weights=area, minlength=slabs)
    sums = np.stack([np.bincount(which, weights=area * centre[:, k], minlength=slabs) for k in range(3)], axis=1)
    keep = weight > 0
    return sums[keep] / weight[keep, None]


def _transverse_line(surface: Surface, axis: np.ndarray, levels: int) -> tuple[np.ndarray | None, int]:
    """The overall direction of a muscle cut across ``axis``, as a stack is.

    It is the unit direction (pointing along ``axis``) of the area-weighted
    straight line through the centroids of the surface's whole cross-sections
    across the axis (holes subtracted), on ``levels`` planes spread evenly
    between its extremes along it. These planes are fixed, so unlike the
    sections perpendicular to a refined centreline their centroids do not
    slide when the line tilts.

    Returns
    -------
    direction : (3,) ndarray or None
        None when the muscle does not run along the axis: some plane cuts it
        into two or more pieces (each over 5% of the largest), as across a
        muscle that bends back along the axis, whose sections then mix both
        of its arms.
    split : int
        How many of the planes cut it into two or more such pieces.
    """
    height = surface.points @ axis
    lo, hi = float(height.min()), float(height.max())
    areas, centroids, split = [], [], 0
    for level in lo + (np.arange(levels) + 0.5) / levels * (hi - lo):
        fans = [loop_moments(loop, axis) for loop in plane_loops(surface, level * axis, axis) if len(loop) >= 3]
        signed = np.array([f[0] for f in fans])
        if not len(signed) or signed.max() <= 0.0:
            continue
        split += int((signed > 0.05 * signed.max()).sum() > 1)
        areas.append(float(signed.sum()))
        centroids.append((signed[:, None] * np.array([f[1] for f in fans])).sum(axis=0) / signed.sum())
    if split or len(areas) < 2:
        return None, split
    w = np.asarray(areas)
    c = np.asarray(centroids)
    t = c @ axis
    tm, cm = np.average(t, weights=w), np.average(c, axis=0, weights=w)
    slope = (w[:, None] * (t - tm)[:, None] * (c - cm)).sum(axis=0) / float((w * (t - tm) ** 2).sum())
    return slope / np.linalg.norm(slope), 0


def _section_area(surface: Surface, origin: np.ndarray, normal: np.ndarray) -> float:
    """Area of the surface's whole cross-section by a plane: every loop, holes
    subtracted (0 where the plane misses the surface)."""
    return float(sum(loop_moments(loop, normal)[0] for loop in plane_loops(surface, origin, normal) if len(loop) >= 3))


def _tip_profile(surface: Surface, curve: Centreline, tip: float, sign: float, reach: float, steps: int):
    """Depths from a tip inward (``sign`` +1 from the origin's tip, -1 from
    the insertion's) up to ``reach``, the surface's whole cross-section at
    each and the volume beyond it.

    Sections are cut half-way between the depths (the midpoint rule), which
    integrates exactly both a tip whose area falls linearly and a flat end,
    whose area jumps at the tip; a depth's area is the mean of the two
    sections either side of it.
    """
    depth = np.linspace(0.0, reach, steps + 1)
    step = depth[1]
    positions, tangents = curve.at(tip + sign * (depth[:-1] + 0.5 * step))
    mids = np.array([_section_area(surface, p, t) for p, t in zip(positions, tangents)])
    beyond = np.r_[0.0, np.cumsum(mids * step)]
    areas = np.r_[0.0, 0.5 * (mids[1:] + mids[:-1]), mids[-1]]
    return depth[:-1], areas[:-1], beyond[:-1]


def _cap_depths(profiles, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Depths of the two end planes from their tips where the volume beyond
    equals the cap's, and whether each was found within its profile.

    The volume beyond over the area (the cap's height over three) is
    interpolated linearly between sections: exact for a tip whose area falls
    linearly and for a flat end.
    """
    d = np.full(2, TIP_FRACTION / (1.0 + 2.0 * TIP_FRACTION) * length)
    found = np.zeros(2, bool)
    for _ in range(20):
        previous = d.copy()
        target = TIP_SHAPE * TIP_FRACTION * (length - d.sum())
        for k, (depth, areas, beyond) in enumerate(profiles):
            ratio = np.zeros_like(beyond)
            np.divide(beyond, areas, out=ratio, where=areas > 0.0)
            ratio[1:][areas[1:] <= 0.0] = np.inf
            over = np.flatnonzero(ratio[1:] >= target)
            found[k] = len(over) > 0
            if not found[k]:
                d[k] = depth[-1]
                continue
            i = int(over[0]) + 1
            d[k] = depth[i - 1] + (depth[i] - depth[i - 1]) * min(
                1.0, float((target - ratio[i - 1]) / (ratio[i] - ratio[i - 1]))
            )
        if np.abs(d - previous).max() <= 1e-12 * length:
            break
    return d, found


def _end_planes(surface: Surface, curve: Centreline, s0: float, s1: float) -> tuple[float, float, tuple[str, ...]]:
    """Arc lengths of the first and last planes, each where the model's end
    cap over it holds the surface's volume beyond it.

    The model caps each end plane with a cone holding :data:`TIP_SHAPE`
    times the plane's area times :data:`TIP_FRACTION` of the line between
    the end planes; a plane ``d`` from its tip leaves the integral of the
    sections between it and the tip beyond it. The depth where the two
    agree is looked for on ``2 * END_STEPS`` sections up to twice a linear
    tip's depth, then, for an end not found there, on ``4 * END_STEPS`` up
    to :data:`END_REACH` of the tip-to-tip length (the line's length, which
    the target depends on, is refined by fixed point). A tip whose area
    falls linearly gets its plane :data:`TIP_FRACTION` of the line inside
    it, a blunt tip nearer, a tapering tail farther.

    Returns
    -------
    first, last : float
    notes : tuple of str
        Ends where no depth up to the reach agrees (the reach is used).
    """
    length = s1 - s0
    near = 2.0 * TIP_FRACTION / (1.0 + 2.0 * TIP_FRACTION) * length
    ends = ((s0, 1.0), (s1, -1.0))
    profiles = [_tip_profile(surface, curve, tip, sign, near, 2 * END_STEPS) for tip, sign in ends]
    d, found = _cap_depths(profiles, length)
    if not found.all():
        for k in np.flatnonzero(~found):
            profiles[k] = _tip_profile(surface, curve, *ends[k], END_REACH * length, 4 * END_STEPS)
        d, found = _cap_depths(profiles, length)
    notes = tuple(
        f"the {end} end's cap cannot hold the volume beyond a plane within {END_REACH * length:.1f} mm "
        "of its tip; the plane is put there"
        for end, ok in zip(("origin", "insertion"), found)
        if not ok
    )
    return s0 + float(d[0]), s1 - float(d[1]), notes


def auto_slice(
    mesh: pv.PolyData,
    n_planes: int,
    *,
    origin: str = "superior",
    tol_mm: float = 0.1,
    max_iter: int = 20,
    size: float = 1.0,
    degree: int = 4,
    smoothing: float = 3.0,
    axis=None,
    axis_weight: float = 1.0,
) -> AutoSliceResult:
    """Slice a muscle surface with N planes perpendicular to its centreline.

    The first centreline runs through the area-weighted centroids of slabs of
    the surface across its principal axis, smoothed by a polynomial. N planes
    are placed perpendicular to it at equal arc length, the end ones inside
    the tips (the extreme points of the surface along the centreline's end
    tangents) where the model's end caps hold the volume beyond them (see
    :func:`_end_planes`). Then the centroids of the cross-sections define a
    new centreline and the planes are placed again, until no plane moves
    more than ``tol_mm``.

    The refit is what keeps the refinement stable. It is a penalised cubic
    spline (see ``smoothing``) through the centroids of ``max(N, 24)``
    planes along the current centreline, parametrised by their arc length on
    it (so each pass corrects the previous curve in place) and weighted by
    their cross-section's area, so the thin sections near the tips, whose
    centroids slide sideways as soon as their plane tilts, cannot turn the
    curve's ends: refitted unweighted with a polynomial, each pass tilted the
    end planes of wide tapering muscles further until they crossed. Its
    bending is penalised by ``smoothing`` times the squared section radius,
    and beyond the outermost sections it is extended straight along its end
    tangents to the tips.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A closed triangle surface in mm.
    n_planes : int
        Number of planes (>= 2).
    origin, tol_mm, max_iter, size, degree, smoothing : keyword-only
        See :class:`AutoSliceParams`.
    axis : (3,) array_like, optional, keyword-only
        The direction the muscle runs in (either way), as the normal of a
        stack's slices: the muscle's overall direction is measured from its
        sections across it, the first centreline runs through slabs across
        that direction, and the refinement keeps the centreline's mean
        tangent along it (see ``axis_weight``). Default none: the
        principal axis, the direction the surface is longest in, for the
        first centreline, and no such constraint; pass ``(0, 0, 1)`` for a
        muscle along a limb in a transverse stack, as it may be wider than
        it is long (the phantom's deltoid).
    axis_weight : float, keyword-only
        See :class:`AutoSliceParams`.

    Returns
    -------
    AutoSliceResult

    Raises
    ------
    MuscleBenchError
        For a bad mesh (see :func:`slice_mesh`), bad options, a plane that
        does not cut the mesh, or planes that cross inside the muscle.
    """
    params = AutoSliceParams(
        n_planes=n_planes,
        origin=origin,
        tol_mm=tol_mm,
        max_iter=max_iter,
        size=size,
        degree=degree,
        smoothing=smoothing,
        axis_weight=axis_weight,
    )
    surface = prepare_surface(mesh)
    n, m = params.n_planes, max(params.n_planes, SAMPLES)
    direction, split = (
        (None, 0) if axis is None else _transverse_line(surface, unit_vector(axis, "the muscle's axis"), m)
    )
    if axis is not None and direction is None:
        direction = unit_vector(axis, "the muscle's axis")
    slabs = _initial_points(surface, m, direction)
    curve, s0, s1 = fit_centreline(lambda reach: Centreline.polynomial(slabs, params.degree, reach), surface.points)
    history: list[dict] = []
    converged = False
    stopped = ""
    previous: tuple[np.ndarray, np.ndarray] | None = None
    slices: list[MeshSlice] = []
    for iteration in range(params.max_iter + 1):
        first, last, end_notes = _end_planes(surface, curve, s0, s1)
        along = np.linspace(first, last, m)
        positions, tangents = curve.at(along)
        try:
            samples = _cut_along(surface, positions, tangents, params.size)
        except MuscleBenchError as exc:
            if not slices:
                raise MuscleBenchError(f"auto-slice: {exc}") from exc
            stopped = f"refinement {iteration} failed ({exc}); kept refinement {iteration - 1}"
            break
        slices, kept = samples, (curve, s0, s1, first, last, end_notes)
        areas = np.array([c.area_mm2 for c in samples])
        planes = curve.at(np.linspace(first, last, n))
        if previous is not None:
            reach = np.sqrt(np.interp(np.linspace(0, 1, n), np.linspace(0, 1, m), areas) / np.pi)
            move = np.linalg.norm(planes[0] - previous[0], axis=1) + reach * np.linalg.norm(
                planes[1] - previous[1], axis=1
            )
            history.append({"iteration": iteration, "max_move_mm": float(move.max()), "length_mm": float(s1 - s0)})
            if move.max() < params.tol_mm:
                converged = True
                break
        if iteration == params.max_iter:
            break
        previous = planes
        centroids = np.array([c.centroid for c in samples])
        curve, s0, s1 = fit_centreline(
            lambda reach: Centreline.smoothing(
                centroids,
                along,
                areas,
                params.smoothing,
                reach,
                direction,
                params.axis_weight,
                axis is not None and not split,
            ),
            surface.points,
        )
    curve, s0, s1, first, last, end_notes = kept
    if m != n:
        slices = _cut_along(surface, *curve.at(np.linspace(first, last, n)), params.size)
    line = curve.at(np.linspace(s0, s1, 101))[0]
    first_z, last_z = slices[0].centroid[2], slices[-1].centroid[2]
    if (params.origin == "superior") == (last_z > first_z):
        slices = [_reverse(c) for c in slices[::-1]]
        line = line[::-1].copy()
    check_slice_order(slices)
    warnings = tuple(f"plane {k}: {w}" for k, c in enumerate(slices) for w in c.warnings)
    if split and direction is not None:
        warnings += (
            f"the muscle does not run along the axis {np.round(direction, 4).tolist()}: {split} of {m} planes "
            "across it cut it in two or more pieces; the axis only pulls the planes' tilt",
        )
    warnings += end_notes
    if stopped:
        warnings += (stopped,)
    elif not converged:
        warnings += (f"planes still moved {history[-1]['max_move_mm']:.3f} mm after {params.max_iter} refinements",)
    return AutoSliceResult(
        slices=slices, iterations=len(history), history=history, converged=converged, centreline=line, warnings=warnings
    )


def _cut_along(surface: Surface, positions: np.ndarray, tangents: np.ndarray, size: float) -> list[MeshSlice]:
    """One slice per position, perpendicular to the tangent there, keeping the
    loop around the position and carrying the in-plane axis from plane to plane."""
    slices: list[MeshSlice] = []
    axis = None
    for k, (p, t) in enumerate(zip(positions, tangents)):
        try:
            cut = cut_plane(surface, p, t, line_point=p, size=size, in_plane_axis=axis)
        except MuscleBenchError as exc:
            raise MuscleBenchError(f"plane {k}: {exc}") from exc
        slices.append(cut)
        axis = cut.matrix[0, :3]
    return slices


def _reverse(s: MeshSlice) -> MeshSlice:
    """The same slice seen from the other side (normal flipped, loop kept
    counter-clockwise about the new normal, frame still right-handed)."""
    matrix = s.matrix.copy()
    matrix[1:3, :3] *= -1.0
    return MeshSlice(
        points=s.points[::-1].copy(),
        offset=s.offset,
        centroid=s.centroid,
        area_mm2=s.area_mm2,
        origin=s.origin,
        normal=-s.normal,
        matrix=matrix,
        loop_areas_mm2=tuple(-a for a in s.loop_areas_mm2),
        warnings=s.warnings,
    )
