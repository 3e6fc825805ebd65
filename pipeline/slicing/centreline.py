"""The smoothed centreline automatic slicing places its planes along, extended beyond the tips."""

from __future__ import annotations

import numpy as np
from scipy.interpolate import BSpline

from pipeline.errors import MuscleBenchError

DENSE = 512
#: The centreline is refitted to the centroids of at least this many planes per
#: refinement (the N planes themselves when there are more).
SAMPLES = 24
#: Cross-sections between a tip and its default end plane that measure the volume beyond it.
END_STEPS = 16


class Centreline:
    """A smooth curve sampled densely (``core``) and extended straight beyond
    both ends along its end tangents, far enough to reach the mesh's tips."""

    def __init__(self, core: np.ndarray, tangent: np.ndarray, extension: float):
        tangent = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
        reach = extension * float(np.linalg.norm(np.diff(core, axis=0), axis=1).sum())
        steps = np.linspace(1.0, 0.0, DENSE // 4, endpoint=False)[:, None] * reach
        before = core[0] - steps * tangent[0]
        after = core[-1] + steps[::-1] * tangent[-1]
        self.points = np.vstack([before, core, after])
        self.tangents = np.vstack(
            [np.repeat(tangent[:1], len(before), 0), tangent, np.repeat(tangent[-1:], len(after), 0)]
        )
        self.arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))]
        self.core = (len(before), len(before) + len(core) - 1)

    @classmethod
    def polynomial(cls, through: np.ndarray, degree: int, extension: float) -> "Centreline":
        """Least-squares polynomial of ``degree`` in normalised chord length."""
        chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(through, axis=0), axis=1))]
        u = 2.0 * chord / chord[-1] - 1.0
        coef = np.linalg.lstsq(np.polynomial.legendre.legvander(u, min(degree, len(through) - 1)), through, rcond=None)[
            0
        ]
        ud = np.linspace(-1.0, 1.0, DENSE)
        core = np.polynomial.legendre.legval(ud, coef).T
        return cls(core, np.polynomial.legendre.legval(ud, np.polynomial.legendre.legder(coef)).T, extension)

    @classmethod
    def smoothing(
        cls,
        through: np.ndarray,
        param: np.ndarray,
        areas: np.ndarray,
        smoothing: float,
        extension: float,
        axis: np.ndarray | None = None,
        axis_weight: float = 0.0,
        mean_along_axis: bool = False,
    ) -> "Centreline":
        """Penalised cubic B-spline of the cross-section centroids ``through``
        against arc length ``param``.

        It minimises ``sum_i w_i |p_i - f(s_i)|^2 + smoothing * mean((R^2 f'')^2)
        + axis_weight * sum_i w_i r_i^2 |f'(s_i) - (f'(s_i).a) a|^2`` with area
        weights ``w`` scaled to sum 1, ``r = sqrt(area / pi)`` the local
        section radius, ``f''`` the curvature in arc length (P-spline second
        differences) and ``a`` the given ``axis``; with ``mean_along_axis``,
        subject to the weighted mean tangent ``sum_i w_i f'(s_i)`` being
        parallel to ``a``. All terms are in mm^2, so the weights have no unit.

        Bending is penalised by how far it moves the planes' rims (planes
        perpendicular to a curve meet at its centre of curvature), ``R^2 f''``
        with ``R`` the local radius but never less than the muscle's
        area-weighted mean one: a thin tube may follow a tight bend while a
        wide muscle's centreline ignores the sideways steps of its centroids,
        and the thin sections near a muscle's tips, whose areas change most
        with a tilt and whose centroids slide sideways with every clip, cannot
        bend its ends more sharply than its belly could bend.
        The axis term does the same for a tilt away from the axis.
        """
        s = np.asarray(param, float) - param[0]
        length = float(s[-1])
        segments = max(4, len(s) // 2)
        h = length / segments
        knots = np.r_[[0.0] * 3, np.linspace(0.0, length, segments + 1), [length] * 3]
        where = np.clip(s, 0.0, length)
        basis = BSpline.design_matrix(where, knots, 3).toarray()
        n_coef = basis.shape[1]
        greville = (knots[1:-3] + knots[2:-2] + knots[3:-1]) / 3.0
        radius2 = np.maximum(np.interp(greville[1:-1], s, areas), np.average(areas, weights=areas)) / np.pi
        second = (np.eye(n_coef)[:-2] - 2 * np.eye(n_coef, k=1)[:-2] + np.eye(n_coef, k=2)[:-2]) * (radius2 / h**2)[
            :, None
        ]
        w = areas / areas.sum()
        lhs = np.kron(basis.T @ (w[:, None] * basis) + (smoothing / len(second)) * second.T @ second, np.eye(3))
        rhs = (basis.T @ (w[:, None] * through)).reshape(-1)
        if axis is None:
            coef = np.linalg.solve(lhs, rhs).reshape(n_coef, 3)
        else:
            slope = BSpline(knots, np.eye(n_coef), 3).derivative()(where)
            across = np.eye(3) - np.outer(axis, axis)
            lhs += axis_weight * np.kron(slope.T @ ((w * areas / np.pi)[:, None] * slope), across)
            # two directions across the axis along which the weighted mean tangent has no component
            normal_pair = np.linalg.svd(across)[0][:, :2]
            constraint = (
                np.stack([np.kron(w @ slope, normal_pair[:, k]) for k in range(2)])
                if mean_along_axis
                else np.zeros((0, len(rhs)))
            )
            kkt = np.block([[lhs, constraint.T], [constraint, np.zeros((len(constraint), len(constraint)))]])
            coef = np.linalg.solve(kkt, np.r_[rhs, np.zeros(len(constraint))])[: len(rhs)].reshape(n_coef, 3)
        spline = BSpline(knots, coef, 3)
        sd = np.linspace(0.0, length, DENSE)
        return cls(spline(sd), spline.derivative()(sd), extension)

    def at(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Points and unit tangents at arc lengths ``s``."""
        p = np.column_stack([np.interp(s, self.arc, self.points[:, k]) for k in range(3)])
        t = np.column_stack([np.interp(s, self.arc, self.tangents[:, k]) for k in range(3)])
        return p, t / np.linalg.norm(t, axis=1, keepdims=True)

    def tips(self, vertices: np.ndarray) -> tuple[float, float]:
        """Arc lengths of the mesh's two ends: how far its vertices reach
        beyond each end of the fitted curve along the end's tangent."""
        i0, i1 = self.core
        s0 = self.arc[i0] + float(((vertices - self.points[i0]) @ self.tangents[i0]).min())
        s1 = self.arc[i1] + float(((vertices - self.points[i1]) @ self.tangents[i1]).max())
        return s0, s1

    def covers(self, s0: float, s1: float) -> bool:
        """Whether the tips at ``s0`` and ``s1`` lie inside the extended curve."""
        return s0 > 0.0 and s1 < self.arc[-1]


def fit_centreline(fit, vertices: np.ndarray) -> tuple[Centreline, float, float]:
    """The centreline ``fit(extension)`` with straight extensions long enough
    to reach both tips of the mesh, and the tips' arc lengths."""
    for reach in (0.3, 0.6, 1.2, 2.4, 4.8):
        curve = fit(reach)
        s0, s1 = curve.tips(vertices)
        if curve.covers(s0, s1):
            return curve, s0, s1
    raise MuscleBenchError(
        "auto-slice: the mesh reaches far beyond the ends of its centreline; is it one elongated muscle?"
    )
