"""Wrap objects of a skeleton model and how deep a surface cuts into them.

A :class:`WrapObject` is what OpenSim describes (type, the body it is fixed
to, its transform in that body, its dimensions), in mm. :func:`wrap_depth`
measures, for points in ground, how far inside the object's solid each one
lies, with the outward surface normal at the nearest surface point: the
measure the posed muscles are checked against (SPEC: a muscle may not cut
into a bone by more than :data:`MAX_WRAP_DEPTH_MM`).

The solids are OpenSim's: a cylinder along its local z (radius, length
centred on the origin), a sphere, an ellipsoid with radii along its local
axes, and a torus about its local z (a tube of ``inner_radius`` about a
circle of ``outer_radius``, as OpenSim draws it).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import MuscleBenchError

#: Deeper than this (mm) a posed surface is said to cut into a wrap object.
MAX_WRAP_DEPTH_MM = 1.0

KINDS = ("cylinder", "sphere", "ellipsoid", "torus")


@dataclass(frozen=True, eq=False)
class WrapObject:
    """One wrap object.

    Attributes
    ----------
    name : str
    kind : {"cylinder", "sphere", "ellipsoid", "torus"}
    body : str
        The frame it is fixed to.
    transform : (4, 4) ndarray
        Its pose in that frame (mm).
    dimensions : dict
        mm: ``radius`` and ``length`` (cylinder), ``radius`` (sphere),
        ``radii`` (ellipsoid, (3,)), ``inner_radius`` and ``outer_radius``
        (torus).
    quadrant : str
        OpenSim's side of wrapping (``all``, ``+x`` ...), for reports.
    active : bool
    """

    name: str
    kind: str
    body: str
    transform: np.ndarray
    dimensions: dict = field(default_factory=dict)
    quadrant: str = "all"
    active: bool = True

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise MuscleBenchError(f"wrap object {self.name!r}: expected a kind among {KINDS}, got {self.kind!r}")


def kernel_dimensions(wrap: WrapObject) -> tuple[int, float, float, float]:
    """A wrap object as the loops of :mod:`pipeline.skeleton.kernels` take it.

    Returns
    -------
    code : int
        Its kind's index in :data:`KINDS`.
    a, b, c : float
        mm: radius and length (cylinder), radius (sphere), the three radii
        (ellipsoid), inner and outer radius (torus); 0 where unused.
    """
    d = wrap.dimensions
    if wrap.kind == "cylinder":
        dims = (d["radius"], d["length"], 0.0)
    elif wrap.kind == "sphere":
        dims = (d["radius"], 0.0, 0.0)
    elif wrap.kind == "ellipsoid":
        dims = tuple(np.asarray(d["radii"], float).reshape(3))
    else:
        dims = (d["inner_radius"], d["outer_radius"], 0.0)
    return KINDS.index(wrap.kind), float(dims[0]), float(dims[1]), float(dims[2])


def _local(points: np.ndarray, ground_from_wrap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(ground_from_wrap, float)
    return (np.asarray(points, float).reshape(-1, 3) - t[:3, 3]) @ t[:3, :3], t[:3, :3]


def _unit(v: np.ndarray, fallback: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=1, keepdims=True)
    return np.where(n > 1e-12, v / np.maximum(n, 1e-300), fallback)


def wrap_depth(points: np.ndarray, wrap: WrapObject, ground_from_wrap: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """How far each point lies inside a wrap object's solid.

    Parameters
    ----------
    points : (N, 3) array_like
        Ground, mm.
    wrap : WrapObject
    ground_from_wrap : (4, 4) array_like
        The wrap object's pose in ground (mm), at the same pose as the points.

    Returns
    -------
    depth : (N,) ndarray
        mm inside the surface (0 outside). Exact for the cylinder, sphere
        and torus; for the ellipsoid the first-order distance of its
        implicit function, exact on a sphere and where the radii agree.
    normal : (N, 3) ndarray
        Outward unit normal of the surface nearest each point, ground axes.
    """
    p, rotation = _local(points, ground_from_wrap)
    d = wrap.dimensions
    x = np.array([1.0, 0.0, 0.0])
    if wrap.kind == "sphere":
        depth = d["radius"] - np.linalg.norm(p, axis=1)
        normal = _unit(p, x)
    elif wrap.kind == "cylinder":
        radial = p * [1.0, 1.0, 0.0]
        to_side = d["radius"] - np.linalg.norm(radial, axis=1)
        to_end = 0.5 * d["length"] - np.abs(p[:, 2])
        depth = np.minimum(to_side, to_end)
        cap = np.outer(np.sign(p[:, 2]) + (p[:, 2] == 0), [0.0, 0.0, 1.0])
        normal = np.where((to_side <= to_end)[:, None], _unit(radial, x), cap)
    elif wrap.kind == "ellipsoid":
        radii = np.asarray(d["radii"], float)
        k = np.linalg.norm(p / radii, axis=1)
        gradient = p / radii**2
        g = np.linalg.norm(gradient, axis=1)
        depth = np.where(g > 1e-12, (1.0 - k) * k / np.maximum(g, 1e-300), radii.min())
        normal = _unit(gradient, x)
    else:
        radial = p * [1.0, 1.0, 0.0]
        ring = _unit(radial, x) * d["outer_radius"]
        offset = p - ring
        depth = d["inner_radius"] - np.linalg.norm(offset, axis=1)
        normal = _unit(offset, np.array([0.0, 0.0, 1.0]))
    return np.maximum(depth, 0.0), normal @ rotation.T
