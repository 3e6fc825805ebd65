"""Unit vertex normals of posed wireframe grids by the thesis' 3x3 rule,
and the padded grids they are read from.

The grids are component-first, (M, 3, S, L), padded by one slice at each end
and one vertex each side, so that one set of slicing expressions reads every
vertex's neighbourhood for all muscles at once.
"""

from __future__ import annotations

import numpy as np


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


def _normals_soa(ext: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """Unit normals (M, 3, S, L) by the 3x3 rule from an :func:`_extend`-ed
    grid, written into ``out`` when given.

    With corners b- b+ (previous slice, previous and next vertex) and a- a+
    (next slice), the averaged latitudinal difference is ``(d1 + d2) / 2``
    and the longitudinal one ``(d1 - d2) / 2`` with the diagonals ``d1 = a+
    - b-`` and ``d2 = b+ - a-``; their cross product is ``d2 x d1``, taken
    vertex by vertex in one compiled pass
    (:func:`pipeline.model.kernels.normals`).
    """
    from pipeline.model import kernels

    normal = np.empty((ext.shape[0], 3, ext.shape[2] - 2, ext.shape[3] - 2)) if out is None else out
    kernels.normals(np.ascontiguousarray(ext, dtype=float), normal)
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
