"""What posing returns: :class:`Pose`, one muscle posed for one origin and
insertion, and :class:`PoseStack`, stacked muscles posed together, whose
arrays the single poses view.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from pipeline.model.materials import mix_materials
from pipeline.model.stack import WireframeStack
from pipeline.model.wireframe import Wireframe


@dataclass(frozen=True, eq=False)
class Pose:
    """One muscle posed for one origin and insertion.

    Attributes
    ----------
    wireframe : Wireframe
        What was posed.
    mode : str
        ``"default"`` or ``"thesis"``.
    origin, insertion : (3,) ndarray
        The new ends, mm.
    vertices, normals : (LONG, LAT, 3) ndarray
        The posed grid and its unit outward normals.
    centres : (LONG, 3) ndarray
        Slice centres: the line of action.
    rotations : (LONG, 3, 3) ndarray
        Each slice plane's rotation from rest.
    positions, depths : (LONG,) ndarray
        Slice distances from the origin along the new line, and their depths.
    scales : (LONG,) ndarray
        The bulging factor applied to each slice's radii.
    warnings : tuple of str
        What the model had to bend (tendons longer than the muscle, slices
        that cross).
    length_mm : float
        Arc length of the line of action.
    slab_volumes : (LONG - 1,) ndarray
        Volume of each slab of the closed surface (see :func:`~pipeline.model.slabs.slab_volumes`).
    cap_points : (2, 3) ndarray
        Apexes of the origin and insertion end caps.
    """

    wireframe: Wireframe
    mode: str
    origin: np.ndarray
    insertion: np.ndarray
    vertices: np.ndarray
    normals: np.ndarray
    centres: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    depths: np.ndarray
    scales: np.ndarray
    warnings: tuple[str, ...] = ()
    length_mm: float = float("nan")
    slab_volumes: np.ndarray | None = None
    cap_points: np.ndarray | None = None

    @property
    def name(self) -> str:
        return self.wireframe.name

    @property
    def tendon(self) -> np.ndarray:
        """(LONG,) tendon value of each slice."""
        return self.wireframe.tendon

    @property
    def chord_mm(self) -> float:
        """Straight distance from origin to insertion."""
        return float(np.linalg.norm(self.insertion - self.origin))

    @property
    def slice_normals(self) -> np.ndarray:
        """(LONG, 3) unit normal of each posed slice plane."""
        return np.einsum("sij,sj->si", self.rotations, self.wireframe.frames[:, 2])

    @cached_property
    def slice_materials(self) -> dict[str, np.ndarray]:
        """Per-slice Table 4.1 materials mixed by tendon value."""
        return mix_materials(self.tendon)

    def vertex_material(self, key: str) -> np.ndarray:
        """Per-vertex ``ambient``/``diffuse``/``specular`` (LONG, LAT, 3) or
        ``shininess`` (LONG, LAT): a read-only broadcast of the slice's mix."""
        value = self.slice_materials[key]
        shape = self.vertices.shape[:2] + value.shape[1:]
        return np.broadcast_to(value[:, None], shape)

    @property
    def rgb(self) -> np.ndarray:
        """(LONG, LAT, 3) uint8 colour: the diffuse material."""
        return np.round(self.vertex_material("diffuse") * 255.0).astype(np.uint8)


@dataclass(frozen=True, eq=False)
class PoseStack:
    """Poses of stacked muscles. Grids are component-first (M, 3, S, L);
    ``relative`` is the grid relative to each muscle's new origin, padded as
    :func:`~pipeline.model.normals._extend` does (what normals and measures read). ``positions``
    are arc lengths along the line of action in default mode (distances
    along the straight line in thesis mode), ``lengths`` (M,) the line's arc
    lengths and ``slab_volumes`` (M, S - 1) the closed surfaces' slabs
    (:func:`~pipeline.model.slabs.slab_volumes`).
    """

    stack: WireframeStack
    mode: str
    origins: np.ndarray
    insertions: np.ndarray
    relative: np.ndarray
    grid: np.ndarray
    normal_grid: np.ndarray
    centres: np.ndarray
    rotations: np.ndarray
    positions: np.ndarray
    depths: np.ndarray
    scales: np.ndarray
    slice_normals: np.ndarray
    warnings: tuple[tuple[str, ...], ...]
    lengths: np.ndarray
    slab_volumes: np.ndarray

    @cached_property
    def cap_points(self) -> np.ndarray:
        """(M, 2, 3) apexes of the origin and insertion end caps."""
        h = self.stack.cap_heights
        return np.stack(
            [
                self.centres[:, 0] - h[:, :1] * self.slice_normals[:, 0],
                self.centres[:, -1] + h[:, 1:] * self.slice_normals[:, -1],
            ],
            axis=1,
        )

    @property
    def vertices(self) -> np.ndarray:
        """(M, LONG, LAT, 3) view of the posed grids."""
        return np.moveaxis(self.grid, 1, -1)

    @property
    def normals(self) -> np.ndarray:
        """(M, LONG, LAT, 3) view of the unit normals."""
        return np.moveaxis(self.normal_grid, 1, -1)

    @property
    def poses(self) -> list[Pose]:
        """One :class:`Pose` per muscle (views into the stacked arrays)."""
        vertices, normals = self.vertices, self.normals
        return [
            Pose(
                wireframe=w,
                mode=self.mode,
                origin=self.origins[m],
                insertion=self.insertions[m],
                vertices=vertices[m],
                normals=normals[m],
                centres=self.centres[m],
                rotations=self.rotations[m],
                positions=self.positions[m],
                depths=self.depths[m],
                scales=self.scales[m],
                warnings=self.warnings[m],
                length_mm=float(self.lengths[m]),
                slab_volumes=self.slab_volumes[m],
                cap_points=self.cap_points[m],
            )
            for m, w in enumerate(self.stack.wireframes)
        ]
