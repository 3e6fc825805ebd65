"""The dynamic muscle model, the thesis' ``domuscles`` (thesis 4.4 to 4.7):
pose a wireframe for a new origin and insertion.

Per frame and muscle: slices are placed along the new line of action
(contraction, tendon keeping its length), their radii scaled so each slice's
area times depth is kept (bulging), their planes rotated by the end patches'
rotations distributed over the length, then normals by the thesis' 3x3 rule
and the Table 4.1 materials mixed by tendon value.

Posing is vectorised over slices, vertices and muscles: muscles of one
resolution are stacked (:func:`stack_wireframes`) and posed together
(:func:`pose_stack`); :func:`pose` is the one-muscle form.
"""

from __future__ import annotations

import dataclasses
import threading
from dataclasses import dataclass
from functools import cached_property, lru_cache
from typing import Sequence

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle
from pipeline.model.wireframe import Wireframe, open_spline, placement_coefficients, slice_depths

MODES = ("default", "thesis")
#: Curve samples per slice gap for the arc-length tables of the line of action.
DENSE = 4
#: Longest Hermite handle of the line of action, in chords.
MAX_HANDLE = 3.0
#: How much further than the slices reach two consecutive slice planes must
#: meet (see :func:`fan_limited`).
FAN_MARGIN = 1.5
#: Shares of the turn from the ends' shared-out rotations to the line's
#: tangent that slices take, tried in order while consecutive slices cross.
TURN_SHARES = (1.0, 0.8, 0.6, 0.4, 0.2, 0.0)


# ---------------------------------------------------------------------------
# Materials (thesis Table 4.1)


@lru_cache(maxsize=1)
def load_materials() -> dict[str, dict[str, np.ndarray]]:
    """The muscle and tendon materials of thesis Table 4.1 (``resources/materials.json``).

    Returns
    -------
    dict
        ``{"muscle": {...}, "tendon": {...}}``, each with ``ambient``,
        ``diffuse``, ``specular`` ((3,) ndarrays, 0 to 1) and ``shininess``.
    """
    from resources import read_json

    raw = read_json("materials.json")
    return {
        kind: {key: np.asarray(raw[kind][key], float) for key in ("ambient", "diffuse", "specular", "shininess")}
        for kind in ("muscle", "tendon")
    }


def mix_materials(tendon: np.ndarray) -> dict[str, np.ndarray]:
    """Linear mix of the muscle and tendon materials by tendon value.

    Parameters
    ----------
    tendon : (...,) ndarray
        Tendon values, 0 (muscle) to 1 (tendon).

    Returns
    -------
    dict
        ``ambient``, ``diffuse``, ``specular`` of shape (..., 3) and
        ``shininess`` of shape (...,).
    """
    t = np.asarray(tendon, float)
    m = load_materials()
    out = {
        key: (1.0 - t)[..., None] * m["muscle"][key] + t[..., None] * m["tendon"][key]
        for key in ("ambient", "diffuse", "specular")
    }
    out["shininess"] = (1.0 - t) * float(m["muscle"]["shininess"]) + t * float(m["tendon"]["shininess"])
    return out


# ---------------------------------------------------------------------------
# Small vectorised helpers


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def rotation_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The smallest rotations taking unit vectors ``a`` to ``b``.

    Parameters
    ----------
    a, b : (M, 3) ndarray
        Unit vectors.

    Returns
    -------
    (M, 3, 3) ndarray
        Rotation matrices (column-vector convention). Opposite vectors get a
        half turn about an axis perpendicular to ``a``.

    Notes
    -----
    With ``v = a x b`` and ``c = a . b`` the rotation is ``c I + [v]x + v
    v^T / (1 + c)``, written entry by entry; pairs more than 120 degrees
    apart take the axis-angle form instead, which stays exact to a half turn.
    """
    v = _cross(a, b)
    c = np.sum(a * b, axis=1)
    far = c < -0.5
    w = v / np.where(far, 1.0, 1.0 + c)[:, None]
    out = w[:, :, None] * v[:, None, :]
    for k in range(3):
        out[:, k, k] += c
    out[:, 0, 1] -= v[:, 2]
    out[:, 0, 2] += v[:, 1]
    out[:, 1, 0] += v[:, 2]
    out[:, 1, 2] -= v[:, 0]
    out[:, 2, 0] -= v[:, 1]
    out[:, 2, 1] += v[:, 0]
    if np.any(far):
        out[far] = _rotation_between_far(a[far], b[far])
    return out


def _rotation_between_far(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """:func:`rotation_between` by axis and angle (for any pair, including
    opposite vectors)."""
    axis = _cross(a, b)
    s = np.linalg.norm(axis, axis=1)
    c = np.sum(a * b, axis=1)
    flip = s < 1e-12
    if np.any(flip):
        helper = np.eye(3)[np.argmin(np.abs(a[flip]), axis=1)]
        perp = _cross(a[flip], helper)
        perp /= np.linalg.norm(perp, axis=1, keepdims=True)
        axis[flip] = np.where((c[flip] < 0)[:, None], perp, 0.0)
        s[flip] = np.where(c[flip] < 0, 1.0, 0.0)
        c = np.where(flip, np.sign(c), c)
    k = np.divide(axis, s[:, None], out=np.zeros_like(axis), where=s[:, None] > 0)
    kx = np.zeros((len(a), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2] = -k[:, 2], k[:, 1]
    kx[:, 1, 0], kx[:, 1, 2] = k[:, 2], -k[:, 0]
    kx[:, 2, 0], kx[:, 2, 1] = -k[:, 1], k[:, 0]
    return np.eye(3) + s[:, None, None] * kx + (1.0 - c)[:, None, None] * (kx @ kx)


def _as_matrix(rotation, what: str) -> np.ndarray | None:
    if rotation is None:
        return None
    if isinstance(rotation, Rotation):
        return rotation.as_matrix()
    m = np.asarray(rotation, float)
    if m.shape != (3, 3) or not np.all(np.isfinite(m)):
        raise MuscleBenchError(f"pose: expected {what} a finite 3x3 rotation matrix, got shape {m.shape}")
    if np.abs(m @ m.T - np.eye(3)).max() > 1e-6 or np.linalg.det(m) < 0:
        raise MuscleBenchError(f"pose: expected {what} a rotation (orthonormal, det +1), got {m.tolist()}")
    return m


def _fan_vectors(ring: np.ndarray, ring_next: np.ndarray) -> np.ndarray:
    """``sum over l of ring_l x ring_next_l`` per slice, (M, 3, S), by
    reductions that never store the products."""
    out = np.empty(ring.shape[:3])
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        out[:, i] = np.einsum("msl,msl->ms", ring[:, j], ring_next[:, k]) - np.einsum(
            "msl,msl->ms", ring[:, k], ring_next[:, j]
        )
    return out


def _extend(grid: np.ndarray) -> np.ndarray:
    """Component-first grids (M, 3, S, L) padded by one slice at each end
    (clamped: a copy of the end slice) and one vertex each side (wrapped)."""
    m, _, s, n_lat = grid.shape
    ext = np.empty((m, 3, s + 2, n_lat + 2))
    ext[:, :, 1:-1, 1:-1] = grid
    ext[:, :, 0, 1:-1] = grid[:, :, 0]
    ext[:, :, -1, 1:-1] = grid[:, :, -1]
    ext[:, :, :, 0] = ext[:, :, :, -2]
    ext[:, :, :, -1] = ext[:, :, :, 1]
    return ext


_SCRATCH = threading.local()


def _scratch(shape: tuple[int, ...], count: int) -> np.ndarray:
    """``count`` scratch arrays of ``shape``, (count, *shape), kept per thread
    for the last shape asked for: a frame loop writes into pages it has
    already touched instead of faulting in fresh ones every frame."""
    key = (shape, count)
    if getattr(_SCRATCH, "key", None) != key:
        _SCRATCH.key, _SCRATCH.buffer = key, np.empty((count, *shape))
    return _SCRATCH.buffer


def _normals_soa(ext: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Unit normals (M, 3, S, L) by the 3x3 rule from an :func:`_extend`-ed
    grid, written into ``out`` when given.

    With corners b- b+ (previous slice, previous and next vertex) and a- a+
    (next slice), the averaged latitudinal difference is ``(d1 + d2) / 2``
    and the longitudinal one ``(d1 - d2) / 2`` with the diagonals ``d1 = a+
    - b-`` and ``d2 = b+ - a-``; their cross product is ``d2 x d1``. The
    differences are kept one component at a time (M, S, L) in scratch
    arrays (:func:`_scratch`) and the cross product is written straight
    into the result.
    """
    m, _, s, n_lat = ext.shape[0], 3, ext.shape[2] - 2, ext.shape[3] - 2
    work = _scratch((m, s, n_lat), 8)
    d1, d2, tmp, length = work[0:3], work[3:6], work[6], work[7]
    for c in range(3):
        np.subtract(ext[:, c, 2:, 2:], ext[:, c, :-2, :-2], out=d1[c])
        np.subtract(ext[:, c, :-2, 2:], ext[:, c, 2:, :-2], out=d2[c])
    normal = np.empty((m, 3, s, n_lat)) if out is None else out
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        np.multiply(d2[j], d1[k], out=normal[:, i])
        np.multiply(d2[k], d1[j], out=tmp)
        normal[:, i] -= tmp
    np.multiply(normal[:, 0], normal[:, 0], out=length)
    for c in (1, 2):
        np.multiply(normal[:, c], normal[:, c], out=tmp)
        length += tmp
    np.sqrt(length, out=length)
    normal /= length[:, None]
    return normal


def vertex_normals(vertices: np.ndarray) -> np.ndarray:
    """Unit normals by the thesis' 3x3 rule (thesis 4.7.1).

    For vertex (s, i), take the four corners of its 3x3 neighbourhood
    (wrapping around the slice, clamped at the end slices), average the two
    latitudinal and the two longitudinal corner differences and cross them.
    With loops counter-clockwise about the origin-to-insertion direction the
    latitudinal x longitudinal cross product points outward.

    Parameters
    ----------
    vertices : (LONG, LAT, 3) ndarray

    Returns
    -------
    (LONG, LAT, 3) ndarray
    """
    grid = np.moveaxis(np.asarray(vertices, float), -1, 0)[None]
    return np.moveaxis(_normals_soa(_extend(grid))[0], 0, -1)


# ---------------------------------------------------------------------------
# The line of action and the slabs (default mode)


def centre_tangents(centres: np.ndarray) -> np.ndarray:
    """Unit tangents (M, S, 3) of slice-centre polylines (M, S, 3): central
    differences inside, one-sided at the ends."""
    t = np.empty_like(centres)
    t[:, 1:-1] = centres[:, 2:] - centres[:, :-2]
    t[:, 0] = centres[:, 1] - centres[:, 0]
    t[:, -1] = centres[:, -1] - centres[:, -2]
    return t / np.linalg.norm(t, axis=2, keepdims=True)


def _dense(values: np.ndarray) -> np.ndarray:
    """(M, S, ...) -> (M, DENSE (S - 1) + 1, ...): linear in each gap, the
    given values at every DENSE-th sample."""
    w = (np.arange(DENSE) / DENSE).reshape((1, 1, DENSE) + (1,) * (values.ndim - 2))
    a, b = values[:, :-1, None], values[:, 1:, None]
    inner = (a + w * (b - a)).reshape((values.shape[0], -1) + values.shape[2:])
    return np.concatenate([inner, values[:, -1:]], axis=1)


def _arc_table(curve: np.ndarray) -> np.ndarray:
    """(M, N) arc length from the first sample of polylines (M, N, 3)."""
    steps = np.linalg.norm(np.diff(curve, axis=1), axis=2)
    return np.concatenate([np.zeros((len(curve), 1)), np.cumsum(steps, axis=1)], axis=1)


def hermite_basis(sigma: np.ndarray) -> np.ndarray:
    """The cubic Hermite basis (..., 4) at parameters ``sigma`` (...): the
    weights of the origin, the origin's tangent, the insertion and the
    insertion's tangent."""
    s = np.asarray(sigma, float)
    s2, s3 = s * s, s * s * s
    return np.stack([2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2], axis=-1)


def hermite_curve(
    origins: np.ndarray,
    insertions: np.ndarray,
    t0: np.ndarray,
    t1: np.ndarray,
    sigma: np.ndarray,
    *,
    basis: np.ndarray | None = None,
) -> np.ndarray:
    """Cubic Hermite curves from origins to insertions leaving along unit
    tangents ``t0`` and arriving along ``t1`` (all (M, 3)), at parameters
    ``sigma`` (M, N) in [0, 1]; returns (M, N, 3).

    Each end's tangent has the length ``chord / cos(alpha / 2)^2``, alpha
    the angle between that end's tangent and the chord (at most
    :data:`MAX_HANDLE` chords): the handle of the circular arc that leaves
    that end along its tangent and reaches the other end. When both ends
    make one angle with the chord the curve follows that arc, so a bend
    spreads over the muscle instead of gathering at the ends. ``basis``,
    :func:`hermite_basis` of ``sigma``, when the caller has it.
    """
    line = insertions - origins
    chord = np.linalg.norm(line, axis=1)
    direction = line / chord[:, None]

    def handle(t):
        cos_alpha = np.clip(np.sum(t * direction, axis=1), -1.0, 1.0)
        half = 0.5 * (1.0 + cos_alpha)
        return (chord * np.minimum(1.0 / np.maximum(half, 1e-12), MAX_HANDLE))[:, None]

    controls = np.stack([origins, handle(t0) * t0, insertions, handle(t1) * t1], axis=1)
    return (hermite_basis(sigma) if basis is None else basis) @ controls


def _rodrigues(rotvec: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of rotation vectors (..., 3)."""
    angle = np.linalg.norm(rotvec, axis=-1)
    k = np.divide(rotvec, angle[..., None], out=np.zeros_like(rotvec), where=angle[..., None] > 1e-15)
    kx = np.zeros(rotvec.shape + (3,))
    kx[..., 0, 1], kx[..., 0, 2] = -k[..., 2], k[..., 1]
    kx[..., 1, 0], kx[..., 1, 2] = k[..., 2], -k[..., 0]
    kx[..., 2, 0], kx[..., 2, 1] = -k[..., 1], k[..., 0]
    s, c = np.sin(angle)[..., None, None], np.cos(angle)[..., None, None]
    return np.eye(3) + s * kx + (1.0 - c) * (kx @ kx)


def _rotate(rotvec: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors ``v`` (..., 3) turned by rotation vectors (..., 3) (Rodrigues)."""
    angle = np.linalg.norm(rotvec, axis=-1, keepdims=True)
    k = np.divide(rotvec, angle, out=np.zeros_like(rotvec), where=angle > 1e-15)
    c, s = np.cos(angle), np.sin(angle)
    return v * c + _cross(k, v) * s + k * (np.sum(k * v, axis=-1, keepdims=True) * (1.0 - c))


def slab_volumes(
    rel: np.ndarray,
    centres_rel: np.ndarray,
    normals: np.ndarray,
    cap_heights: np.ndarray,
    *,
    areas: bool = False,
    nxt: np.ndarray | None = None,
):
    """Volume of each slab of closed muscle surfaces, (M, S - 1).

    Slab ``k`` is bounded by the strip of quads between slices ``k`` and
    ``k + 1`` and by the two slices' fans about their centres; the first and
    last slabs also hold the end caps, cones of ``cap_heights`` (M, 2) over
    the end slices along their outward normals. The slabs tile the closed
    surface, so they sum to its volume (divergence theorem, ``det / 6`` per
    triangle) however the slices tilt.

    Parameters
    ----------
    rel : (M, 3, S, L) ndarray
        Component-first grids relative to any point per muscle.
    centres_rel : (M, S, 3) ndarray
        Slice centres relative to the same points.
    normals : (M, S, 3) ndarray
        Unit slice normals towards the insertion.
    cap_heights : (M, 2) ndarray
    areas : bool, keyword-only
        Also return the slices' areas (M, S), their fans projected on their
        normals.
    nxt : (M, 3, S, L) ndarray, optional, keyword-only
        ``rel`` with every slice's vertices shifted by one (vertex ``l + 1``
        at ``l``), when the caller has it (a padded grid's view).
    """
    if nxt is None:
        nxt = np.roll(rel, -1, axis=3)
    fan = _fan_vectors(rel, nxt)
    p00, p01, p10, p11 = rel[:, :, :-1], nxt[:, :, :-1], rel[:, :, 1:], nxt[:, :, 1:]
    d = p01 - p10
    side = np.zeros(p00.shape[0:1] + p00.shape[2:3])
    for i, j, k in ((0, 1, 2), (1, 2, 0), (2, 0, 1)):
        side += np.einsum("msl,msl->ms", p00[:, i], d[:, j] * p11[:, k] - d[:, k] * p11[:, j])
    caps = np.einsum("msc,mcs->ms", centres_rel, fan)
    volumes = (side + caps[:, 1:] - caps[:, :-1]) / 6.0
    volumes[:, 0] += cap_heights[:, 0] * np.einsum("mc,mc->m", normals[:, 0], fan[:, :, 0]) / 6.0
    volumes[:, -1] += cap_heights[:, 1] * np.einsum("mc,mc->m", normals[:, -1], fan[:, :, -1]) / 6.0
    if areas:
        return volumes, 0.5 * np.einsum("mcs,msc->ms", fan, normals)
    return volumes


def crossing_slices(rel: np.ndarray, centres_rel: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(M, S - 1) whether slices ``k`` and ``k + 1`` cross inside the muscle:
    some vertex of ``k + 1`` not ahead of plane ``k``, or of ``k`` not behind
    plane ``k + 1`` (grids as :func:`slab_volumes` takes them)."""
    ahead = np.einsum(
        "mcsl,msc->msl", rel[:, :, 1:] - np.swapaxes(centres_rel[:, :-1], 1, 2)[..., None], normals[:, :-1]
    )
    behind = np.einsum(
        "mcsl,msc->msl", rel[:, :, :-1] - np.swapaxes(centres_rel[:, 1:], 1, 2)[..., None], normals[:, 1:]
    )
    return (ahead.min(axis=2) <= 0.0) | (behind.max(axis=2) >= 0.0)


def _along(curve: np.ndarray, arc: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``targets`` (M, K) along polylines ``curve``
    (M, N, 3) whose arc tables are ``arc`` (M, N)."""
    m, n = arc.shape
    # one search over all muscles' tables, each shifted past the one before
    shift = (np.arange(m) * (2.0 * max(float(arc[:, -1].max()), float(np.abs(targets).max())) + 1.0))[:, None]
    found = np.searchsorted((arc + shift).ravel(), (targets + shift).ravel(), side="right").reshape(targets.shape)
    base = np.arange(m)[:, None] * n
    flat = np.clip(found - base - 1, 0, n - 2) + base
    table, points = arc.ravel(), curve.reshape(-1, 3)
    a0, a1 = table[flat], table[flat + 1]
    frac = np.clip((targets - a0) / np.maximum(a1 - a0, 1e-300), 0.0, 1.0)[..., None]
    p0 = points[flat]
    return p0 + frac * (points[flat + 1] - p0)


def _angles_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (radians) between unit vectors, by the robust atan2 form."""
    return np.arctan2(np.linalg.norm(_cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def fan_limited(
    rotations: np.ndarray,
    centres: np.ndarray,
    rest_normals: np.ndarray,
    rest_fan: np.ndarray,
    radial: np.ndarray,
    scales: np.ndarray,
    reach_bound: np.ndarray | None = None,
    axial: np.ndarray | None = None,
) -> np.ndarray:
    """Slice rotations (M, S, 3, 3) whose consecutive planes do not meet
    inside the muscle where the line of action bends tightly.

    When a slice plane turns by ``phi`` towards direction ``b`` from one
    slice to the next, a gap ``g`` further on, the two planes meet at about
    ``g / phi`` from the line on the ``b`` side; the slices reach ``w`` that
    way (the furthest of their posed vertices, from ``radial`` (M, 3, S, L),
    offsets from the centres across the line before turning, times
    ``scales`` (M, S), plus ``axial``, the offsets along it), so they stay apart while
    ``phi`` is under ``2 arcsin(g / (2 m w))``, ``m`` being :data:`FAN_MARGIN` (or their rest angle, if
    larger). Where the perpendicular slices of a bend turn faster than that,
    the slices take the orientations the perpendicular ones have a little
    earlier or later along the sequence: the turn is shared out, in
    proportion to the room left, over the gaps that have some (in proportion
    to the room itself when there is not enough), and the end slices keep
    theirs. Muscles whose bends need none of this are returned unchanged;
    ``reach_bound`` (M, S), a bound on each slice's reach when known, lets a
    frame whose every turn is within the room that radius leaves skip the
    directional reach.
    """
    normals = np.einsum("msij,msj->msi", rotations, rest_normals)
    n0, n1 = normals[:, :-1], normals[:, 1:]
    phi = _angles_between(n0, n1)
    gap = np.linalg.norm(np.diff(centres, axis=1), axis=2)
    if reach_bound is not None:
        bounded = reach_bound
        widest = np.maximum(bounded[:, :-1], bounded[:, 1:])
        bound = 2.0 * np.arcsin(np.minimum(1.0, gap / (FAN_MARGIN * 2.0 * np.maximum(widest, 1e-9))))
        if np.all(phi <= np.maximum(rest_fan + 1e-9, bound)):
            return rotations
    towards = n1 - np.sum(n1 * n0, axis=2, keepdims=True) * n0
    towards /= np.maximum(np.linalg.norm(towards, axis=2, keepdims=True), 1e-15)
    offsets = radial * scales[:, None, :, None]
    if axial is not None:
        offsets = offsets + axial
    posed = np.einsum("msij,mjsl->msil", rotations, offsets)
    reach = np.maximum(
        np.einsum("msil,msi->msl", posed[:, :-1], towards).max(axis=2),
        np.einsum("msil,msi->msl", posed[:, 1:], towards).max(axis=2),
    )
    room = np.maximum(
        rest_fan + 1e-9, 2.0 * np.arcsin(np.minimum(1.0, gap / (FAN_MARGIN * 2.0 * np.maximum(reach, 1e-9))))
    )
    tight = np.any(phi > room, axis=1)
    if not np.any(tight):
        return rotations
    out = rotations.copy()
    for k in np.flatnonzero(tight):
        total = phi[k].sum()
        if room[k].sum() <= total:
            turn = room[k] * (total / room[k].sum())
        else:
            turn = np.minimum(phi[k], room[k])
            slack = room[k] - turn
            turn = turn + slack * ((total - turn.sum()) / slack.sum())
        wanted = np.concatenate([[0.0], np.cumsum(turn)])
        have = np.concatenate([[0.0], np.cumsum(phi[k])])
        j = np.clip(np.searchsorted(have, wanted, side="right") - 1, 0, len(phi[k]) - 1)
        f = np.clip((wanted - have[j]) / np.maximum(phi[k][j], 1e-15), 0.0, 1.0)
        step = Rotation.from_matrix(np.swapaxes(rotations[k, :-1], 1, 2) @ rotations[k, 1:]).as_rotvec()
        out[k] = rotations[k, j] @ _rodrigues(f[:, None] * step[j])
        out[k, 0], out[k, -1] = rotations[k, 0], rotations[k, -1]
    return out


def _path_curves(paths, m: int, origins: np.ndarray, insertions: np.ndarray, n: int, names) -> dict[int, np.ndarray]:
    """The given centrelines as C1 curves sampled at ``n`` points, by muscle."""
    if paths is None:
        return {}
    paths = list(paths)
    if len(paths) != m:
        raise MuscleBenchError(f"pose: expected {m} paths (one per muscle, or None), got {len(paths)}")
    out = {}
    for k, path in enumerate(paths):
        if path is None:
            continue
        pts = np.asarray(path, float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 2 or not np.all(np.isfinite(pts)):
            raise MuscleBenchError(
                f"pose {names[k]!r}: expected a path of at least 2 finite (x, y, z) points, got shape {pts.shape}"
            )
        scale = max(1.0, float(np.linalg.norm(insertions[k] - origins[k])))
        for end, point, what in ((pts[0], origins[k], "origin"), (pts[-1], insertions[k], "insertion")):
            if np.linalg.norm(end - point) > 1e-6 * scale:
                raise MuscleBenchError(
                    f"pose {names[k]!r}: expected the path to run from the origin to the insertion, got its "
                    f"{what} end at {end.tolist()}, not {point.tolist()}"
                )
        chords = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        keep = np.concatenate([[True], chords > 1e-9])
        pts, chords = pts[keep], chords[chords > 1e-9]
        if len(pts) < 2:
            raise MuscleBenchError(
                f"pose {names[k]!r}: expected a path of some length, got all its points at one place"
            )
        knots = np.concatenate([[0.0], np.cumsum(chords)]) / chords.sum()
        knots[-1] = 1.0
        out[k] = open_spline(pts, knots, np.linspace(0.0, 1.0, n))
    return out


def _pose_default(stack, o, i, r_o, r_i, paths, out):
    """Default-mode posing (see :func:`pose_stack`)."""
    m, n_long, n_lat = len(stack.wireframes), stack.axial.shape[2], stack.axial.shape[3]
    names = stack.names
    rot_o, rot_i = _end_matrices(r_o), _end_matrices(r_i)
    t0 = np.einsum("mij,mj->mi", rot_o, stack.rest_tangents[:, 0])
    t1 = np.einsum("mij,mj->mi", rot_i, stack.rest_tangents[:, -1])
    if all(r is None for r in r_o + r_i):
        twist = np.zeros((m, 3))
    else:
        twist = Rotation.from_matrix(rot_i @ np.swapaxes(rot_o, 1, 2)).as_rotvec()
    sigma = stack.dense_sigma
    offsets = stack.dense_offsets
    if any(r is not None for r in r_o):
        offsets = np.einsum("mij,mnj->mni", rot_o, offsets)
    turned = np.any(twist != 0.0)
    if turned:
        offsets = _rotate(sigma[..., None] * twist[:, None], offsets)
    curve = hermite_curve(o, i, t0, t1, sigma, basis=stack.dense_basis)
    curve += offsets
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
    centres = _along(curve, arc, targets)
    tangents = centre_tangents(centres)
    hermite = np.array([k not in given for k in range(m)])
    tangents[hermite, 0], tangents[hermite, -1] = t0[hermite], t1[hermite]
    for k in given:
        ends = curve[k, [1, -1]] - curve[k, [0, -2]]
        tangents[k, [0, -1]] = ends / np.linalg.norm(ends, axis=1, keepdims=True)
    fractions = targets / length[:, None]
    if turned:
        base = _rodrigues(fractions[..., None] * twist[:, None]) @ rot_o[:, None]
    else:
        base = np.broadcast_to(rot_o[:, None], (m, n_long, 3, 3))
    carried = np.einsum("msij,msj->msi", base, stack.rest_tangents)
    rotations = rotation_between(carried.reshape(-1, 3), tangents.reshape(-1, 3)).reshape(m, n_long, 3, 3) @ base
    depth_ratio = slice_depths(stack.arc_positions) / slice_depths(targets)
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
        frames = rotations @ stack.rest_frames
        normals = np.einsum("msij,msj->msi", rotations, stack.rest_normals)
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
            steer = Rotation.from_matrix((rotations @ np.swapaxes(base, 2, 3)).reshape(-1, 3, 3)).as_rotvec()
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
    if out is not None and out.stack is stack:
        ext, grid, normal_grid = out.relative, out.grid, out.normal_grid
    else:
        ext = np.empty((m, 3, n_long + 2, n_lat + 2))
        grid, normal_grid = np.empty(stack.axial.shape), np.empty(stack.axial.shape)
    inner = ext[:, :, 1:-1, 1:-1]
    placed = np.empty((m, n_long, 3, 4))
    placed[..., 0] = frames[..., 0]
    np.multiply(frames[..., 1:], scales[..., None, None], out=placed[..., 1:3])
    placed[..., 3] = centres_rel
    np.matmul(placed, stack.local_placed, out=np.swapaxes(inner, 1, 2))
    ext[:, :, 0, 1:-1] = inner[:, :, 0]
    ext[:, :, -1, 1:-1] = inner[:, :, -1]
    ext[:, :, :, 0] = ext[:, :, :, -2]
    ext[:, :, :, -1] = ext[:, :, :, 1]
    np.add(inner, o[:, :, None, None], out=grid)
    _normals_soa(ext, out=normal_grid)
    return dict(
        relative=ext,
        grid=grid,
        normal_grid=normal_grid,
        centres=centres,
        rotations=rotations,
        positions=targets,
        depths=slice_depths(targets),
        scales=scales,
        slice_normals=normals,
        warnings=tuple(tuple(w) for w in warnings),
        lengths=length,
        slab_volumes=volumes,
    )


def ring_moments(local: np.ndarray) -> dict[str, np.ndarray]:
    """The rest sums over each ring (and each pair of consecutive rings) that
    a slab's volume is made of when every slice is posed as ``c + F diag(1,
    f, f) p`` (see :func:`slab_polynomials`).

    Parameters
    ----------
    local : (M, S, 3, L) ndarray
        Every vertex's coordinates ``p`` in its slice's rest frame (along the
        tangent, then across).

    Returns
    -------
    dict
        ``g`` (M, S, 3): ``sum p_l x p_(l+1)``; ``m1``, ``m2``, ``n`` (M, S - 1,
        3, 3): ``sum (p_l x p_(l+1)) p'_(l+1)^T``, ``sum (p'_l x p'_(l+1))
        p_l^T`` and ``sum (p'_(l+1) - p'_l) p_l^T`` (``p`` one slice, ``p'``
        the next).
    """
    p = np.moveaxis(local, 2, -1)
    nxt = np.roll(p, -1, axis=2)
    edge = _cross(p, nxt)
    return {
        "g": edge.sum(axis=2),
        "m1": np.einsum("msli,mslj->msij", edge[:, :-1], nxt[:, 1:]),
        "m2": np.einsum("msli,mslj->msij", edge[:, 1:], p[:, :-1]),
        "n": np.einsum("msli,mslj->msij", nxt[:, 1:] - p[:, 1:], p[:, :-1]),
    }


#: Which entries of a 3x3 matrix each of its along/across blocks sums: (00,
#: 0r, r0, rr), as (9, 4) columns.
_BLOCK_MASKS = np.zeros((4, 3, 3))
_BLOCK_MASKS[0, 0, 0] = _BLOCK_MASKS[1, 0, 1:] = _BLOCK_MASKS[2, 1:, 0] = _BLOCK_MASKS[3, 1:, 1:] = 1.0
_BLOCKS = _BLOCK_MASKS.reshape(4, 9).T.copy()


def _blocks(w: np.ndarray) -> np.ndarray:
    """A 3x3 matrix's sums over its along/across blocks, (..., 4): 00, 0r, r0, rr."""
    return w.reshape(w.shape[:-2] + (9,)) @ _BLOCKS


def _transposed_times(frames: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``F^T v`` for stacks of 3x3 matrices (..., 3, 3) and vectors (..., 3)."""
    return (v[..., None, :] @ frames)[..., 0, :]


def slab_polynomials(frames: np.ndarray, centres: np.ndarray, stack: "WireframeStack") -> np.ndarray:
    """Six times each slab's volume as a polynomial in its two slices' radial
    factors, (M, S - 1, 8) coefficients of ``1, f0, f1, f0^2, f0 f1, f1^2,
    f0^2 f1, f0 f1^2``.

    A slice posed as ``c + F diag(1, f, f) p`` (frame ``F`` (M, S, 3, 3),
    rest coordinates ``p``) has edge products ``diag(f^2, f, f) (p_l x
    p_(l+1))`` in its frame, and the quads and fans of a slab (as
    :func:`slab_volumes` takes them, end caps included) reduce to the rest
    sums of :func:`ring_moments` contracted with the relative frame ``Q =
    F_k^T F_(k+1)`` and the centres' step in frame ``k``: a few small
    products per slab however many vertices a slice has, so the bulge that
    keeps the volume is solved exactly without touching the grid.
    """
    q = np.swapaxes(frames[:, :-1], 2, 3) @ frames[:, 1:]
    e = _transposed_times(frames[:, :-1], np.diff(centres, axis=1))
    qt = np.swapaxes(q, 2, 3)
    g = stack.ring_g
    a00, a0r, ar0, arr = np.moveaxis(_blocks(q * stack.ring_m1), -1, 0)
    b00, b0r, br0, brr = np.moveaxis(_blocks(qt * stack.ring_m2), -1, 0)
    # row a of Q^T [e] (the step's cross-product matrix, transposed) is e x (column a of Q)
    n00, n0r, nr0, nrr = np.moveaxis(_blocks(_cross(e[:, :, None], qt) * stack.ring_n), -1, 0)
    step = _transposed_times(q, e) * g[:, 1:]
    own = e * g[:, :-1]
    k = np.empty(q.shape[:2] + (8,))
    k[..., 0] = -n00
    k[..., 1] = own[..., 1] + own[..., 2] + ar0 - n0r
    k[..., 2] = step[..., 1] + step[..., 2] - nr0 - br0
    k[..., 3] = own[..., 0] + a00
    k[..., 4] = arr - nrr - brr
    k[..., 5] = step[..., 0] - b00
    k[..., 6] = a0r
    k[..., 7] = -b0r
    h = stack.cap_heights
    k[:, 0, 1] += h[:, 0] * stack.ring_area[:, 0, 1]
    k[:, 0, 3] += h[:, 0] * stack.ring_area[:, 0, 0]
    k[:, -1, 2] += h[:, 1] * stack.ring_area[:, -1, 1]
    k[:, -1, 5] += h[:, 1] * stack.ring_area[:, -1, 0]
    return k


def _crossing(
    frames: np.ndarray, centres: np.ndarray, normals: np.ndarray, factors: np.ndarray, stack: "WireframeStack"
) -> np.ndarray:
    """:func:`crossing_slices` for slices posed as ``c + F diag(1, f, f) p``,
    read from the rest coordinates ``p`` with each plane's normal taken into
    the other slice's frame: (M, S - 1) how far (mm) each pair's slices reach
    past each other's planes (crossing where >= 0; ``-inf`` for pairs kept
    apart by the bound). Each coordinate's largest size per slice bounds how
    far a slice reaches towards its neighbour's plane; only muscles whose
    bound comes within a slice's plane are checked vertex by vertex."""
    step = np.diff(centres, axis=1)
    ahead = _transposed_times(frames[:, 1:], normals[:, :-1])
    ahead[..., 1:] *= factors[:, 1:, None]
    behind = _transposed_times(frames[:, :-1], normals[:, 1:])
    behind[..., 1:] *= factors[:, :-1, None]
    gap_ahead = np.sum(step * normals[:, :-1], axis=2)
    gap_behind = np.sum(step * normals[:, 1:], axis=2)
    extent = stack.local_extent
    near = (gap_ahead - np.sum(np.abs(ahead) * extent[:, 1:], axis=2) <= 0.0) | (
        gap_behind - np.sum(np.abs(behind) * extent[:, :-1], axis=2) <= 0.0
    )
    depth = np.full(step.shape[:2], -np.inf)
    for k in np.flatnonzero(near.any(axis=1)):
        low = (ahead[k, :, None] @ stack.local[k, 1:]).min(axis=(1, 2)) + gap_ahead[k]
        high = (behind[k, :, None] @ stack.local[k, :-1]).max(axis=(1, 2)) - gap_behind[k]
        depth[k] = np.maximum(-low, high)
    return depth


#: Values of the bulge at which :func:`solve_bulge` samples the cubic, and
#: the inverse of their Vandermonde matrix (values -> coefficients).
_NODES = np.array([-1.0, 0.0, 1.0, 2.0])
_FIT = np.linalg.inv(np.vander(_NODES, 4, increasing=True))


def solve_bulge(coefficients: np.ndarray, scales: np.ndarray, shape: np.ndarray, target: np.ndarray):
    """The factor ``x`` per muscle (M,) for which the slices' radial factors
    ``scales + x shape`` (M, S) give the closed surfaces' volumes ``target``
    (M,).

    The total is a cubic in ``x`` (each slab's volume is a cubic in its two
    slices' factors, :func:`slab_polynomials`): its coefficients come from
    its values at four bulges, and Newton steps from 0 find the root to
    rounding.

    Returns
    -------
    x : (M,) ndarray
    error : (M,) ndarray
        Relative volume error left (above rounding only when the cubic has
        no root near the bulge).
    """
    factors = scales[None] + _NODES[:, None, None] * shape[None]
    f0, f1 = factors[:, :, :-1], factors[:, :, 1:]
    mono = np.stack([f0, f1, f0 * f0, f0 * f1, f1 * f1, f0 * f0 * f1, f0 * f1 * f1])
    values = np.einsum("jnms,msj->nm", mono, coefficients[..., 1:]) + coefficients[..., 0].sum(axis=1)
    cubic = _FIT @ (values - 6.0 * target)
    x = np.zeros(len(target))
    for _ in range(50):
        value = cubic[0] + x * (cubic[1] + x * (cubic[2] + x * cubic[3]))
        slope = cubic[1] + x * (2.0 * cubic[2] + 3.0 * x * cubic[3])
        step = value / np.where(slope == 0.0, 1.0, slope)
        x -= step
        if np.all(np.abs(step) <= 1e-15 * (1.0 + np.abs(x))):
            break
    value = cubic[0] + x * (cubic[1] + x * (cubic[2] + x * cubic[3]))
    return x, np.abs(value / (6.0 * target))


def slab_values(coefficients: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Slab volumes (M, S - 1) of :func:`slab_polynomials` at radial factors
    (M, S)."""
    f0, f1 = factors[:, :-1], factors[:, 1:]
    mono = np.stack([np.ones_like(f0), f0, f1, f0 * f0, f0 * f1, f1 * f1, f0 * f0 * f1, f0 * f1 * f1], axis=-1)
    return np.einsum("msj,msj->ms", coefficients, mono) / 6.0


# ---------------------------------------------------------------------------
# Stacked wireframes and poses


@dataclass(frozen=True, eq=False)
class WireframeStack:
    """Wireframes of one resolution stacked on a leading muscle axis (M),
    holding only what posing reads. Grids are component-first, (M, 3, S, L),
    so every coordinate of a muscle is one contiguous block.

    Default mode reads: each vertex's offset from its slice centre split
    along the rest line's tangent (``axial``) and across it (``radial``,
    what the fan check reaches with), each slice's rest frame (``rest_frames``,
    columns: its plane's normal, then its two in-plane axes) with every
    vertex's coordinates in it (``local``, (M, S, 3, L); ``local_placed``
    with a row of ones, so one matmul places a slice, centre included;
    ``local_extent``, each coordinate's largest size), the ring sums its
    slabs' volumes are made of (``ring_g``, ``ring_m1``, ``ring_m2``,
    ``ring_n``, :func:`ring_moments`; ``ring_area``, twice a slice's area as
    ``f^2`` and ``f`` coefficients of its in-plane factor), the rest tangents, the slices' parameters on the
    rest line (``sigma``) and the line's bow off its rest Hermite curve at
    :data:`DENSE` samples per gap (``dense_offsets``), the slices' arc
    positions and the line's arc length, the contraction solved in arc
    length (``arc_placement``), the end caps' heights, every slab's rest
    volume and tendon share, which slice pairs already cross at rest, the
    rest angles between consecutive slices and each slice's largest radius.
    """

    wireframes: tuple[Wireframe, ...]
    in_plane: np.ndarray
    off_plane: np.ndarray
    placement: np.ndarray
    rest_positions: np.ndarray
    rest_depths: np.ndarray
    tendon: np.ndarray
    offsets: np.ndarray
    rest_normals: np.ndarray
    origin: np.ndarray
    direction: np.ndarray
    rest_length: np.ndarray
    tendon_length: np.ndarray
    axial: np.ndarray
    radial: np.ndarray
    rest_tangents: np.ndarray
    sigma: np.ndarray
    dense_sigma: np.ndarray
    dense_basis: np.ndarray
    dense_offsets: np.ndarray
    arc_positions: np.ndarray
    arc_length: np.ndarray
    arc_placement: np.ndarray
    cap_heights: np.ndarray
    rest_slab_volumes: np.ndarray
    slab_tendon: np.ndarray
    rest_crossing: np.ndarray
    rest_fan: np.ndarray
    rest_radius: np.ndarray
    rest_frames: np.ndarray
    local_placed: np.ndarray
    local_extent: np.ndarray
    ring_g: np.ndarray
    ring_m1: np.ndarray
    ring_m2: np.ndarray
    ring_n: np.ndarray
    ring_area: np.ndarray

    @property
    def names(self) -> list[str]:
        return [w.name for w in self.wireframes]

    @property
    def local(self) -> np.ndarray:
        """(M, S, 3, L) view: every vertex's coordinates in its slice's rest frame."""
        return self.local_placed[:, :, :3]


def stack_wireframes(wireframes: Sequence[Wireframe]) -> WireframeStack:
    """Stack wireframes of one resolution for :func:`pose_stack`.

    Raises
    ------
    MuscleBenchError
        For no wireframes or mixed resolutions.
    """
    wfs = tuple(wireframes)
    if not wfs:
        raise MuscleBenchError("pose: expected at least one wireframe, got none")
    shapes = {(w.long, w.lat) for w in wfs}
    if len(shapes) != 1:
        raise MuscleBenchError(f"pose: expected wireframes of one resolution to stack, got {sorted(shapes)}")

    def stack(attr):
        return np.stack([np.asarray(getattr(w, attr)) for w in wfs])

    tendon_length = np.array(
        [
            w.rest_positions[w.tendon_runs[0]] + w.rest_length_mm - w.rest_positions[w.long - 1 - w.tendon_runs[1]]
            for w in wfs
        ]
    )
    centres = stack("centres")
    origin = stack("origin")
    tangents = centre_tangents(centres)
    rel = stack("vertices") - centres[:, :, None, :]
    axial = np.sum(rel * tangents[:, :, None, :], axis=-1, keepdims=True) * tangents[:, :, None, :]
    chords = np.linalg.norm(np.diff(centres, axis=1), axis=2)
    sigma = np.concatenate([np.zeros((len(wfs), 1)), np.cumsum(chords, axis=1)], axis=1)
    sigma /= sigma[:, -1:]
    sigma[:, -1] = 1.0
    dense_sigma = _dense(sigma)
    rest_curve = hermite_curve(origin, stack("insertion"), tangents[:, 0], tangents[:, -1], dense_sigma)
    residual = centres - rest_curve[:, ::DENSE]
    dense_offsets = _dense(residual)
    dense_rest = rest_curve + dense_offsets
    arc = _arc_table(dense_rest)
    arc_positions = arc[:, ::DENSE].copy()
    tendon = stack("tendon")
    arc_placement = np.stack([placement_coefficients(a, t)[0] for a, t in zip(arc_positions, tendon)])
    normals = np.stack([w.frames[:, 2] for w in wfs])
    cap_heights = stack("cap_heights")
    rest_rel = np.ascontiguousarray(np.moveaxis(stack("vertices") - origin[:, None, None, :], -1, 1))
    centres_rel = centres - origin[:, None, :]
    slabs = slab_volumes(rest_rel, centres_rel, normals, cap_heights)
    # bulging scales each slice in its own plane, so tilted slices stay planar
    plane_frames = stack("frames")
    rest_frames = np.stack([plane_frames[..., 2, :], plane_frames[..., 0, :], plane_frames[..., 1, :]], axis=-1)
    local = np.ascontiguousarray(np.einsum("msji,mslj->msil", rest_frames, rel))
    moments = ring_moments(local)
    normals_local = np.einsum("msji,msj->msi", rest_frames, normals)
    along = normals_local * moments["g"]
    return WireframeStack(
        wireframes=wfs,
        in_plane=np.ascontiguousarray(np.moveaxis(stack("in_plane"), -1, 1)),
        off_plane=np.ascontiguousarray(np.moveaxis(stack("off_plane"), -1, 1)),
        placement=stack("placement"),
        rest_positions=stack("rest_positions"),
        rest_depths=stack("rest_depths"),
        tendon=stack("tendon"),
        offsets=stack("offsets"),
        rest_normals=np.stack([w.frames[:, 2] for w in wfs]),
        origin=stack("origin"),
        direction=np.stack([w.rest_direction for w in wfs]),
        rest_length=np.array([w.rest_length_mm for w in wfs]),
        tendon_length=tendon_length,
        axial=np.ascontiguousarray(np.moveaxis(axial, -1, 1)),
        radial=np.ascontiguousarray(np.moveaxis(rel - axial, -1, 1)),
        rest_tangents=tangents,
        sigma=sigma,
        dense_sigma=dense_sigma,
        dense_basis=hermite_basis(dense_sigma),
        dense_offsets=dense_offsets,
        arc_positions=arc_positions,
        arc_length=arc[:, -1].copy(),
        arc_placement=arc_placement,
        cap_heights=cap_heights,
        rest_slab_volumes=slabs,
        slab_tendon=0.5 * (tendon[:, 1:] + tendon[:, :-1]),
        rest_crossing=crossing_slices(rest_rel, centres_rel, normals),
        rest_fan=_angles_between(normals[:, :-1], normals[:, 1:]),
        rest_radius=np.linalg.norm(rel, axis=-1).max(axis=-1),
        rest_frames=rest_frames,
        local_placed=np.concatenate([local, np.ones(local[:, :, :1].shape)], axis=2),
        local_extent=np.abs(local).max(axis=-1),
        ring_g=moments["g"],
        ring_m1=moments["m1"],
        ring_m2=moments["m2"],
        ring_n=moments["n"],
        ring_area=np.stack([along[..., 0], along[..., 1] + along[..., 2]], axis=-1),
    )


@dataclass(frozen=True, eq=False)
class Pose:
    """One muscle posed for one origin and insertion.

    Attributes
    ----------
    wireframe : Wireframe
        What was posed.
    mode : str
        ``"default"`` or ``"thesis"``.
    origin, insertion : (3,) ndarray
        The new ends, mm.
    vertices, normals : (LONG, LAT, 3) ndarray
        The posed grid and its unit outward normals.
    centres : (LONG, 3) ndarray
        Slice centres: the line of action.
    rotations : (LONG, 3, 3) ndarray
        Each slice plane's rotation from rest.
    positions, depths : (LONG,) ndarray
        Slice distances from the origin along the new line, and their depths.
    scales : (LONG,) ndarray
        The bulging factor applied to each slice's radii.
    warnings : tuple of str
        What the model had to bend (tendons longer than the muscle, slices
        that cross).
    length_mm : float
        Arc length of the line of action.
    slab_volumes : (LONG - 1,) ndarray
        Volume of each slab of the closed surface (see :func:`slab_volumes`).
    cap_points : (2, 3) ndarray
        Apexes of the origin and insertion end caps.
    """

    wireframe: Wireframe
    mode: str
    origin: np.ndarray
    insertion: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray
    centres: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    depths: np.ndarray
    scales: np.ndarray
    warnings: tuple[str, ...] = ()
    length_mm: float = float("nan")
    slab_volumes: np.ndarray | None = None
    cap_points: np.ndarray | None = None

    @property
    def name(self) -> str:
        return self.wireframe.name

    @property
    def tendon(self) -> np.ndarray:
        """(LONG,) tendon value of each slice."""
        return self.wireframe.tendon

    @property
    def chord_mm(self) -> float:
        """Straight distance from origin to insertion."""
        return float(np.linalg.norm(self.insertion - self.origin))

    @property
    def slice_normals(self) -> np.ndarray:
        """(LONG, 3) unit normal of each posed slice plane."""
        return np.einsum("sij,sj->si", self.rotations, self.wireframe.frames[:, 2])

    @cached_property
    def slice_materials(self) -> dict[str, np.ndarray]:
        """Per-slice Table 4.1 materials mixed by tendon value."""
        return mix_materials(self.tendon)

    def vertex_material(self, key: str) -> np.ndarray:
        """Per-vertex ``ambient``/``diffuse``/``specular`` (LONG, LAT, 3) or
        ``shininess`` (LONG, LAT): a read-only broadcast of the slice's mix."""
        value = self.slice_materials[key]
        shape = self.vertices.shape[:2] + value.shape[1:]
        return np.broadcast_to(value[:, None], shape)

    @property
    def rgb(self) -> np.ndarray:
        """(LONG, LAT, 3) uint8 colour: the diffuse material."""
        return np.round(self.vertex_material("diffuse") * 255.0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class PoseStack:
    """Poses of stacked muscles. Grids are component-first (M, 3, S, L);
    ``relative`` is the grid relative to each muscle's new origin, padded as
    :func:`_extend` does (what normals and measures read). ``positions``
    are arc lengths along the line of action in default mode (distances
    along the straight line in thesis mode), ``lengths`` (M,) the line's arc
    lengths and ``slab_volumes`` (M, S - 1) the closed surfaces' slabs
    (:func:`slab_volumes`).
    """

    stack: WireframeStack
    mode: str
    origins: np.ndarray
    insertions: np.ndarray
    relative: np.ndarray
    grid: np.ndarray
    normal_grid: np.ndarray
    centres: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    depths: np.ndarray
    scales: np.ndarray
    slice_normals: np.ndarray
    warnings: tuple[tuple[str, ...], ...]
    lengths: np.ndarray
    slab_volumes: np.ndarray

    @property
    def cap_points(self) -> np.ndarray:
        """(M, 2, 3) apexes of the origin and insertion end caps."""
        h = self.stack.cap_heights
        return np.stack(
            [
                self.centres[:, 0] - h[:, :1] * self.slice_normals[:, 0],
                self.centres[:, -1] + h[:, 1:] * self.slice_normals[:, -1],
            ],
            axis=1,
        )

    @property
    def vertices(self) -> np.ndarray:
        """(M, LONG, LAT, 3) view of the posed grids."""
        return np.moveaxis(self.grid, 1, -1)

    @property
    def normals(self) -> np.ndarray:
        """(M, LONG, LAT, 3) view of the unit normals."""
        return np.moveaxis(self.normal_grid, 1, -1)

    @property
    def poses(self) -> list[Pose]:
        """One :class:`Pose` per muscle (views into the stacked arrays)."""
        vertices, normals = self.vertices, self.normals
        return [
            Pose(
                wireframe=w,
                mode=self.mode,
                origin=self.origins[m],
                insertion=self.insertions[m],
                vertices=vertices[m],
                normals=normals[m],
                centres=self.centres[m],
                rotations=self.rotations[m],
                positions=self.positions[m],
                depths=self.depths[m],
                scales=self.scales[m],
                warnings=self.warnings[m],
                length_mm=float(self.lengths[m]),
                slab_volumes=self.slab_volumes[m],
                cap_points=self.cap_points[m],
            )
            for m, w in enumerate(self.stack.wireframes)
        ]


def _end_rotations(values, m: int, what: str) -> list[np.ndarray | None]:
    if values is None:
        return [None] * m
    if (
        isinstance(values, Rotation)
        and values.single
        or (not isinstance(values, (list, tuple)) and np.ndim(values) == 2)
    ):
        values = [values] * m
    values = list(values)
    if len(values) != m:
        raise MuscleBenchError(f"pose: expected {m} {what}s, got {len(values)}")
    return [_as_matrix(v, what) for v in values]


_IDENTITY = np.eye(3)
_IDENTITY.flags.writeable = False


def _end_matrices(rotations: list[np.ndarray | None]) -> np.ndarray:
    """(M, 3, 3) end rotations, the identity where none is given."""
    if all(r is None for r in rotations):
        return np.broadcast_to(_IDENTITY, (len(rotations), 3, 3))
    return np.stack([_IDENTITY if r is None else r for r in rotations])


def _slice_rotations(r_origin: np.ndarray, r_insertion: np.ndarray, fractions: np.ndarray, mode: str) -> np.ndarray:
    """Rotations of the slices between two end rotations, distributed by
    fraction of length from the origin: linear Euler angles (x, y, z) in
    thesis mode, quaternion slerp by default. Shapes (M,3,3), (M,3,3), (M,S)."""
    m, s = fractions.shape
    if mode == "thesis":
        e0 = Rotation.from_matrix(r_origin).as_euler("xyz")
        e1 = Rotation.from_matrix(r_insertion).as_euler("xyz")
        angles = e0[:, None] + fractions[..., None] * (e1 - e0)[:, None]
        return Rotation.from_euler("xyz", angles.reshape(-1, 3)).as_matrix().reshape(m, s, 3, 3)
    relative = Rotation.from_matrix(r_insertion @ np.swapaxes(r_origin, 1, 2)).as_rotvec()
    steps = (
        Rotation.from_rotvec((fractions[..., None] * relative[:, None]).reshape(-1, 3)).as_matrix().reshape(m, s, 3, 3)
    )
    return steps @ r_origin[:, None]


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
    that leaves the origin along the origin slice's (rotated) rest tangent
    and reaches the insertion along the insertion's (:func:`hermite_curve`,
    plus the rest line's own bow carried with the ends' rotations), or the
    given ``paths``. Slices are placed along its arc length by the
    contraction (tendon keeping its length), turned by the smallest rotation
    that keeps them on the curve's tangent after the ends' rotations are
    shared out by arc length, and their radii scaled: first each slice by
    its change of depth (:func:`bulge_scales`, tendon rigid), then the
    muscle part of every slice by one factor per muscle, the root of a cubic
    (:func:`slab_polynomials`, :func:`solve_bulge`), so that the closed
    surface (:func:`slab_volumes`, end caps included) keeps its rest volume.
    Radii scale in each slice's own plane, so slices tilted off the line stay
    flat. Where consecutive slices would cross inside the muscle (a bend too
    tight for a wide muscle), its slices turn less of the way from the ends'
    shared-out rotations towards the tangent (:data:`TURN_SHARES`, keeping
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
    # The in-plane layout is built in ``grid``'s buffer (overwritten with the
    # posed grid at the end): the only full-size arrays written here are the
    # three the result keeps (each first write of a fresh page costs a fault).
    n_long, n_lat = positions.shape[1], stack.in_plane.shape[-1]
    if out is not None and out.stack is stack:
        ext, grid, normal_grid = out.relative, out.grid, out.normal_grid
    else:
        ext = np.empty((m, 3, n_long + 2, n_lat + 2))
        grid, normal_grid = np.empty(stack.in_plane.shape), np.empty(stack.in_plane.shape)
    np.multiply(scales[:, None, :, None], stack.in_plane, out=grid)
    grid += stack.off_plane
    inner = ext[:, :, 1:-1, 1:-1]
    if all(r is None for r in r_o + r_i):
        rotations = np.broadcast_to(line_rotation[:, None], (m, n_long, 3, 3))
        np.matmul(line_rotation[:, None], np.swapaxes(grid, 1, 2), out=np.swapaxes(inner, 1, 2))
    else:
        start = np.stack([line_rotation[k] if r is None else r for k, r in enumerate(r_o)])
        end = np.stack([line_rotation[k] if r is None else r for k, r in enumerate(r_i)])
        rotations = _slice_rotations(start, end, positions / length[:, None], mode)
        np.matmul(rotations, np.swapaxes(grid, 1, 2), out=np.swapaxes(inner, 1, 2))
    inner += np.swapaxes(centres_rel, 1, 2)[..., None]
    ext[:, :, 0, 1:-1] = inner[:, :, 0]
    ext[:, :, -1, 1:-1] = inner[:, :, -1]
    ext[:, :, :, 0] = ext[:, :, :, -2]
    ext[:, :, :, -1] = ext[:, :, :, 1]
    np.add(inner, o[:, :, None, None], out=grid)
    slice_normals = np.einsum("msij,msj->msi", rotations, stack.rest_normals)
    _normals_soa(ext, out=normal_grid)
    arc = np.linalg.norm(np.diff(centres_rel, axis=1), axis=2).sum(axis=1)
    volumes = slab_volumes(inner, centres_rel, slice_normals, stack.cap_heights)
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


def bulge_scales(depth_ratio: np.ndarray, tendon: np.ndarray, mode: str) -> np.ndarray:
    """Radius factor of each slice for ``depth_ratio = depth0 / depth``.

    Thesis mode: ``sqrt(depth0 / depth)`` on every slice, so each slice's
    area x depth is kept. Default: the tendon part ``t`` of a slice's area is
    rigid and only its muscle part ``1 - t`` keeps its volume, so the area
    factor is ``t + (1 - t) * depth0 / depth``. Pure tendon keeps its geometry
    exactly, pure muscle bulges as in the thesis, and to first order in the
    change of depth this is the "exponent scaled by 1 - t" rule
    (``(depth0/depth) ** ((1 - t) / 2)``); unlike that rule it keeps the
    muscle-only volume exactly (see :func:`pipeline.model.measures.measure`).
    """
    if mode == "thesis":
        return np.sqrt(depth_ratio)
    return np.sqrt(tendon + (1.0 - tendon) * depth_ratio)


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
    volumes (:func:`slab_volumes`, end caps included) follow the new grid.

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
    volumes = slab_volumes(ext[:, :, 1:-1, 1:-1], centres_rel, poses.slice_normals, poses.stack.cap_heights)
    return dataclasses.replace(poses, relative=ext, grid=grid, normal_grid=_normals_soa(ext), slab_volumes=volumes)
