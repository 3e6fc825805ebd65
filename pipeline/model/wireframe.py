"""The muscle's wireframe: a (LONG, LAT) grid of control points built from
the measured planes of a ``.points`` muscle (thesis 4.3).

Each measured plane's loop is put in order, oriented counter-clockwise about
the line of action and started at one reference angle carried from plane to
plane, so the longitudinal strips do not twist. A closed Cardinal spline
(alpha 0.5, the thesis' matrix form) through each loop is resampled to LAT
points at equal distances along its perimeter and scaled so the resampled
slice keeps the measured polygon's area exactly. An open Cardinal spline through
the planes, per strip, then gives LONG slices from origin (0) to insertion
(1): every measured plane is one of them, the others spread over the gaps
in proportion to their lengths, so the rest surface passes through the
input loops. The slices inside each gap are then scaled in their planes so
the gap holds the smooth loft's volume (:func:`match_loft_volume`), which the
ruled surface between slices would cut.

The tips beyond the end planes are end caps: a cone over each end slice
holding :data:`TIP_SHAPE` times the end area times :data:`TIP_FRACTION` of
the line of action through the planes. The planes alone cannot tell how far
a tip reaches (the gap to the next plane is as long as the tip, and a blunt
end's area hardly falls before it), so the rule is fixed and the slicer
(:func:`pipeline.slicing.auto.auto_slice`) places each end plane where the
cone holds the surface's volume beyond it; planes from elsewhere get the
cone of a tip whose area falls linearly to zero over that fraction.

Everything the posing needs that does not depend on the new origin and
insertion is computed here once: slice centres and frames, the polar form of
every vertex, rest positions along the line and rest depths, and the
coefficients of the slices' placement (which is affine in the new length).

One module (a little over 700 lines) for one object: every step of the
wireframe feeds the next, from the loops' order and the loft's volume to the
placement solved once.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import cardinal_segments, ring_signed_area, self_intersection
from pipeline.io.points import Plane, PointsMuscle

#: The thesis' Cardinal spline matrix (thesis 4.3.1), rows for t^3, t^2, t, 1.
#: Two points closer than this (mm) are one point (a loop's closing point).
CLOSING_TOL_MM = 1e-6
#: Tendon values at or under this count as no tendon (thesis 4.4: 0.0001 percent).
TENDON_TOL = 1e-6
#: Spline samples per segment for the arc-length inversion.
DENSE_PER_SEGMENT = 64
#: Spline samples per slice gap that stand for the smooth loft through the
#: planes (see :func:`match_loft_volume`).
LOFT_SAMPLES = 8
#: Secant steps at most for a gap's scale factor.
LOFT_STEPS = 8
#: Length of each tip beyond its end plane, as a fraction of the line of
#: action through the planes (a linear tip 5% of the tip-to-tip length).
#: The slicer's end planes keep to it: change both together.
TIP_FRACTION = 0.05 / 0.9
#: The end caps' volume is this times the end area times the tip length
#: (linear fall of the area: a half).
TIP_SHAPE = 0.5


@dataclass(frozen=True)
class WireframeParams:
    """Resolution of the wireframe.

    Attributes
    ----------
    lat : int
        Points per slice (latitudinal resolution), >= 3.
    long : int
        Slices from origin to insertion (longitudinal resolution), >= 3.
    alpha : float
        Cardinal spline tension; the thesis' 0.5 spreads the curvature evenly.
    """

    lat: int = 20
    long: int = 20
    alpha: float = 0.5

    def __post_init__(self) -> None:
        for name in ("lat", "long"):
            value = getattr(self, name)
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 3:
                raise MuscleBenchError(f"wireframe: expected {name} resolution an integer >= 3, got {value!r}")
        if not (np.isfinite(self.alpha) and 0.0 < self.alpha <= 1.0):
            raise MuscleBenchError(f"wireframe: expected alpha in (0, 1], got {self.alpha!r}")


@dataclass(frozen=True, eq=False)
class Wireframe:
    """The rest wireframe of one muscle and everything posing precomputes.

    Attributes
    ----------
    name : str
        The muscle's name.
    params : WireframeParams
        The resolution it was built at.
    vertices : (LONG, LAT, 3) ndarray
        The resampled rest grid, mm; slice 0 at the origin.
    centres : (LONG, 3) ndarray
        Slice centres on the rest line of action (spline through the
        measured centroids).
    frames : (LONG, 3, 3) ndarray
        Rows: the in-plane reference axis, the second in-plane axis and the
        slice normal (towards the insertion). Orthonormal, right-handed.
    angles, radii : (LONG, LAT) ndarray
        Polar form of each vertex about its centre in its slice plane.
    heights : (LONG, LAT) ndarray
        Each vertex's distance off its slice plane along the normal
        (interpolated slices are not exactly planar); kept when posing.
    tendon : (LONG,) ndarray
        Tendon value of each slice, linearly interpolated between planes.
    origin, insertion : (3,) ndarray
        Rest origin and insertion: the centroids of the first and last planes.
    rest_positions : (LONG,) ndarray
        Each centre's distance from the origin along the rest line, strictly
        increasing from 0 to the rest length.
    rest_depths : (LONG,) ndarray
        Length each slice owns (half-way to its neighbours; end slices from
        themselves half-way inward). Sums to the rest length.
    offsets : (LONG, 3) ndarray
        Each centre's sideways offset from the rest line.
    placement : (2, LONG) ndarray
        Slice positions for a new length ``L`` are ``placement[0] +
        placement[1] * L`` (the contraction, solved once; see
        :func:`placement_coefficients`).
    cap_heights : (2,) ndarray
        Height of the end caps' apexes beyond the origin and insertion slices
        along their outward normals (a cone of this height holds the tip).
    plane_slices : (P,) ndarray
        The slice that is each measured plane (empty when LONG < P).
    """

    name: str
    params: WireframeParams
    vertices: np.ndarray
    centres: np.ndarray
    frames: np.ndarray
    angles: np.ndarray
    radii: np.ndarray
    heights: np.ndarray
    tendon: np.ndarray
    origin: np.ndarray
    insertion: np.ndarray
    rest_positions: np.ndarray
    rest_depths: np.ndarray
    offsets: np.ndarray
    placement: np.ndarray
    tendon_runs: tuple[int, int] = field(default=(0, 0))
    cap_heights: np.ndarray = field(default_factory=lambda: np.zeros(2))
    plane_slices: np.ndarray = field(default_factory=lambda: np.zeros(0, int))

    @property
    def lat(self) -> int:
        return self.params.lat

    @property
    def long(self) -> int:
        return self.params.long

    @property
    def rest_length_mm(self) -> float:
        """Distance from rest origin to rest insertion."""
        return float(self.rest_positions[-1])

    @property
    def rest_direction(self) -> np.ndarray:
        """Unit vector from rest origin to rest insertion."""
        return (self.insertion - self.origin) / self.rest_length_mm

    @cached_property
    def in_plane(self) -> np.ndarray:
        """(LONG, LAT, 3) the in-plane part of each vertex's offset from its
        centre (``r cos a * u + r sin a * v``): what bulging scales."""
        x = self.radii * np.cos(self.angles)
        y = self.radii * np.sin(self.angles)
        return x[..., None] * self.frames[:, None, 0, :] + y[..., None] * self.frames[:, None, 1, :]

    @cached_property
    def off_plane(self) -> np.ndarray:
        """(LONG, LAT, 3) the part of each vertex's offset along the normal."""
        return self.heights[..., None] * self.frames[:, None, 2, :]


# ---------------------------------------------------------------------------
# Cardinal splines


def _closed_spline(points: np.ndarray, params: np.ndarray, alpha: float) -> np.ndarray:
    """Evaluate the closed Cardinal spline through ``points`` (N, D) at global
    parameters in [0, N) (segment i runs from point i to point i+1)."""
    n = len(points)
    params = np.mod(params, n)
    seg = np.minimum(np.floor(params).astype(int), n - 1)
    t = params - seg
    return cardinal_segments(
        points[(seg - 1) % n], points[seg], points[(seg + 1) % n], points[(seg + 2) % n], t, tension=alpha
    )


def open_spline(points: np.ndarray, knots: np.ndarray, u: np.ndarray, *, alpha: float = 0.5) -> np.ndarray:
    """Evaluate the open Cardinal spline through ``points`` at parameters ``u``.

    The end tangents come from reflected phantom points (``2 p0 - p1`` before
    the first, ``2 p_last - p_prev`` after the last), so the curve leaves its
    ends along the first and last chords without overshoot.

    Parameters
    ----------
    points : (P, ...) ndarray
        Control points, P >= 2, any trailing shape (one spline per element).
    knots : (P,) ndarray
        Strictly increasing parameters of the control points, 0 to 1.
    u : (S,) ndarray
        Where to evaluate, within [knots[0], knots[-1]].

    Returns
    -------
    (S, ...) ndarray
    """
    p = np.asarray(points, float)
    ext = np.concatenate([2 * p[:1] - p[1:2], p, 2 * p[-1:] - p[-2:-1]], axis=0)
    seg = np.clip(np.searchsorted(knots, u, side="right") - 1, 0, len(p) - 2)
    t = (u - knots[seg]) / (knots[seg + 1] - knots[seg])
    flat = ext.reshape(len(ext), -1)
    out = cardinal_segments(flat[seg], flat[seg + 1], flat[seg + 2], flat[seg + 3], t, tension=alpha)
    return out.reshape((len(u),) + p.shape[1:])


# ---------------------------------------------------------------------------
# Plane loops


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def is_simple_loop(points_2d: np.ndarray) -> bool:
    """Whether the closed polygon through ``points_2d`` (N, 2) in the given
    order is simple: no two non-adjacent edges cross."""
    return self_intersection(points_2d) is None


def order_loop(plane: Plane, axis: np.ndarray) -> np.ndarray:
    """The plane's points as one counter-clockwise loop about ``axis``.

    A closing point equal to the first is dropped. When the given order is
    not a simple polygon (points listed as the slicer found them), the
    points are sorted by angle about the centroid in the plane.

    Parameters
    ----------
    plane : Plane
        A measured plane (N >= 3 distinct points).
    axis : (3,) ndarray
        The line of action's direction at the plane (origin to insertion).

    Returns
    -------
    (N', 3) ndarray
        The ordered loop without its closing point.
    """
    pts = np.asarray(plane.points, float)
    if len(pts) > 1 and np.linalg.norm(pts[-1] - pts[0]) <= CLOSING_TOL_MM:
        pts = pts[:-1]
    if len(pts) < 3:
        raise MuscleBenchError(f"wireframe: expected a plane with at least 3 distinct points, got {len(pts)}")
    centre = np.asarray(plane.centroid, float)
    rel = pts - pts.mean(axis=0)
    normal = np.linalg.svd(rel, full_matrices=False)[2][2]
    if normal @ axis < 0:
        normal = -normal
    u = _unit(np.cross(normal, np.eye(3)[np.argmin(np.abs(normal))]))
    v = np.cross(normal, u)
    xy = np.stack([(pts - centre) @ u, (pts - centre) @ v], axis=1)
    if not is_simple_loop(xy):
        order = np.argsort(np.arctan2(xy[:, 1], xy[:, 0]), kind="stable")
        pts, xy = pts[order], xy[order]
    if ring_signed_area(xy) < 0:
        pts = pts[::-1]
    return pts


def newell_normal(loop: np.ndarray) -> np.ndarray:
    """Vector area of a closed loop (N, 3): its direction is the loop's
    plane normal (right-hand rule), its length the loop's area."""
    rel = loop - loop.mean(axis=0)
    return 0.5 * np.cross(rel, np.roll(rel, -1, axis=0)).sum(axis=0)


def _minimal_rotation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotation taking unit vector ``a`` to unit vector ``b``."""
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = _unit(np.cross(a, np.eye(3)[np.argmin(np.abs(a))]))
        return 2.0 * np.outer(perp, perp) - np.eye(3)
    k = axis / s
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def resample_loop(
    loop: np.ndarray, centre: np.ndarray, normal: np.ndarray, reference: np.ndarray, *, lat: int, alpha: float = 0.5
) -> np.ndarray:
    """Resample an ordered loop to ``lat`` points at equal perimeter spacing.

    A closed Cardinal spline runs through the loop; it is evaluated densely,
    its arc length inverted, and evaluated again exactly at the parameters of
    equal arc length. The first point is where the spline crosses the ray
    from ``centre`` along ``reference`` (the outermost crossing). The
    in-plane radii are then scaled so the polygon's area, projected on
    ``normal``, equals the measured loop's exactly: the ring's edges then
    straddle the measured loop instead of cutting inside it.

    Parameters
    ----------
    loop : (N, 3) ndarray
        Counter-clockwise about ``normal``, no closing point.
    centre : (3,) ndarray
        The plane's centroid.
    normal : (3,) ndarray
        Unit plane normal.
    reference : (3,) ndarray
        Unit in-plane reference direction (angle 0).
    lat : int
        Points wanted.

    Returns
    -------
    (lat, 3) ndarray
    """
    n = len(loop)
    side = np.cross(normal, reference)
    dense_t = np.arange(n * DENSE_PER_SEGMENT) / DENSE_PER_SEGMENT
    dense = _closed_spline(loop, dense_t, alpha)
    x, y = (dense - centre) @ reference, (dense - centre) @ side
    y_next, x_next = np.roll(y, -1), np.roll(x, -1)
    crossing = np.flatnonzero((y < 0) & (y_next >= 0) & (x + x_next > 0))
    if len(crossing) == 0:
        start = 0.0
    else:
        frac = -y[crossing] / (y_next[crossing] - y[crossing])
        radius = x[crossing] + frac * (x_next[crossing] - x[crossing])
        best = int(np.argmax(radius))
        start = dense_t[crossing[best]] + frac[best] / DENSE_PER_SEGMENT
    chords = np.linalg.norm(np.roll(dense, -1, axis=0) - dense, axis=1)
    arc = np.concatenate([[0.0], np.cumsum(chords)])
    params = np.append(dense_t, float(n))
    perimeter = arc[-1]
    start_arc = np.interp(start, params, arc)
    targets = np.mod(start_arc + perimeter * np.arange(lat) / lat, perimeter)
    ring = _closed_spline(loop, np.interp(targets, arc, params), alpha)
    rel = ring - centre
    h = rel @ normal
    xy = np.stack([rel @ reference, rel @ side], axis=1)
    loop_xy = np.stack([(loop - centre) @ reference, (loop - centre) @ side], axis=1)
    area_resampled, area_measured = ring_signed_area(xy), ring_signed_area(loop_xy)
    if area_resampled <= 0 or area_measured <= 0:
        raise MuscleBenchError(f"wireframe: expected a plane loop enclosing an area, got {area_measured:.6g} mm^2")
    scale = np.sqrt(area_measured / area_resampled)
    return centre + scale * (xy[:, :1] * reference + xy[:, 1:] * side) + h[:, None] * normal


# ---------------------------------------------------------------------------
# Placement (the contraction), solved once as an affine function of length


def _place_pass(positions: np.ndarray, rest: np.ndarray, tendon: np.ndarray, start: int, stop: int, end: int) -> int:
    """Place slices ``start, start+1, ...`` from one end while their tendon
    value is above the tolerance and not above the previous slice's.

    ``positions`` (S, 2) holds each slice's distance from this end as
    (constant, coefficient of the new length); ``rest`` the rest distances;
    ``end`` the index of the last slice placed from the other end. Returns
    the index of the last slice placed (``start - 1`` when none).
    """
    s = start
    while s < stop and tendon[s] > TENDON_TOL and tendon[s] <= tendon[s - 1]:
        t = tendon[s]
        weight = (rest[s] - rest[s - 1]) / (rest[end] - rest[s - 1])
        spread = positions[s - 1] + (positions[end] - positions[s - 1]) * weight
        positions[s] = t * np.array([rest[s], 0.0]) + (1 - t) * spread
        s += 1
    return s - 1


def placement_coefficients(rest_positions: np.ndarray, tendon: np.ndarray) -> tuple[np.ndarray, tuple[int, int]]:
    """Solve the contraction once for any new length.

    From each end inward, while a slice's tendon value is above 1e-6 and not
    above the previous slice's, it is placed at ``L_s = t_s L0_s + (1 - t_s)
    (L_(s-1) + (L_end - L_(s-1)) w_s)`` (distances from that end), where
    ``w_s = (L0_s - L0_(s-1)) / (L0_end - L0_(s-1))`` is the slice's share of
    the rest gap to the last slice placed from the other end. On evenly
    spaced slices ``w_s = 1 / (end - s + 1)``, the even spread of the
    remaining gaps (the thesis prints ``end - s``, which would put slice
    ``end - 1`` on ``end`` itself); weighting by the rest gaps makes the rest
    pose reproduce the rest wireframe exactly. The all-muscle slices left
    between the two ends' last tendon slices keep their rest proportions.

    Every step is linear in the new length, so positions are ``A + B * L``;
    this returns ``(A, B)`` and the number of tendon slices placed from each
    end.

    Parameters
    ----------
    rest_positions : (S,) ndarray
        Rest distances from the origin, strictly increasing, 0 to L0.
    tendon : (S,) ndarray
        Tendon values.

    Returns
    -------
    coefficients : (2, S) ndarray
    runs : (int, int)
        Slices placed by the origin pass and by the insertion pass.
    """
    rest = np.asarray(rest_positions, float)
    n = len(rest)
    from_origin = np.zeros((n, 2))
    from_origin[-1] = (0.0, 1.0)
    last_origin = _place_pass(from_origin, rest, tendon, 1, n - 1, n - 1)
    rev_rest = rest[-1] - rest[::-1]
    rev_tendon = tendon[::-1]
    from_insertion = np.zeros((n, 2))
    end_rev = n - 1 - last_origin
    from_insertion[end_rev] = np.array([0.0, 1.0]) - from_origin[last_origin]
    last_rev = _place_pass(from_insertion, rev_rest, rev_tendon, 1, end_rev, end_rev)
    first_insertion = n - 1 - last_rev
    positions = from_origin.copy()
    positions[first_insertion:] = (np.array([0.0, 1.0]) - from_insertion[: last_rev + 1])[::-1]
    a, b = last_origin, first_insertion
    between = np.arange(a + 1, b)
    share = (rest[between] - rest[a]) / (rest[b] - rest[a])
    positions[between] = positions[a] + share[:, None] * (positions[b] - positions[a])
    return positions.T.copy(), (last_origin, n - 1 - first_insertion)


def slice_depths(positions: np.ndarray) -> np.ndarray:
    """Length each slice owns: half-way to its neighbours; the end slices
    from themselves half-way inward (thesis 4.5). Works on (..., S)."""
    gaps = np.diff(positions, axis=-1)
    depth = np.empty_like(positions)
    depth[..., 0] = 0.5 * gaps[..., 0]
    depth[..., -1] = 0.5 * gaps[..., -1]
    depth[..., 1:-1] = 0.5 * (gaps[..., :-1] + gaps[..., 1:])
    return depth


# ---------------------------------------------------------------------------
# The loft's volume


def _triple(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> float:
    """Sum of the triple products ``a . (b x c)`` over (..., 3) arrays."""
    return float(
        np.sum(
            a[..., 0] * (b[..., 1] * c[..., 2] - b[..., 2] * c[..., 1])
            + a[..., 1] * (b[..., 2] * c[..., 0] - b[..., 0] * c[..., 2])
            + a[..., 2] * (b[..., 0] * c[..., 1] - b[..., 1] * c[..., 0])
        )
    )


def gap_volume(grid: np.ndarray, centres: np.ndarray) -> float:
    """Volume of the solid bounded by the ruled strips between the slices of
    ``grid`` (S, L, 3) and the fans of its first and last slices about their
    ``centres`` (S, 3): two triangles per quad as the posed surface has them,
    ``det / 6`` each (divergence theorem), counted about the first centre,
    where the first fan adds nothing."""
    rel = grid - centres[0]
    nxt = np.roll(rel, -1, axis=1)
    a, b, c, d = rel[:-1], nxt[:-1], rel[1:], nxt[1:]
    end = np.broadcast_to(centres[-1] - centres[0], rel[-1].shape)
    return (_triple(a, b, d) + _triple(a, d, c) + _triple(end, rel[-1], nxt[-1])) / 6.0


def match_loft_volume(
    vertices: np.ndarray,
    centres: np.ndarray,
    normals: np.ndarray,
    loft: np.ndarray,
    loft_centres: np.ndarray,
    kept: np.ndarray,
) -> np.ndarray:
    """Scale the slices between each two kept slices in their planes so the
    gap holds the smooth loft's volume.

    The surface between consecutive slices is ruled, so it cuts inside a
    loft that bulges between the measured planes, by more the fewer slices
    there are. Each gap's inner slices are scaled about their centres by one
    factor (secant steps on the gap's volume, a cubic in it), so the rest
    solid's volume does not depend on the longitudinal resolution; the kept
    slices (the measured planes, or the end planes when there are fewer
    slices than planes) do not move. A gap without inner slices stays ruled.

    Parameters
    ----------
    vertices : (S, L, 3) ndarray
    centres, normals : (S, 3) ndarray
        Slice centres and unit normals.
    loft, loft_centres : ((S - 1) * LOFT_SAMPLES + 1, L, 3) and (..., 3) ndarray
        The same splines sampled :data:`LOFT_SAMPLES` times per gap between
        slices, and their centres.
    kept : (K,) ndarray
        Increasing slice indices, first 0 and last S - 1.

    Returns
    -------
    (S, L, 3) ndarray
    """
    out = vertices.copy()
    rel = vertices - centres[:, None]
    height = np.einsum("sli,si->sl", rel, normals)[..., None] * normals[:, None]
    flat = rel - height
    for a, b in zip(kept[:-1], kept[1:]):
        if b - a < 2:
            continue
        dense = slice(a * LOFT_SAMPLES, b * LOFT_SAMPLES + 1)
        target = gap_volume(loft[dense], loft_centres[dense])
        inner = slice(a + 1, b)

        def volume(f: float) -> float:
            out[inner] = centres[inner, None] + f * flat[inner] + height[inner]
            return gap_volume(out[a : b + 1], centres[a : b + 1])

        f0, f1 = 1.0, 1.001
        v0, v1 = volume(f0), volume(f1)
        for _ in range(LOFT_STEPS):
            if abs(v1 - target) <= 1e-12 * abs(target) or v1 == v0:
                break
            f0, f1, v0 = f1, f1 + (target - v1) * (f1 - f0) / (v1 - v0), v1
            v1 = volume(f1)
        if not (np.isfinite(f1) and f1 > 0):
            volume(1.0)
    return out


# ---------------------------------------------------------------------------
# The wireframe


def slice_parameters(knots: np.ndarray, long: int) -> tuple[np.ndarray, np.ndarray]:
    """Parameters of ``long`` slices that include every knot (measured plane).

    The slices left after the knots are shared among the gaps in proportion
    to their lengths (largest remainders), spread evenly inside each gap.
    With fewer slices than knots, the slices are evenly spaced and no plane
    is kept as a slice.

    Returns
    -------
    u : (long,) ndarray
        Increasing, 0 to 1.
    plane_slices : (P,) ndarray
        The slice index of each knot (empty when ``long < P``).
    """
    knots = np.asarray(knots, float)
    p = len(knots)
    if long < p:
        return np.linspace(0.0, 1.0, long), np.zeros(0, int)
    gaps = np.diff(knots)
    extra = long - p
    share = extra * gaps / gaps.sum()
    counts = np.floor(share).astype(int)
    left = extra - counts.sum()
    counts[np.argsort(-(share - counts), kind="stable")[:left]] += 1
    parts, index = [], [0]
    for g in range(p - 1):
        inside = knots[g] + gaps[g] * np.arange(1, counts[g] + 1) / (counts[g] + 1)
        parts += [knots[g : g + 1], inside]
        index.append(index[-1] + 1 + counts[g])
    parts.append(knots[-1:])
    return np.concatenate(parts), np.array(index)


def _check_muscle(muscle: PointsMuscle) -> None:
    if len(muscle.planes) < 2:
        raise MuscleBenchError(
            f"muscle {muscle.name!r}: expected at least 2 planes to build a wireframe, got {len(muscle.planes)}"
        )
    for i, plane in enumerate(muscle.planes):
        for attr in ("points", "centroid"):
            if not np.all(np.isfinite(np.asarray(getattr(plane, attr), float))):
                raise MuscleBenchError(
                    f"muscle {muscle.name!r}, plane {i}: expected finite {attr}, got NaN or infinity"
                )
        if not (np.isfinite(plane.tendon) and 0.0 <= plane.tendon <= 1.0):
            raise MuscleBenchError(
                f"muscle {muscle.name!r}, plane {i}: expected a tendon value in [0, 1], got {plane.tendon}"
            )


def build_wireframe(muscle: PointsMuscle, *, lat: int = 20, long: int = 20, alpha: float = 0.5) -> Wireframe:
    """Build the wireframe of a measured muscle (thesis 4.3).

    Parameters
    ----------
    muscle : PointsMuscle
        At least 2 planes, origin first.
    lat, long : int
        Points per slice and slices, each >= 3 (the thesis used 15 to 40).
    alpha : float
        Cardinal spline tension (0.5).

    Returns
    -------
    Wireframe

    Raises
    ------
    MuscleBenchError
        Fewer than 2 planes, a resolution under 3, NaN or infinite
        coordinates, origin and insertion at one point, a degenerate plane,
        or slices that do not advance along the line of action.

    Examples
    --------
    >>> from pipeline.model.synthetic_library import make_synthetic_library
    >>> wf = build_wireframe(make_synthetic_library(1)[0], lat=15, long=15)
    >>> wf.vertices.shape
    (15, 15, 3)
    """
    params = WireframeParams(lat=lat, long=long, alpha=alpha)
    _check_muscle(muscle)
    centroids = muscle.centroids
    origin, insertion = centroids[0].copy(), centroids[-1].copy()
    rest_length = float(np.linalg.norm(insertion - origin))
    if rest_length < 1e-9:
        raise MuscleBenchError(
            f"muscle {muscle.name!r}: expected origin and insertion apart, got both at {origin.tolist()}"
        )
    chords = np.linalg.norm(np.diff(centroids, axis=0), axis=1)
    if np.any(chords < 1e-9):
        raise MuscleBenchError(
            f"muscle {muscle.name!r}: expected distinct plane centroids, got two planes at one centroid"
        )
    tangents = np.gradient(centroids, axis=0)
    tangents = _unit(tangents)

    loops: list[np.ndarray] = []
    normal_rows: list[np.ndarray] = []
    for plane, tangent in zip(muscle.planes, tangents):
        loop = order_loop(plane, tangent)
        loops.append(loop)
        normal_rows.append(_unit(newell_normal(loop)))
    normals = np.array(normal_rows)

    first = normals[0]
    reference_rows = [_unit(np.cross(first, np.eye(3)[np.argmin(np.abs(first))]))]
    for j in range(1, len(normals)):
        carried = _minimal_rotation(normals[j - 1], normals[j]) @ reference_rows[-1]
        carried = carried - (carried @ normals[j]) * normals[j]
        reference_rows.append(_unit(carried))
    references = np.array(reference_rows)

    rings = np.array(
        [
            resample_loop(loop, c, n, r, lat=params.lat, alpha=params.alpha)
            for loop, c, n, r in zip(loops, centroids, normals, references)
        ]
    )
    knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
    knots[-1] = 1.0
    u, plane_slices = slice_parameters(knots, params.long)
    vertices = open_spline(rings, knots, u, alpha=params.alpha)
    centres = open_spline(centroids, knots, u, alpha=params.alpha)
    vertices[0], vertices[-1] = rings[0], rings[-1]
    centres[0], centres[-1] = origin, insertion
    slice_normals = _unit(open_spline(normals, knots, u, alpha=params.alpha))
    slice_refs = open_spline(references, knots, u, alpha=params.alpha)
    slice_refs = _unit(slice_refs - np.sum(slice_refs * slice_normals, axis=1, keepdims=True) * slice_normals)
    frames = np.stack([slice_refs, np.cross(slice_normals, slice_refs), slice_normals], axis=1)
    steps = np.arange(LOFT_SAMPLES) / LOFT_SAMPLES
    loft_u = np.append((u[:-1, None] + np.diff(u)[:, None] * steps).ravel(), u[-1])
    loft = open_spline(rings, knots, loft_u, alpha=params.alpha)
    loft_centres = open_spline(centroids, knots, loft_u, alpha=params.alpha)
    loft[0], loft[-1] = rings[0], rings[-1]
    loft_centres[0], loft_centres[-1] = origin, insertion
    kept = plane_slices if len(plane_slices) else np.array([0, params.long - 1])
    vertices = match_loft_volume(vertices, centres, slice_normals, loft, loft_centres, kept)
    tendon = np.interp(u, knots, [p.tendon for p in muscle.planes])

    direction = (insertion - origin) / rest_length
    rest_positions = (centres - origin) @ direction
    rest_positions[0], rest_positions[-1] = 0.0, rest_length
    if np.any(np.diff(rest_positions) <= 0):
        bad = int(np.flatnonzero(np.diff(rest_positions) <= 0)[0]) + 1
        raise MuscleBenchError(
            f"muscle {muscle.name!r}: expected slices advancing along the line of action, got slice {bad} "
            f"at {rest_positions[bad]:.3f} mm, not beyond slice {bad - 1} at {rest_positions[bad - 1]:.3f} mm"
        )
    offsets = centres - origin - rest_positions[:, None] * direction
    rel = vertices - centres[:, None, :]
    local = np.einsum("slk,sjk->slj", rel, frames)
    angles = np.arctan2(local[..., 1], local[..., 0])
    radii = np.hypot(local[..., 0], local[..., 1])
    placement, runs = placement_coefficients(rest_positions, tendon)
    tip = TIP_FRACTION * float(chords.sum())
    return Wireframe(
        name=muscle.name,
        params=params,
        vertices=vertices,
        centres=centres,
        frames=frames,
        angles=angles,
        radii=radii,
        heights=local[..., 2],
        tendon=tendon,
        origin=origin,
        insertion=insertion,
        rest_positions=rest_positions,
        rest_depths=slice_depths(rest_positions),
        offsets=offsets,
        placement=placement,
        tendon_runs=runs,
        cap_heights=np.full(2, 3.0 * TIP_SHAPE * tip),
        plane_slices=plane_slices,
    )
