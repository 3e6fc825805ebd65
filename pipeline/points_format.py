"""The thesis' ``.points`` format: one muscle as planes perpendicular to its
line of action (SPEC section 5).

This module holds the data model; the reader and writer follow it.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass
class Plane:
    """One measured cross-section of a muscle.

    Attributes
    ----------
    points : (N, 3) ndarray
        Where the slicing plane crosses the mesh, in mm, N >= 3. A closing
        point equal to the first is kept as read.
    offset : (3,) ndarray
        The mean of the points (as written; readers must not rely on it).
    matrix : (4, 4) ndarray
        The slicing plane's transform, row-vector convention of SGI GL: rows
        0 and 1 span the plane, row 2 is its normal, all scaled by the plane
        widget's size; last row and column are 0 0 0 1.
    centroid : (3,) ndarray
        Area-weighted centroid of the slice's tessellation: a point on the
        line of action. The model uses this, not the offset.
    tendon : float
        Fraction of the cross-section that is tendon, 0 (muscle) to 1.
    """

    points: np.ndarray
    offset: np.ndarray
    matrix: np.ndarray
    centroid: np.ndarray
    tendon: float = 0.0

    @property
    def normal(self) -> np.ndarray:
        """The unit normal of the plane (row 2 of ``matrix``)."""
        n = np.asarray(self.matrix, float)[2, :3]
        return n / np.linalg.norm(n)


@dataclass
class PointsMuscle:
    """A muscle as read from or written to a ``.points`` file.

    Planes run from origin (index 0) to insertion (last).
    """

    name: str
    planes: list[Plane] = field(default_factory=list)

    @property
    def centroids(self) -> np.ndarray:
        """(P, 3) centroids of the planes, origin to insertion."""
        return np.array([p.centroid for p in self.planes], float).reshape(-1, 3)

    @property
    def length_mm(self) -> float:
        """Length of the line of action: the polyline through the centroids."""
        c = self.centroids
        return float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum()) if len(c) > 1 else 0.0
