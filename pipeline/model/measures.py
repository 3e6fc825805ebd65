"""Measures of a posed muscle: slice areas and depths, the volume
of the solid (total and muscle-only), the line of action and its length,
mass and inertia; and the posed surface as a mesh.

The solid is the closed surface: the triangulated grid with a cone cap over
each end slice (the tip beyond the end plane). Its volume is the sum of its
slabs' (:func:`pipeline.model.slabs.slab_volumes`, by the divergence
theorem), right for oblique and non-parallel slices; it is what
``pyvista.PolyData.volume`` gives for :func:`pose_mesh`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import cast

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.normals import _extend
from pipeline.model.pose import _single_stack
from pipeline.model.posed import Pose, PoseStack
from pipeline.model.rotations import _cross

#: Muscle density, g/cm^3.
MUSCLE_DENSITY_G_CM3 = 1.06


@dataclass(frozen=True, eq=False)
class Measures:
    """What a posed muscle measures. Lengths mm, areas mm^2, volumes mm^3,
    mass g, inertia g mm^2.

    Attributes
    ----------
    name : str
    areas, depths : (LONG,) ndarray
        Slice areas (fans projected on the slice planes) and the length of
        line each slice owns.
    slab_volumes : (LONG - 1,) ndarray
        Volume of the solid between consecutive slices (the end slabs hold
        the end caps).
    tendon : (LONG,) ndarray
    volume_mm3 : float
        Volume of the solid: the closed surface with its end caps.
    muscle_volume_mm3 : float
        The same less the tendon part: each slab's tendon share (the mean of
        its two slices' tendon values) of its rest volume in default mode,
        where tendon is rigid, or of its posed volume in thesis mode, where
        tendon bulges with the muscle.
    length_mm : float
        Arc length of the line of action.
    chord_mm : float
        Straight distance from origin to insertion.
    line_of_action : (LONG, 3) ndarray
        Slice centres, origin to insertion.
    density_g_cm3 : float
    """

    name: str
    areas: np.ndarray
    depths: np.ndarray
    slab_volumes: np.ndarray
    tendon: np.ndarray
    volume_mm3: float
    muscle_volume_mm3: float
    length_mm: float
    chord_mm: float
    line_of_action: np.ndarray
    density_g_cm3: float
    _surface: np.ndarray
    _caps: np.ndarray

    @cached_property
    def _moments(self) -> tuple[float, np.ndarray, np.ndarray]:
        return _mass_moments(self._surface, self._caps)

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
            "chord_mm": self.chord_mm,
            "volume_mm3": self.volume_mm3,
            "muscle_volume_mm3": self.muscle_volume_mm3,
        }


def _surface_triangles(vertices: np.ndarray, caps: np.ndarray) -> np.ndarray:
    """(T, 3, 3) outward triangles of the closed surface of one grid with
    its cap apexes ``caps`` (2, 3)."""
    p00, p01 = vertices[:-1], np.roll(vertices[:-1], -1, axis=1)
    p10, p11 = vertices[1:], np.roll(vertices[1:], -1, axis=1)
    first, last = vertices[0], vertices[-1]
    c0 = np.broadcast_to(caps[0], first.shape)
    c1 = np.broadcast_to(caps[-1], last.shape)
    tri = [
        np.stack([p00, p01, p11], axis=-2).reshape(-1, 3, 3),
        np.stack([p00, p11, p10], axis=-2).reshape(-1, 3, 3),
        np.stack([c0, np.roll(first, -1, axis=0), first], axis=-2),
        np.stack([c1, last, np.roll(last, -1, axis=0)], axis=-2),
    ]
    return np.concatenate(tri)


def _mass_moments(vertices: np.ndarray, caps: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Volume, centroid and unit-density inertia about the centroid of the
    closed surface, by tetrahedra from a reference point to each triangle."""
    ref = vertices.reshape(-1, 3).mean(axis=0)
    tri = _surface_triangles(vertices - ref, caps - ref)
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


def _areas(ext: np.ndarray, slice_normals: np.ndarray) -> np.ndarray:
    """Slice areas (M, S): the fan area vector of each closed loop
    (``sum(p_i x p_(i+1)) / 2``, whatever the apex) on the slice normal.
    ``ext`` holds component-first grids padded as
    :func:`pipeline.model.normals._extend` does."""
    from pipeline.model import kernels

    fan = kernels.fan_vectors(np.ascontiguousarray(ext, dtype=float))
    return 0.5 * np.einsum("mcs,msc->ms", fan, slice_normals)


def _muscle_volumes(slabs: np.ndarray, rest_slabs: np.ndarray, slab_tendon: np.ndarray, mode: str) -> np.ndarray:
    """Muscle-only volume (M,): the solid less each slab's tendon part."""
    tendon = rest_slabs if mode == "default" else slabs
    return slabs.sum(axis=1) - (slab_tendon * tendon).sum(axis=1)


def _check_density(density_g_cm3: float) -> float:
    if not (np.isfinite(density_g_cm3) and density_g_cm3 > 0):
        raise MuscleBenchError(f"measure: expected a positive density in g/cm^3, got {density_g_cm3!r}")
    return float(density_g_cm3)


def measure_stack(poses: PoseStack, *, density_g_cm3: float = MUSCLE_DENSITY_G_CM3) -> list[Measures]:
    """Measure every muscle of a :class:`~pipeline.model.posed.PoseStack`
    (see :func:`measure`)."""
    density = _check_density(density_g_cm3)
    stack = poses.stack
    areas = _areas(poses.relative, poses.slice_normals)
    muscle = _muscle_volumes(poses.slab_volumes, stack.rest_slab_volumes, stack.slab_tendon, poses.mode)
    volume = poses.slab_volumes.sum(axis=1)
    chord = np.linalg.norm(poses.insertions - poses.origins, axis=1)
    # one view per muscle from iterating each array (cheaper than indexing it per field)
    columns = zip(
        stack.names,
        areas,
        poses.depths,
        poses.slab_volumes,
        stack.tendon,
        volume.tolist(),
        muscle.tolist(),
        poses.lengths.tolist(),
        chord.tolist(),
        poses.centres,
        poses.vertices,
        poses.cap_points,
    )
    return [
        Measures(
            name=name,
            areas=a,
            depths=d,
            slab_volumes=sv,
            tendon=t,
            volume_mm3=v,
            muscle_volume_mm3=mv,
            length_mm=length,
            chord_mm=c,
            line_of_action=line,
            density_g_cm3=density,
            _surface=surface,
            _caps=caps,
        )
        for name, a, d, sv, t, v, mv, length, c, line, surface, caps in columns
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
        Areas by tessellation, depths, slab volumes, the solid's total and
        muscle-only volume, the line of action, its arc length and chord;
        mass, centre of mass and inertia (computed when first read).

    Examples
    --------
    >>> from pipeline.model.synthetic_library import make_synthetic_library
    >>> from pipeline.model.wireframe import build_wireframe
    >>> from pipeline.model.pose import pose
    >>> wf = build_wireframe(make_synthetic_library(1)[0], lat=15, long=15)
    >>> rest = measure(pose(wf, wf.origin, wf.insertion))
    >>> stretched = measure(pose(wf, wf.origin, wf.origin + 1.3 * (wf.insertion - wf.origin)))
    >>> bool(abs(stretched.volume_mm3 / rest.volume_mm3 - 1) < 1e-6)
    True
    """
    density = _check_density(density_g_cm3)
    stack = _single_stack(p.wireframe)
    ext = _extend(np.moveaxis(p.vertices - p.origin, -1, 0)[None])
    areas = _areas(ext, p.slice_normals[None])[0]
    slabs = np.asarray(p.slab_volumes, float)
    muscle = _muscle_volumes(slabs[None], stack.rest_slab_volumes, stack.slab_tendon, p.mode)[0]
    return Measures(
        name=p.name,
        areas=areas,
        depths=p.depths,
        slab_volumes=slabs,
        tendon=p.tendon,
        volume_mm3=float(slabs.sum()),
        muscle_volume_mm3=float(muscle),
        length_mm=p.length_mm,
        chord_mm=p.chord_mm,
        line_of_action=p.centres,
        density_g_cm3=density,
        _surface=p.vertices,
        _caps=cast(np.ndarray, p.cap_points),
    )


def pose_mesh(p: Pose, *, caps: bool = True):
    """The posed surface as a triangulated :class:`pyvista.PolyData`.

    Points are the grid vertices slice by slice (then, with ``caps``, the two
    end caps' apexes); faces are two outward triangles per grid quad plus a
    cone fan per end. Point data: ``"Normals"`` (unit, outward; the caps' centres get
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
        points = np.vstack([points, cast(np.ndarray, p.cap_points)])
        normals = np.vstack([normals, ends])
        tendon = np.concatenate([tendon, p.tendon[[0, -1]]])
        rgb = np.vstack([rgb, p.rgb[[0, -1], 0]])
    tri = np.concatenate(faces)
    mesh = pv.PolyData(points, np.hstack([np.full((len(tri), 1), 3), tri]).ravel())
    mesh.point_data["Normals"] = normals
    mesh.point_data["tendon"] = tendon
    mesh.point_data["RGB"] = rgb
    return mesh


def self_intersecting_faces(mesh) -> int:
    """How many triangles of a mesh cross another triangle of it (pymeshlab's
    per-face self-intersection test): 0 for a surface that does not fold."""
    import pymeshlab

    faces = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    ms = pymeshlab.MeshSet()
    ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(mesh.points, float), face_matrix=faces.astype(np.int32)))
    ms.apply_filter("compute_selection_by_self_intersections_per_face")
    return int(ms.current_mesh().selected_face_number())
