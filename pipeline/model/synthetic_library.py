"""A synthetic ``.points`` library: parametric spindle muscles for tests,
benchmarks and demonstrations on a machine with no measured data.

Each muscle is an elliptic, tapered spindle along a straight or slightly
bowed axis, sliced by planes perpendicular to the axis as the thesis' slicer
did, with unevenly spaced points, a repeated closing point and loops
that start at different places, like the thesis' own teres minor file. The
muscles are clearly named as synthetic (``synthetic spindle 01``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.geometry import loop_moments
from pipeline.io.points import Plane, PointsMuscle, write_library

#: Tendon layout by muscle index modulo 4: none, at the origin, at the
#: insertion, at both ends. Values are for the first / last two planes.
_TENDON_PATTERNS = ("none", "origin", "insertion", "both")


def _frame(direction: np.ndarray, twist: float) -> tuple[np.ndarray, np.ndarray]:
    helper = np.eye(3)[int(np.argmin(np.abs(direction)))]
    u = np.cross(direction, helper)
    u /= np.linalg.norm(u)
    v = np.cross(direction, u)
    c, s = np.cos(twist), np.sin(twist)
    return c * u + s * v, -s * u + c * v


def make_synthetic_muscle(
    name: str,
    rng: np.random.Generator,
    *,
    planes: int = 9,
    points_per_plane: int = 40,
    tendon: str = "none",
) -> PointsMuscle:
    """One parametric spindle muscle (see the module docstring).

    Parameters
    ----------
    name : str
        The muscle's name.
    rng : numpy.random.Generator
        Source of its size, orientation, curvature and point spacing.
    planes : int
        Measured planes, >= 2.
    points_per_plane : int
        Points per plane before the closing point, >= 3.
    tendon : {"none", "origin", "insertion", "both"}
        Which ends are tendon: the end plane 1.0 and its neighbour 0.5.
    """
    if planes < 2:
        raise MuscleBenchError(f"synthetic library: expected at least 2 planes, got {planes}")
    if points_per_plane < 3:
        raise MuscleBenchError(f"synthetic library: expected at least 3 points per plane, got {points_per_plane}")
    if tendon not in _TENDON_PATTERNS:
        raise MuscleBenchError(f"synthetic library: expected tendon one of {_TENDON_PATTERNS}, got {tendon!r}")
    length = rng.uniform(60.0, 260.0)
    semi_major = rng.uniform(8.0, 30.0)
    aspect = rng.uniform(0.4, 0.95)
    end_fraction = rng.uniform(0.15, 0.35)
    bow = rng.uniform(0.0, 0.08) * length * rng.choice([0.0, 1.0])
    tilt = rng.normal(size=3) * np.array([0.4, 0.4, 0.0])
    axis = np.array([0.0, 0.0, -1.0]) + tilt
    axis /= np.linalg.norm(axis)
    bow_dir, _ = _frame(axis, rng.uniform(0, 2 * np.pi))
    start = rng.uniform(-100.0, 100.0, size=3) + np.array([0.0, 0.0, -200.0])
    twist_total = rng.uniform(-0.6, 0.6)
    size = rng.uniform(1.1, 3.5)

    u = np.linspace(0.0, 1.0, planes)
    centres = start + np.outer(u * length, axis) + np.outer(bow * np.sin(np.pi * u), bow_dir)
    tangents = np.outer(np.full(planes, length), axis) + np.outer(bow * np.pi * np.cos(np.pi * u), bow_dir)
    tangents /= np.linalg.norm(tangents, axis=1, keepdims=True)
    profile = end_fraction + (1.0 - end_fraction) * np.sin(np.pi * u) ** 1.5

    tendon_values = np.zeros(planes)
    if tendon in ("origin", "both"):
        tendon_values[:2] = (1.0, 0.5)
    if tendon in ("insertion", "both"):
        tendon_values[-2:] = (0.5, 1.0)

    result = []
    for j in range(planes):
        e1, e2 = _frame(tangents[j], twist_total * u[j])
        gaps = rng.uniform(0.3, 1.7, size=points_per_plane)
        theta = np.cumsum(gaps) / gaps.sum() * 2 * np.pi
        theta = np.roll(theta, int(rng.integers(points_per_plane))) + rng.uniform(0, 2 * np.pi)
        a, b = semi_major * profile[j], semi_major * aspect * profile[j]
        wobble = 1.0 + 0.04 * np.sin(3 * theta + j)
        ring = centres[j] + (a * np.cos(theta) * wobble)[:, None] * e1 + (b * np.sin(theta) * wobble)[:, None] * e2
        points = np.vstack([ring, ring[:1]])
        matrix = np.eye(4)
        matrix[0, :3], matrix[1, :3], matrix[2, :3] = size * e1, size * e2, size * tangents[j]
        result.append(
            Plane(
                points=points,
                offset=points.mean(axis=0),
                matrix=matrix,
                centroid=loop_moments(ring, tangents[j])[1],
                tendon=float(tendon_values[j]),
            )
        )
    return PointsMuscle(name=name, planes=result)


def make_synthetic_library(
    n: int = 31, *, seed: int = 0, planes: int = 9, points_per_plane: int = 40
) -> list[PointsMuscle]:
    """``n`` synthetic spindle muscles, reproducible from ``seed``.

    Muscle ``k`` (from 0) has its tendon pattern ``("none", "origin",
    "insertion", "both")[k % 4]`` and is named ``synthetic spindle NN``.

    Examples
    --------
    >>> [m.name for m in make_synthetic_library(2)]
    ['synthetic spindle 01', 'synthetic spindle 02']
    """
    if n < 1:
        raise MuscleBenchError(f"synthetic library: expected at least 1 muscle, got {n}")
    rng = np.random.default_rng(seed)
    return [
        make_synthetic_muscle(
            f"synthetic spindle {k + 1:02d}",
            rng,
            planes=planes,
            points_per_plane=points_per_plane,
            tendon=_TENDON_PATTERNS[k % 4],
        )
        for k in range(n)
    ]


def write_synthetic_library(
    folder: str | Path, n: int = 31, *, seed: int = 0, planes: int = 9, points_per_plane: int = 40
) -> list[Path]:
    """Write :func:`make_synthetic_library` as ``folder/<name>.points`` files."""
    return write_library(folder, make_synthetic_library(n, seed=seed, planes=planes, points_per_plane=points_per_plane))


def make_oblique_muscle(
    name: str = "synthetic oblique teres",
    *,
    planes: int = 9,
    length: float = 70.0,
    radii: tuple[float, float] = (9.0, 6.0),
    tilts_deg: tuple[float, float] = (5.0, 60.0),
    points_per_plane: int = 60,
) -> PointsMuscle:
    """A tapered elliptic spindle along z cut by planes tilted more and more
    off its axis, like the thesis' teres minor file (planes 5 to 73 degrees
    off the line of action); the default tilts stop at 60 degrees, where
    consecutive planes no longer cross inside the muscle.

    Plane ``k`` passes through the axis at ``z = -k * length / (planes - 1)``
    and is tilted by ``tilts_deg[0]`` to ``tilts_deg[1]`` about x. Its points
    are where the plane meets the spindle, whose semi-axes are ``radii``
    times ``0.35 + 0.65 sin(pi u)^0.8`` at fraction ``u`` of the length
    (found by fixed-point iteration on each ray from the axis point).
    """
    if planes < 2 or points_per_plane < 3:
        raise MuscleBenchError(
            f"synthetic library: expected at least 2 planes and 3 points per plane, got {planes} and {points_per_plane}"
        )
    result = []
    tilts = np.radians(np.linspace(tilts_deg[0], tilts_deg[1], planes))
    theta = 2 * np.pi * np.arange(points_per_plane) / points_per_plane
    for k, tilt in enumerate(tilts):
        centre = np.array([0.0, 0.0, -k * length / (planes - 1)])
        normal = np.array([0.0, np.sin(tilt), -np.cos(tilt)])
        e1 = np.array([1.0, 0.0, 0.0])
        e2 = np.cross(normal, e1)
        direction = np.cos(theta)[:, None] * e1 + np.sin(theta)[:, None] * e2
        rho = np.full(points_per_plane, radii[1])
        for _ in range(200):
            p = centre + rho[:, None] * direction
            u = np.clip(-p[:, 2] / length, 0.0, 1.0)
            scale = 0.35 + 0.65 * np.sin(np.pi * u) ** 0.8
            level = np.hypot(p[:, 0] / (radii[0] * scale), p[:, 1] / (radii[1] * scale))
            rho = rho / level**0.5
        ring = centre + rho[:, None] * direction
        points = np.vstack([ring, ring[:1]])
        matrix = np.eye(4)
        matrix[0, :3], matrix[1, :3], matrix[2, :3] = e1, e2, normal
        result.append(
            Plane(
                points=points,
                offset=points.mean(axis=0),
                matrix=matrix,
                centroid=loop_moments(ring, normal)[1],
                tendon=0.0,
            )
        )
    return PointsMuscle(name=name, planes=result)
