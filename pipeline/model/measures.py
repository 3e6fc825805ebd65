"""Measures of a posed muscle (SPEC 6): slice areas, depths and volumes,
total and muscle-only volume, the closed surface's volume, length, line of
action, mass and inertia; and the posed surface as a mesh.

Slice areas are the areas of the slices' fan tessellations projected on the
slice planes, the measure bulging keeps (radii scale by k, areas by k^2), so
the discrete volume ``sum(area * depth)`` is kept exactly by a stretch. The
closed surface is the triangulated grid with a fan cap at each end; its
volume comes from the divergence theorem.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.pose import (
    Pose,
    PoseStack,
    _cross,
    _extend,
    _fan_vectors,
    _triple_sum,
    muscle_area_fraction,
)

#: Muscle density, g/cm^3 (SPEC 6).
MUSCLE_DENSITY_G_CM3 = 1.06


@dataclass(frozen=True, eq=False)
class Measures:
    """What a posed muscle measures. Lengths mm, areas mm^2, volumes mm^3,
    mass g, inertia g mm^2.

    Attributes
    ----------
    name : str
    areas, depths, slice_volumes : (LONG,) ndarray
    tendon : (LONG,) ndarray
    volume_mm3 : float
        ``sum(area * depth)``.
    muscle_volume_mm3 : float
        ``sum(muscle_area * depth)``: the slice area less its tendon part
        (``tendon`` of the rest area; rigid in default mode, bulging with the
        muscle in thesis mode; see
        :func:`pipeline.model.pose.muscle_area_fraction`). Kept exactly by
        both modes.
    surface_volume_mm3 : float
        Volume inside the closed triangulated surface with its end caps.
    length_mm : float
        ``|insertion - origin|``.
    line_of_action : (LONG, 3) ndarray
        Slice centres, origin to insertion.
    density_g_cm3 : float
    """

    name: str
    areas: np.ndarray
    depths: np.ndarray
    slice_volumes: np.ndarray
    tendon: np.ndarray
    volume_mm3: float
    muscle_volume_mm3: float
    surface_volume_mm3: float
    length_mm: float
    line_of_action: np.ndarray
    density_g_cm3: float
    _surface: np.ndarray

    @cached_property
    def _moments(self) -> tuple[float, np.ndarray, np.ndarray]:
        return _mass_moments(self._surface, self.line_of_action)

    @property
    def mass_g(self) -> float:
        """Mass of the closed surface's volume at the density."""
        return self._moments[0] * self.density_g_cm3 * 1e-3

    @property
    def centre_of_mass(self) -> np.ndarray:
        """(3,) centre of mass, mm."""
        return self._moments[1]

    @property
    def inertia_g_mm2(self) -> np.ndarray:
        """(3, 3) inertia tensor about the centre of mass, world axes."""
        return self._moments[2] * self.density_g_cm3 * 1e-3

    def as_dict(self) -> dict:
        """The scalar measures as plain JSON numbers."""
        return {
            "length_mm": self.length_mm,
            "volume_mm3": self.volume_mm3,
            "muscle_volume_mm3": self.muscle_volume_mm3,
            "surface_volume_mm3": self.surface_volume_mm3,
        }


def _surface_triangles(vertices: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """(T, 3, 3) outward triangles of the closed surface of one grid."""
    p00, p01 = vertices[:-1], np.roll(vertices[:-1], -1, axis=1)
    p10, p11 = vertices[1:], np.roll(vertices[1:], -1, axis=1)
    first, last = vertices[0], vertices[-1]
    c0 = np.broadcast_to(centres[0], first.shape)
    c1 = np.broadcast_to(centres[-1], last.shape)
    tri = [
        np.stack([p00, p01, p11], axis=-2).reshape(-1, 3, 3),
        np.stack([p00, p11, p10], axis=-2).reshape(-1, 3, 3),
        np.stack([c0, np.roll(first, -1, axis=0), first], axis=-2),
        np.stack([c1, last, np.roll(last, -1, axis=0)], axis=-2),
    ]
    return np.concatenate(tri)


def _mass_moments(vertices: np.ndarray, centres: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centroid and unit-density inertia about the centroid of the
    closed surface, by tetrahedra from a reference point to each triangle."""
    ref = centres.mean(axis=0)
    tri = _surface_triangles(vertices - ref, centres - ref)
    a, b, c = tri[:, 0], tri[:, 1], tri[:, 2]
    det = np.einsum("ni,ni->n", a, _cross(b, c))
    volume = det.sum() / 6.0
    first = (det[:, None] * (a + b + c)).sum(axis=0) / 24.0
    total = a + b + c
    second = (
        np.einsum("n,ni,nj->ij", det, a, a)
        + np.einsum("n,ni,nj->ij", det, b, b)
        + np.einsum("n,ni,nj->ij", det, c, c)
        + np.einsum("n,ni,nj->ij", det, total, total)
    ) / 120.0
    centroid = first / volume
    second_cm = second - volume * np.outer(centroid, centroid)
    inertia = np.trace(second_cm) * np.eye(3) - second_cm
    return float(volume), centroid + ref, inertia


def _measure_arrays(ext: np.ndarray, centres_rel: np.ndarray, slice_normals: np.ndarray, depths: np.ndarray):
    """Areas (M, S), slice volumes (M, S) and closed-surface volumes (M,).

    ``ext`` holds component-first grids relative to each muscle's origin,
    padded as :func:`pipeline.model.pose._extend` does, ``centres_rel``
    (M, S, 3) the slice centres relative to it. The fan area vector of a
    closed loop, ``sum(p_i x p_(i+1)) / 2``, does not depend on the fan's
    apex, so the origin serves as apex for every slice. The surface volume
    sums ``det / 6`` over the grid's triangles (two per quad, whose sum is
    ``p00 . ((p01 - p10) x p11)``) and the two end fans.
    """
    ring, ring_next = ext[:, :, 1:-1, 1:-1], ext[:, :, 1:-1, 2:]
    fan = _fan_vectors(ring, ring_next)
    areas = 0.5 * np.einsum("mcs,msc->ms", fan, slice_normals)
    p00, p01 = ext[:, :, 1:-2, 1:-1], ext[:, :, 1:-2, 2:]
    p10, p11 = ext[:, :, 2:-1, 1:-1], ext[:, :, 2:-1, 2:]
    side = _triple_sum(p00, p01 - p10, p11)
    caps = np.einsum("mc,mc->m", centres_rel[:, -1], fan[:, :, -1]) - np.einsum(
        "mc,mc->m", centres_rel[:, 0], fan[:, :, 0]
    )
    return areas, areas * depths, (side + caps) / 6.0


def _check_density(density_g_cm3: float) -> float:
    if not (np.isfinite(density_g_cm3) and density_g_cm3 > 0):
        raise MuscleBenchError(f"measure: expected a positive density in g/cm^3, got {density_g_cm3!r}")
    return float(density_g_cm3)


def measure_stack(poses: PoseStack, *, density_g_cm3: float = MUSCLE_DENSITY_G_CM3) -> list[Measures]:
    """Measure every muscle of a :class:`~pipeline.model.pose.PoseStack`
    (see :func:`measure`)."""
    density = _check_density(density_g_cm3)
    tendon = poses.stack.tendon
    centres_rel = poses.centres - poses.origins[:, None, :]
    areas, slice_volumes, surface = _measure_arrays(poses.relative, centres_rel, poses.slice_normals, poses.depths)
    volume = slice_volumes.sum(axis=1)
    muscle = (muscle_area_fraction(poses.scales, tendon, poses.mode) * slice_volumes).sum(axis=1)
    length = np.linalg.norm(poses.insertions - poses.origins, axis=1)
    vertices = poses.vertices
    return [
        Measures(
            name=w.name,
            areas=areas[m],
            depths=poses.depths[m],
            slice_volumes=slice_volumes[m],
            tendon=tendon[m],
            volume_mm3=float(volume[m]),
            muscle_volume_mm3=float(muscle[m]),
            surface_volume_mm3=float(surface[m]),
            length_mm=float(length[m]),
            line_of_action=poses.centres[m],
            density_g_cm3=density,
            _surface=vertices[m],
        )
        for m, w in enumerate(poses.stack.wireframes)
    ]


def measure(p: Pose, *, density_g_cm3: float = MUSCLE_DENSITY_G_CM3) -> Measures:
    """Measure a posed muscle.

    Parameters
    ----------
    p : Pose
    density_g_cm3 : float
        Tissue density for mass and inertia (muscle: 1.06).

    Returns
    -------
    Measures
        Areas by tessellation, depths, slice volumes, total and muscle-only
        volume, the closed surface's volume, length, line of action; mass,
        centre of mass and inertia (computed when first read).

    Examples
    --------
    >>> from pipeline.model.synthetic_library import make_synthetic_library
    >>> from pipeline.model.wireframe import build_wireframe
    >>> from pipeline.model.pose import pose
    >>> wf = build_wireframe(make_synthetic_library(1)[0], lat=15, long=15)
    >>> m = measure(pose(wf, wf.origin, wf.insertion))
    >>> bool(abs(m.surface_volume_mm3 / m.volume_mm3 - 1) < 0.05)
    True
    """
    density = _check_density(density_g_cm3)
    ext = _extend(np.moveaxis(p.vertices - p.origin, -1, 0)[None])
    areas, slice_volumes, surface = _measure_arrays(
        ext, (p.centres - p.origin)[None], p.slice_normals[None], p.depths[None]
    )
    return Measures(
        name=p.name,
        areas=areas[0],
        depths=p.depths,
        slice_volumes=slice_volumes[0],
        tendon=p.tendon,
        volume_mm3=float(slice_volumes[0].sum()),
        muscle_volume_mm3=float((muscle_area_fraction(p.scales, p.tendon, p.mode) * slice_volumes[0]).sum()),
        surface_volume_mm3=float(surface[0]),
        length_mm=p.length_mm,
        line_of_action=p.centres,
        density_g_cm3=density,
        _surface=p.vertices,
    )


def pose_mesh(p: Pose, *, caps: bool = True):
    """The posed surface as a triangulated :class:`pyvista.PolyData`.

    Points are the grid vertices slice by slice (then, with ``caps``, the two
    end centres); faces are two outward triangles per grid quad plus a fan
    per end. Point data: ``"Normals"`` (unit, outward; the caps' centres get
    the end planes' outward normals), ``"tendon"`` and ``"RGB"`` (uint8,
    the diffuse material).
    """
    import pyvista as pv

    n_long, n_lat = p.vertices.shape[:2]
    index = np.arange(n_long * n_lat).reshape(n_long, n_lat)
    a, b = index[:-1], np.roll(index[:-1], -1, axis=1)
    c, d = index[1:], np.roll(index[1:], -1, axis=1)
    faces = [np.stack([a, b, d], axis=-1).reshape(-1, 3), np.stack([a, d, c], axis=-1).reshape(-1, 3)]
    points = p.vertices.reshape(-1, 3)
    normals = p.normals.reshape(-1, 3)
    tendon = np.repeat(p.tendon, n_lat)
    rgb = p.rgb.reshape(-1, 3)
    if caps:
        first, last = index[0], index[-1]
        c0, c1 = n_long * n_lat, n_long * n_lat + 1
        faces.append(np.stack([np.full(n_lat, c0), np.roll(first, -1), first], axis=-1))
        faces.append(np.stack([np.full(n_lat, c1), last, np.roll(last, -1)], axis=-1))
        ends = p.slice_normals[[0, -1]] * np.array([[-1.0], [1.0]])
        points = np.vstack([points, p.centres[[0, -1]]])
        normals = np.vstack([normals, ends])
        tendon = np.concatenate([tendon, p.tendon[[0, -1]]])
        rgb = np.vstack([rgb, p.rgb[[0, -1], 0]])
    tri = np.concatenate(faces)
    mesh = pv.PolyData(points, np.hstack([np.full((len(tri), 1), 3), tri]).ravel())
    mesh.point_data["Normals"] = normals
    mesh.point_data["tendon"] = tendon
    mesh.point_data["RGB"] = rgb
    return mesh
