"""The line the slicer's plane follows: the line of action, or the mesh's principal axis."""

from __future__ import annotations

import numpy as np
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.slicing.axis import principal_axis


class LineGuide:
    """A polyline the plane is snapped to and stepped along: the line of
    action, extended straight beyond its ends.

    Parameters
    ----------
    points : (M, 3) array_like
        At least 2 distinct points, origin first.
    """

    def __init__(self, points):
        p = np.asarray(points, float).reshape(-1, 3)
        steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
        p = np.vstack([p[:1], p[1:][steps > 1e-9]])
        if len(p) < 2:
            raise MuscleBenchError("line of action: expected at least 2 distinct points")
        self.points = p
        self.arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(p, axis=0), axis=1))]
        self.length = float(self.arc[-1])

    def locate(self, point) -> float:
        """Arc length of the point of the (extended) line nearest ``point``."""
        x = np.asarray(point, float)
        a, b = self.points[:-1], self.points[1:]
        d = b - a
        t = np.einsum("ij,ij->i", x - a, d) / np.einsum("ij,ij->i", d, d)
        t[1:] = np.maximum(t[1:], 0.0)
        t[:-1] = np.minimum(t[:-1], 1.0)
        foot = a + t[:, None] * d
        i = int(np.argmin(np.linalg.norm(foot - x, axis=1)))
        return float(self.arc[i] + t[i] * (self.arc[i + 1] - self.arc[i]))

    def at(self, s: float) -> tuple[np.ndarray, np.ndarray]:
        """Point and unit tangent at arc length ``s`` (straight beyond the ends)."""
        i = int(np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.points) - 2))
        d = self.points[i + 1] - self.points[i]
        seg = self.arc[i + 1] - self.arc[i]
        return self.points[i] + (s - self.arc[i]) / seg * d, d / seg


def main_axis(mesh: pv.PolyData) -> tuple[np.ndarray, np.ndarray, float]:
    """Centre, principal direction (pointing inferior: origin is superior) and
    extent along it of a triangle mesh (:func:`pipeline.slicing.axis.principal_axis`)."""
    axis = principal_axis(mesh.points, mesh.regular_faces, toward=(0.0, 0.0, -1.0))
    return axis.centre, axis.direction, axis.extent
