"""Bulging: the radial factor of each slice that keeps a posed muscle's
volume.

Each slice first scales by its change of depth (:func:`bulge_scales`); in
default mode one more factor per muscle, the root of a cubic, makes the
closed surface keep its rest volume exactly. The cubic comes from each
slab's volume written as a polynomial in its two slices' factors
(:func:`slab_polynomials`), so the solve never touches the grid.
"""

from __future__ import annotations

import numpy as np

from pipeline.model.rotations import _cross, _transposed_times
from pipeline.model.stack import WireframeStack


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


#: Which entries of a 3x3 matrix each of its along/across blocks sums: (00,
#: 0r, r0, rr), as (9, 4) columns.
_BLOCK_MASKS = np.zeros((4, 3, 3))
_BLOCK_MASKS[0, 0, 0] = _BLOCK_MASKS[1, 0, 1:] = _BLOCK_MASKS[2, 1:, 0] = _BLOCK_MASKS[3, 1:, 1:] = 1.0
_BLOCKS = _BLOCK_MASKS.reshape(4, 9).T.copy()


def _blocks(w: np.ndarray) -> np.ndarray:
    """A 3x3 matrix's sums over its along/across blocks, (..., 4): 00, 0r, r0, rr."""
    return w.reshape(w.shape[:-2] + (9,)) @ _BLOCKS


def slab_polynomials(frames: np.ndarray, centres: np.ndarray, stack: "WireframeStack") -> np.ndarray:
    """Six times each slab's volume as a polynomial in its two slices' radial
    factors, (M, S - 1, 8) coefficients of ``1, f0, f1, f0^2, f0 f1, f1^2,
    f0^2 f1, f0 f1^2``.

    A slice posed as ``c + F diag(1, f, f) p`` (frame ``F`` (M, S, 3, 3),
    rest coordinates ``p``) has edge products ``diag(f^2, f, f) (p_l x
    p_(l+1))`` in its frame, and the quads and fans of a slab (as
    :func:`~pipeline.model.slabs.slab_volumes` takes them, end caps included) reduce to the rest
    sums of :func:`~pipeline.model.slabs.ring_moments` contracted with the relative frame ``Q =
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
