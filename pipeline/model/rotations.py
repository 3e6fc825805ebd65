"""Small vectorised vector and rotation helpers of the muscle model: cross
products, the smallest rotation between two directions, rotation vectors,
and the end rotations callers give, checked and shared out over the slices.

Written for stacks of many small vectors at once, where numpy's general
routines cost more than the arithmetic.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.errors import MuscleBenchError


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


def _angles_between(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Angles (radians) between unit vectors, by the robust atan2 form."""
    return np.arctan2(np.linalg.norm(_cross(a, b), axis=-1), np.sum(a * b, axis=-1))


def _as_array(rotation, what: str) -> np.ndarray | None:
    if rotation is None:
        return None
    if isinstance(rotation, Rotation):
        return rotation.as_matrix()
    m = np.asarray(rotation, float)
    if m.shape != (3, 3):
        raise MuscleBenchError(f"pose: expected {what} a finite 3x3 rotation matrix, got shape {m.shape}")
    return m


def _end_rotations(values, m: int, what: str) -> list[np.ndarray | None]:
    """``m`` end rotations as 3x3 matrices (or None), checked all at once:
    finite, orthonormal, det +1."""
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
    matrices = [_as_array(v, what) for v in values]
    given = [r for r in matrices if r is not None]
    if given:
        stacked = np.stack(given)
        finite = np.isfinite(stacked).all(axis=(1, 2))
        if not finite.all():
            bad = stacked[int(np.argmin(finite))]
            raise MuscleBenchError(f"pose: expected {what} a finite 3x3 rotation matrix, got {bad.tolist()}")
        error = np.abs(stacked @ np.swapaxes(stacked, 1, 2) - np.eye(3)).max(axis=(1, 2))
        wrong = (error > 1e-6) | (np.linalg.det(stacked) < 0)
        if wrong.any():
            bad = stacked[int(np.argmax(wrong))]
            raise MuscleBenchError(f"pose: expected {what} a rotation (orthonormal, det +1), got {bad.tolist()}")
    return matrices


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
