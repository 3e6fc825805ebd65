"""Surfaces from a muscle's binary volume (a mesh's measures are :mod:`pipeline.surface.mesh`).

The thesis (section 2.2.6) used marching cubes (Lorensen and Cline 1987);
VTK's flying edges builds the same triangles in compiled, threaded code, and
surface nets is offered as the third method. Every method runs on the voxel grid and
the vertices are then mapped to world millimetres by the volume's affine, so
an anisotropic, flipped (z decreasing with k) grid needs no special case;
triangles are wound so that normals point outward. The volume is empty on
every face (see :mod:`pipeline.surface.volume`), so the surface is closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.surface.caps import END_CAPS, end_tapers, taper_slope
from pipeline.surface.fields import (
    BETWEEN_SLICES,
    far_field_value,
    refine_slice_fields,
    slice_distance_volume,
    sub_slices,
)
from pipeline.surface.mesh import (
    face_components,
    keep_largest_component,
    polydata,
    signed_volume,
    triangles_of,
)
from pipeline.surface.volume import MuscleVolume

#: The surface extraction methods, by their CLI names.
SURFACE_METHODS = ("shape-based", "flying-edges", "mc", "surface-nets", "discrete-flying-edges")


@dataclass(frozen=True)
class SurfaceParams:
    """Options of :func:`extract_surface`.

    Attributes
    ----------
    method : str
        ``"shape-based"`` (the default: flying edges on each slice's blurred
        in-plane signed distance, :func:`pipeline.surface.fields.slice_distance_volume`,
        so the surface morphs between slices with no ridges),
        ``"flying-edges"`` (VTK on the binary volume: the same mesh as
        marching cubes, faster), ``"mc"`` (scikit-image's marching cubes, the
        thesis' method),
        ``"surface-nets"`` (VTK, with its own constrained smoothing) or
        ``"discrete-flying-edges"`` (VTK's label variant, what 3D Slicer uses).
    level : float
        Iso-level between outside (0) and inside (1) for the two binary
        contouring methods.
    blur_px : float
        Shape-based: in-plane Gaussian sigma of the distance field, pixels.
    end_cap : str
        Shape-based: how the surface closes beyond the last outlines,
        ``"taper"`` (the shrinking of the last cross-sections continued) or
        ``"dome"`` (see :func:`pipeline.surface.fields.slice_distance_volume`).
    between_slices : str
        Shape-based: how each pixel's distance runs between the slices,
        ``"cubic"`` (a Catmull-Rom spline in z through four slices, on
        sub-slices, :func:`pipeline.surface.fields.refine_slice_fields`) or
        ``"linear"`` (flying edges on the slices alone).
    sub_slice_px : float
        Shape-based, cubic: the thinnest sub-slice in pixels
        (:func:`pipeline.surface.fields.sub_slices`); slices closer than twice it
        are contoured as they are.
    nets_iterations : int
        Smoothing iterations of surface nets (0: the raw voxel-face surface).
    keep_largest : bool
        Keep only the largest outer surface (and the cavities inside it), and
        report the others.
    """

    method: str = "shape-based"
    level: float = 0.5
    blur_px: float = 0.6
    end_cap: str = "taper"
    between_slices: str = "cubic"
    sub_slice_px: float = 3.0
    nets_iterations: int = 16
    keep_largest: bool = True

    def __post_init__(self) -> None:
        if self.method not in SURFACE_METHODS:
            raise MuscleBenchError(f"surface method must be one of {', '.join(SURFACE_METHODS)}, got {self.method!r}")
        if not 0.0 < self.level < 1.0:
            raise MuscleBenchError(f"surface level must lie strictly between 0 and 1, got {self.level}")
        if not np.isfinite(self.blur_px) or not 0.0 <= self.blur_px <= 5.0:
            raise MuscleBenchError(f"shape-based blur must lie in [0, 5] pixels, got {self.blur_px}")
        if self.end_cap not in END_CAPS:
            raise MuscleBenchError(f"end cap must be one of {', '.join(END_CAPS)}, got {self.end_cap!r}")
        if self.between_slices not in BETWEEN_SLICES:
            raise MuscleBenchError(
                f"between-slice interpolation must be one of {', '.join(BETWEEN_SLICES)}, got {self.between_slices!r}"
            )
        if not np.isfinite(self.sub_slice_px) or self.sub_slice_px <= 0:
            raise MuscleBenchError(f"thinnest sub-slice must be a positive number of pixels, got {self.sub_slice_px}")
        if self.nets_iterations < 0:
            raise MuscleBenchError(f"surface nets iterations must be >= 0, got {self.nets_iterations}")


@dataclass(frozen=True)
class SurfaceResult:
    """A surface and what was dropped to make it one piece.

    Attributes
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in world mm, outward normals.
    dropped : list of dict
        Each removed outer component: ``vertices``, ``volume_mm3``,
        ``bounds`` (xmin, xmax, ymin, ymax, zmin, zmax in mm).
    volume_mm3 : float
        The volume ``mesh`` encloses (:func:`mesh_volume`), summed once here
        so that the chain need not sum a million triangles again.
    components : int
        Connected pieces of ``mesh`` (the outer surface and its cavities),
        for :func:`mesh_topology`'s ``components``.
    """

    mesh: pv.PolyData
    dropped: list[dict]
    volume_mm3: float
    components: int


def enable_vtk_threads() -> None:
    """Let VTK's SMP filters (flying edges among them) use threads."""
    from vtkmodules.vtkCommonCore import vtkSMPTools

    if vtkSMPTools.GetBackend() != "STDThread":
        vtkSMPTools.SetBackend("STDThread")


def extract_surface(volume: MuscleVolume, *, params: SurfaceParams = SurfaceParams()) -> SurfaceResult:
    """Build the closed surface of a muscle's binary volume.

    Parameters
    ----------
    volume : MuscleVolume
        The cropped volume (empty on every face) and its affine.
    params : SurfaceParams
        Method and options.

    Returns
    -------
    SurfaceResult
        The triangle mesh in world mm and the components dropped from it.

    Raises
    ------
    MuscleBenchError
        When the volume holds no surface.
    """
    mask = np.asarray(volume.mask, dtype=bool)
    if _touches_box(mask):
        mask = np.pad(mask, 1)
        shift = np.eye(4)
        shift[:3, 3] = -1.0
        volume = MuscleVolume(mask=mask, affine=volume.affine @ shift, offset=volume.offset, warnings=volume.warnings)
    if params.method == "mc":
        points, faces = _marching_cubes(mask, params.level)
    elif params.method == "shape-based":
        pixel = np.linalg.norm(volume.affine[:3, :2], axis=0)
        if not np.isclose(pixel[0], pixel[1], rtol=1e-6):
            raise MuscleBenchError(f"shape-based surfaces need square pixels, got {pixel[0]:g} x {pixel[1]:g} mm")
        pixel_mm = float(pixel[0])
        tapers = end_tapers(mask) if params.end_cap == "taper" else {}
        field = slice_distance_volume(
            mask, pixel_mm=pixel_mm, blur_px=params.blur_px, end_cap=params.end_cap, tapers=tapers
        )
        factor = 1
        if params.between_slices == "cubic":
            spacing = float(np.linalg.norm(volume.affine[:3, 2]))
            factor = sub_slices(spacing_mm=spacing, pixel_mm=float(pixel[0]), min_px=params.sub_slice_px)
        if factor > 1:
            valid_above = 0.5 * float(far_field_value(mask.shape, pixel_mm))
            slopes = {
                t.last: taper_slope(field[t.last], t, pixel_mm=pixel_mm, valid_above=valid_above)
                for t in tapers.values()
            }
            field = refine_slice_fields(
                field,
                factor=factor,
                outlined=np.asarray(mask.reshape(mask.shape[0], -1).any(axis=1)),
                valid_above=valid_above,
                end_slopes=slopes,
            )
            shrink = np.eye(4)
            shrink[2, 2] = 1.0 / factor
            volume = MuscleVolume(
                mask=volume.mask, affine=volume.affine @ shrink, offset=volume.offset, warnings=volume.warnings
            )
        points, faces = _vtk_surface(field, params)
    else:
        points, faces = _vtk_surface(mask, params)
    if faces.shape[0] == 0:
        raise MuscleBenchError("the volume holds no surface: the muscle has no voxel")
    a = volume.affine
    world = points @ a[:3, :3].T + a[:3, 3]
    enclosed = signed_volume(world, faces)
    if enclosed < 0:
        faces, enclosed = faces[:, ::-1].copy(), -enclosed
    dropped: list[dict] = []
    labelled = face_components(world.shape[0], faces)
    face_label = labelled[1][faces[:, 0]]
    if params.keep_largest:
        world, faces, dropped = keep_largest_component(world, faces, components=labelled)
        if dropped:
            enclosed = signed_volume(world, faces)
            face_label = face_components(world.shape[0], faces)[1][faces[:, 0]]
    pieces = int(np.count_nonzero(np.bincount(face_label))) if face_label.size else 0
    return SurfaceResult(mesh=polydata(world, faces), dropped=dropped, volume_mm3=float(enclosed), components=pieces)


def _touches_box(mask: np.ndarray) -> bool:
    return bool(
        mask[0].any()
        or mask[-1].any()
        or mask[:, 0].any()
        or mask[:, -1].any()
        or mask[:, :, 0].any()
        or mask[:, :, -1].any()
    )


def _marching_cubes(mask: np.ndarray, level: float) -> tuple[np.ndarray, np.ndarray]:
    from skimage.measure import marching_cubes

    verts, faces, _, _ = marching_cubes(mask.astype(np.float32), level=level, allow_degenerate=False)
    return verts[:, ::-1].astype(float), faces.astype(np.int64)


def _vtk_surface(volume: np.ndarray, params: SurfaceParams) -> tuple[np.ndarray, np.ndarray]:
    """Contour a bool mask, or for shape-based a float32 distance field at 0."""
    enable_vtk_threads()
    k, h, w = volume.shape
    image = pv.ImageData(dimensions=(w, h, k))
    image.point_data["mask"] = volume.reshape(-1).view(np.uint8) if volume.dtype == bool else volume.reshape(-1)
    image.point_data.active_scalars_name = "mask"
    from vtkmodules.vtkCommonExecutionModel import vtkPolyDataAlgorithm

    alg: vtkPolyDataAlgorithm
    if params.method in ("flying-edges", "shape-based"):
        from vtkmodules.vtkFiltersCore import vtkFlyingEdges3D

        edges = vtkFlyingEdges3D()
        edges.SetValue(0, 0.0 if params.method == "shape-based" else params.level)
        edges.ComputeNormalsOff()
        edges.ComputeGradientsOff()
        edges.ComputeScalarsOff()
        alg = edges
    elif params.method == "discrete-flying-edges":
        from vtkmodules.vtkFiltersGeneral import vtkDiscreteFlyingEdges3D

        discrete = vtkDiscreteFlyingEdges3D()
        discrete.SetValue(0, 1)
        discrete.ComputeNormalsOff()
        discrete.ComputeGradientsOff()
        discrete.ComputeScalarsOff()
        alg = discrete
    else:
        from vtkmodules.vtkFiltersCore import vtkSurfaceNets3D

        nets = vtkSurfaceNets3D()
        nets.SetValue(0, 1)
        nets.SetBackgroundLabel(0)
        nets.SetOutputMeshTypeToTriangles()
        nets.SetSmoothing(params.nets_iterations > 0)
        nets.SetNumberOfIterations(max(params.nets_iterations, 1))
        alg = nets
    alg.SetInputData(image)
    alg.Update()
    out = pv.wrap(alg.GetOutput())
    if out.n_cells == 0:
        return np.zeros((0, 3)), np.zeros((0, 3), dtype=np.int64)
    if not out.is_all_triangles:
        out = out.triangulate()
    if not _already_merged(out, params):
        out = out.clean(tolerance=0.0)
    return np.asarray(out.points, dtype=float), triangles_of(out)


def _already_merged(out: pv.PolyData, params: SurfaceParams) -> bool:
    """Whether a flying-edges surface can skip ``clean``.

    Flying edges puts one point on each grid edge the level crosses, so its
    points are distinct unless the field takes the level exactly at a grid
    point (then the point has integer grid coordinates, which is what is
    tested); otherwise cleaning would only renumber them.
    """
    if params.method not in ("flying-edges", "shape-based"):
        return False
    # a point of flying edges sits on a grid point exactly when the field
    # takes the level there: test the points, not the whole field
    points = np.asarray(out.points)
    return not np.any(np.all(points == np.round(points), axis=1))
