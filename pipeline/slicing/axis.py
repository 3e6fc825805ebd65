"""The principal axis of a triangle mesh: the direction it is longest in.

Weighted by triangle area, so the axis belongs to the surface and not to
how densely it is meshed: a patch of small triangles pulls it no more than
one large triangle of the same area.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from pipeline.errors import MuscleBenchError


@dataclass(frozen=True)
class PrincipalAxis:
    """A mesh's principal axis.

    Attributes
    ----------
    centre : (3,) ndarray
        The area-weighted mean of the triangles' centroids.
    direction : (3,) ndarray
        Unit vector of the largest eigenvalue of the area-weighted
        covariance of the triangles' centroids.
    extent : float
        The span of the mesh's vertices along ``direction``.
    """

    centre: np.ndarray
    direction: np.ndarray
    extent: float


def principal_axis(points, faces, *, toward=None) -> PrincipalAxis:
    """The area-weighted principal axis of the triangles ``faces`` of ``points``.

    Parameters
    ----------
    points : (N, 3) array_like
        Vertex coordinates.
    faces : (F, 3) array_like of int
        Triangles as indices into ``points``.
    toward : (3,) array_like, optional, keyword-only
        Turn the direction to have no negative component along this vector
        (an eigenvector's sign is arbitrary otherwise).

    Raises
    ------
    MuscleBenchError
        Non-finite points, no triangles, or triangles with no area.
    """
    p = np.asarray(points, float).reshape(-1, 3)
    f = np.asarray(faces, np.int64).reshape(-1, 3)
    if not np.all(np.isfinite(p)):
        raise MuscleBenchError("principal axis: expected finite mesh points, got NaN or infinity")
    if len(f) == 0:
        raise MuscleBenchError("principal axis: expected a mesh with triangles, got none")
    a, b, c = (p[f[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    if not area.sum() > 0:
        raise MuscleBenchError(f"principal axis: expected triangles with area, got {len(f)} of zero area")
    centroids = (a + b + c) / 3.0
    centre = np.average(centroids, axis=0, weights=area)
    cov = np.cov((centroids - centre).T, aweights=area)
    direction = np.linalg.eigh(cov)[1][:, -1]
    if toward is not None and direction @ np.asarray(toward, float) < 0:
        direction = -direction
    proj = (p - centre) @ direction
    return PrincipalAxis(centre, direction, float(proj.max() - proj.min()))
