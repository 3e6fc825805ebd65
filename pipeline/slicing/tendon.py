"""How much of each cross-section of a muscle is tendon, from a study's mask volumes."""

from __future__ import annotations

import math

import numpy as np
from skimage.measure import points_in_poly

from pipeline.errors import MuscleBenchError
from pipeline.slicing.planes import plane_frame


def tendon_fractions(planes, tendon_mask, muscle_mask, affine, *, step_mm: float | None = None) -> np.ndarray:
    """Fraction of each cross-section that is tendon (thesis 6.2.1).

    Each plane's polygon is sampled on a square grid in its own plane; each
    sample is looked up in the label volumes at its nearest voxel through the
    inverse of ``affine``. The fraction is the tendon samples over the samples
    that are muscle or tendon (over all samples where neither label is found).

    Parameters
    ----------
    planes : sequence of Plane or MeshSlice
        Cross-sections with ``points`` (an ordered loop) and ``matrix`` or ``normal``.
    tendon_mask, muscle_mask : (K, H, W) array_like of bool
        The tendon part and the whole muscle on the image grid.
    affine : (4, 4) array_like
        Maps ``[col, row, k, 1]`` to world mm (column-vector convention, as
        :attr:`pipeline.io.study.Study.affine`).
    step_mm : float, optional, keyword-only
        Grid spacing; default half the smallest voxel size.

    Returns
    -------
    (P,) ndarray
        In [0, 1]; all 0 when the volume has no tendon.
    """
    tendon = np.asarray(tendon_mask, bool)
    muscle = np.asarray(muscle_mask, bool)
    if tendon.ndim != 3 or tendon.shape != muscle.shape:
        raise MuscleBenchError(
            f"tendon fractions: expected two (K, H, W) masks of one shape, got {tendon.shape} and {muscle.shape}"
        )
    A = np.asarray(affine, float)
    if A.shape != (4, 4) or not np.all(np.isfinite(A)) or abs(np.linalg.det(A[:3, :3])) < 1e-12:
        raise MuscleBenchError(f"tendon fractions: expected an invertible 4x4 affine, got {A.tolist()}")
    inverse = np.linalg.inv(A)
    if step_mm is None:
        step_mm = 0.5 * float(np.linalg.norm(A[:3, :3], axis=0).min())
    if not (math.isfinite(step_mm) and step_mm > 0):
        raise MuscleBenchError(f"tendon fractions: expected step_mm > 0, got {step_mm}")
    out = np.zeros(len(planes))
    if not tendon.any():
        return out
    labelled = tendon | muscle
    for i, plane in enumerate(planes):
        pts = np.asarray(plane.points, float)
        normal = plane.normal if hasattr(plane, "normal") else np.asarray(plane.matrix, float)[2, :3]
        frame = plane_frame(normal)[:2, :3]
        centre = pts.mean(axis=0)
        poly = (pts - centre) @ frame.T
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        ga = np.arange(lo[0] + step_mm / 2, hi[0], step_mm)
        gb = np.arange(lo[1] + step_mm / 2, hi[1], step_mm)
        grid = np.stack(np.meshgrid(ga, gb, indexing="ij"), axis=-1).reshape(-1, 2)
        if len(grid) == 0:
            continue
        grid = grid[points_in_poly(grid, poly)]
        world = centre + grid @ frame
        voxel = np.rint(world @ inverse[:3, :3].T + inverse[:3, 3]).astype(np.int64)
        col, row, k = voxel.T
        K, H, W = tendon.shape
        valid = (col >= 0) & (col < W) & (row >= 0) & (row < H) & (k >= 0) & (k < K)
        hits_tendon = np.zeros(len(grid), bool)
        hits_any = np.zeros(len(grid), bool)
        hits_tendon[valid] = tendon[k[valid], row[valid], col[valid]]
        hits_any[valid] = labelled[k[valid], row[valid], col[valid]]
        denominator = hits_any.sum() if hits_any.any() else len(grid)
        out[i] = hits_tendon.sum() / denominator if denominator else 0.0
    return out
