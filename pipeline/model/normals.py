"""Unit vertex normals of posed wireframe grids by the thesis' 3x3 rule,
and the padded grids they are read from.

The grids are component-first, (M, 3, S, L), padded by one slice at each end
and one vertex each side, so that one set of slicing expressions reads every
vertex's neighbourhood for all muscles at once.
"""

from __future__ import annotations

import threading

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
