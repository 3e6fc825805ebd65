"""The line of action of a posed muscle: the Hermite curve from origin to
insertion, the centrelines callers give instead, and the arc-length tables
along which the slices are placed.
"""

from __future__ import annotations

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.wireframe import open_spline

#: Curve samples per slice gap for the arc-length tables of the line of action.
DENSE = 4
#: Longest Hermite handle of the line of action, in chords.
MAX_HANDLE = 3.0


def centre_tangents(centres: np.ndarray) -> np.ndarray:
    """Unit tangents (M, S, 3) of slice-centre polylines (M, S, 3): central
    differences inside, one-sided at the ends."""
    from pipeline.model import kernels

    return kernels.centre_tangents(np.ascontiguousarray(centres, dtype=float))


def _dense(values: np.ndarray) -> np.ndarray:
    """(M, S, ...) -> (M, DENSE (S - 1) + 1, ...): linear in each gap, the
    given values at every DENSE-th sample."""
    w = (np.arange(DENSE) / DENSE).reshape((1, 1, DENSE) + (1,) * (values.ndim - 2))
    a, b = values[:, :-1, None], values[:, 1:, None]
    inner = (a + w * (b - a)).reshape((values.shape[0], -1) + values.shape[2:])
    return np.concatenate([inner, values[:, -1:]], axis=1)


def _arc_table(curve: np.ndarray) -> np.ndarray:
    """(M, N) arc length from the first sample of polylines (M, N, 3)."""
    from pipeline.model import kernels

    return kernels.arc_table(np.ascontiguousarray(curve, dtype=float))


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
    controls = _hermite_controls(origins, insertions, t0, t1)
    return (hermite_basis(sigma) if basis is None else basis) @ controls


def _hermite_controls(origins: np.ndarray, insertions: np.ndarray, t0: np.ndarray, t1: np.ndarray) -> np.ndarray:
    """The (M, 4, 3) controls of :func:`hermite_curve`: origin, origin
    handle, insertion, insertion handle."""
    line = insertions - origins
    chord = np.linalg.norm(line, axis=1)
    direction = line / chord[:, None]

    def handle(t):
        cos_alpha = np.clip(np.sum(t * direction, axis=1), -1.0, 1.0)
        half = 0.5 * (1.0 + cos_alpha)
        return (chord * np.minimum(1.0 / np.maximum(half, 1e-12), MAX_HANDLE))[:, None]

    return np.stack([origins, handle(t0) * t0, insertions, handle(t1) * t1], axis=1)


def hermite_tangents(
    origins: np.ndarray, insertions: np.ndarray, t0: np.ndarray, t1: np.ndarray, sigma: np.ndarray
) -> np.ndarray:
    """Unit tangents (M, K, 3) of :func:`hermite_curve` at parameters
    ``sigma`` (M, K)."""
    s = np.asarray(sigma, float)
    derivative = np.stack([6 * s * s - 6 * s, 3 * s * s - 4 * s + 1, 6 * s - 6 * s * s, 3 * s * s - 2 * s], axis=-1)
    tangents = derivative @ _hermite_controls(origins, insertions, t0, t1)
    return tangents / np.linalg.norm(tangents, axis=2, keepdims=True)


def fitted_end_tangents(centres: np.ndarray, sigma: np.ndarray) -> np.ndarray:
    """Unit end tangents (M, 2, 3) of the cubic Hermite curve from the first
    to the last of ``centres`` (M, S, 3) that passes closest to all of them
    at parameters ``sigma`` (M, S), by least squares in its two end handles.

    A smooth line through slice centres that wander sideways (a wide muscle's
    centroids): the slices' orientations are carried along it, so a pose
    turns consecutive slices by the line's bend, not by the wander. Where the
    fit is degenerate (two slices) the polyline's end directions are used.
    """
    out = np.empty((len(centres), 2, 3))
    ends = centre_tangents(centres)[:, [0, -1]]
    basis = hermite_basis(sigma)
    for k in range(len(centres)):
        known = basis[k][:, [0, 2]] @ centres[k, [0, -1]]
        handles = np.linalg.lstsq(basis[k][:, [1, 3]], centres[k] - known, rcond=None)[0]
        chord = float(np.linalg.norm(centres[k, -1] - centres[k, 0]))
        size = np.linalg.norm(handles, axis=1)
        ok = (size > 1e-6 * chord) & (np.sum(handles * ends[k], axis=1) > 0.0)
        out[k] = np.where(ok[:, None], handles / np.maximum(size, 1e-300)[:, None], ends[k])
    return out


def _hermite_offset(
    origins: np.ndarray, insertions: np.ndarray, t0: np.ndarray, t1: np.ndarray, basis: np.ndarray, offsets: np.ndarray
) -> np.ndarray:
    """:func:`hermite_curve` with its basis given (``basis`` (M, N, 4)) plus
    ``offsets`` (M, N, 3), in one compiled pass."""
    from pipeline.model import kernels

    controls = _hermite_controls(origins, insertions, t0, t1)
    return kernels.hermite_points(basis, controls, np.ascontiguousarray(offsets, dtype=float))


def _along(curve: np.ndarray, arc: np.ndarray, targets: np.ndarray) -> np.ndarray:
    """Points at arc lengths ``targets`` (M, K) along polylines ``curve``
    (M, N, C) whose arc tables are ``arc`` (M, N), linear between samples
    (any trailing components, such as a curve parameter, interpolate alike)."""
    from pipeline.model import kernels

    return kernels.along(
        np.ascontiguousarray(curve, dtype=float),
        np.ascontiguousarray(arc, dtype=float),
        np.ascontiguousarray(targets, dtype=float),
    )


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
