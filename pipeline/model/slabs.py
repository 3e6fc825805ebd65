"""A muscle's closed surface cut into slabs between consecutive slices: each
slab's volume, the rest sums over the slices' rings that a posed slab's
volume is made of, and whether consecutive slices cross.

The slabs tile the closed surface, so their volumes sum to the solid's and
tell where along the muscle volume goes; the model keeps that total.
"""

from __future__ import annotations

import numpy as np

from pipeline.model.normals import _extend
from pipeline.model.rotations import _cross


def slab_volumes(
    rel: np.ndarray,
    centres_rel: np.ndarray,
    normals: np.ndarray,
    cap_heights: np.ndarray,
) -> np.ndarray:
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
    """
    return padded_slab_volumes(_extend(np.asarray(rel, float)), centres_rel, normals, cap_heights)


def padded_slab_volumes(
    ext: np.ndarray,
    centres_rel: np.ndarray,
    normals: np.ndarray,
    cap_heights: np.ndarray,
) -> np.ndarray:
    """:func:`slab_volumes` of grids already padded as
    :func:`~pipeline.model.normals._extend` pads them, (M, 3, S + 2, L + 2):
    the ring sums are taken in compiled passes over the grid
    (:mod:`pipeline.model.kernels`)."""
    from pipeline.model import kernels

    ext = np.ascontiguousarray(ext, dtype=float)
    fan = kernels.fan_vectors(ext)
    side = kernels.slab_sides(ext)
    caps = np.einsum("msc,mcs->ms", centres_rel, fan)
    volumes = (side + caps[:, 1:] - caps[:, :-1]) / 6.0
    volumes[:, 0] += cap_heights[:, 0] * np.einsum("mc,mc->m", normals[:, 0], fan[:, :, 0]) / 6.0
    volumes[:, -1] += cap_heights[:, 1] * np.einsum("mc,mc->m", normals[:, -1], fan[:, :, -1]) / 6.0
    return volumes


def ring_moments(local: np.ndarray) -> dict[str, np.ndarray]:
    """The rest sums over each ring (and each pair of consecutive rings) that
    a slab's volume is made of when every slice is posed as ``c + F diag(1,
    f, f) p`` (see :func:`~pipeline.model.bulge.slab_polynomials`).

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
