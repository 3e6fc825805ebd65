"""A muscle's mask stack from its outlines: the volume reconstruction starts from."""

from __future__ import annotations

import numpy as np

from pipeline.io.outlines import Region, load_outlines
from pipeline.outline.raster import rasterize, rasterize_regions, rasterize_tendon


# -- stacks -----------------------------------------------------------------
def outline_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the muscle's filled outline on every slice of ``study``."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize(s, study.shape)
    return stack


def tendon_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the tendon part of the muscle's outline on every slice."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize_tendon(s, study.shape)
    return stack


def outline_mask_box(study, muscle: str) -> tuple[np.ndarray, tuple[int, int, int]]:
    """The muscle's filled outlines on the smallest box of the study's grid
    that holds them, and the box's ``(k, row, col)`` origin in the study.

    The same voxels as :func:`outline_mask_stack` without the whole stack:
    an 801-slice muscle on a 1000-slice 2048 x 1216 study needs its box only.
    An outline-free muscle gives an empty ``(0, 0, 0)`` box at the origin.
    """
    outlines = load_outlines(study, muscle)
    h, w = study.shape
    slices = {k: s for k, s in outlines.slices.items() if 0 <= k < study.n_slices and s.regions}
    if not slices:
        return np.zeros((0, 0, 0), bool), (0, 0, 0)
    rings = np.concatenate([ring for s in slices.values() for r in s.regions for ring in r.rings])
    c0, r0 = (max(int(np.floor(v)), 0) for v in rings.min(axis=0))
    c1, r1 = np.minimum(np.ceil(rings.max(axis=0)).astype(int) + 1, (w, h))
    c0, r0 = min(c0, int(c1)), min(r0, int(r1))
    k0, k1 = min(slices), max(slices) + 1
    box = np.zeros((k1 - k0, int(r1) - r0, int(c1) - c0), bool)
    shift = np.array([c0, r0], float)
    for k, s in slices.items():
        moved = [Region(r.outer - shift, [hole - shift for hole in r.holes]) for r in s.regions]
        box[k - k0] = rasterize_regions(moved, box.shape[1:])
    return box, (k0, r0, c0)
