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
    keeps the volume is solved exactly without touching the grid (one
    compiled pass over the slabs, :func:`pipeline.model.kernels.slab_polynomials`).
    """
    from pipeline.model import kernels

    return kernels.slab_polynomials(
        np.ascontiguousarray(frames, dtype=float),
        np.ascontiguousarray(centres, dtype=float),
        stack.ring_g,
        stack.ring_m1,
        stack.ring_m2,
        stack.ring_n,
        stack.ring_area,
        stack.cap_heights,
    )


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
    rounding, muscle by muscle (:func:`pipeline.model.kernels.cubic_roots`),
    so each muscle's factor is the same whichever muscles share the stack.

    Returns
    -------
    x : (M,) ndarray
    error : (M,) ndarray
        Relative volume error left (above rounding only when the cubic has
        no root near the bulge).
    """
    from pipeline.model import kernels

    values = kernels.cubic_values(
        coefficients, np.ascontiguousarray(scales, dtype=float), np.ascontiguousarray(shape, dtype=float), _NODES
    )
    cubic = _FIT @ (values - 6.0 * target)
    x = kernels.cubic_roots(np.ascontiguousarray(cubic), 50)
    value = cubic[0] + x * (cubic[1] + x * (cubic[2] + x * cubic[3]))
    return x, np.abs(value / (6.0 * target))


def slab_values(coefficients: np.ndarray, factors: np.ndarray) -> np.ndarray:
    """Slab volumes (M, S - 1) of :func:`slab_polynomials` at radial factors
    (M, S)."""
    from pipeline.model import kernels

    return kernels.slab_values(
        np.ascontiguousarray(coefficients, dtype=float), np.ascontiguousarray(factors, dtype=float)
    )
