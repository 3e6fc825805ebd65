"""Surfaces from a muscle's binary volume, and the measures of a mesh.

The thesis (section 2.2.6) used marching cubes (Lorensen and Cline 1987);
VTK's flying edges builds the same triangles many times faster, and surface
nets is offered as the third method. Every method runs on the voxel grid and
the vertices are then mapped to world millimetres by the volume's affine, so
an anisotropic, flipped (z decreasing with k) grid needs no special case;
triangles are wound so that normals point outward. The volume is empty on
every face (see :mod:`pipeline.surface.volume`), so the surface is closed.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pyvista as pv
from scipy import sparse
from scipy.sparse import csgraph

from pipeline.errors import MuscleBenchError
from pipeline.surface.volume import (
    BETWEEN_SLICES,
    END_CAPS,
    MuscleVolume,
    end_tapers,
    far_field_value,
    refine_slice_fields,
    slice_distance_volume,
    sub_slices,
    taper_slope,
)

#: The surface extraction methods, by their CLI names.
SURFACE_METHODS = ("shape-based", "flying-edges", "mc", "surface-nets", "discrete-flying-edges")


@dataclass(frozen=True)
class SurfaceParams:
    """Options of :func:`extract_surface`.

    Attributes
    ----------
    method : str
        ``"shape-based"`` (the default: flying edges on each slice's blurred
        in-plane signed distance, :func:`pipeline.surface.volume.slice_distance_volume`,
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
        ``"dome"`` (see :func:`pipeline.surface.volume.slice_distance_volume`).
    between_slices : str
        Shape-based: how each pixel's distance runs between the slices,
        ``"cubic"`` (a Catmull-Rom spline in z through four slices, on
        sub-slices, :func:`pipeline.surface.volume.refine_slice_fields`) or
        ``"linear"`` (flying edges on the slices alone).
    sub_slice_px : float
        Shape-based, cubic: the thinnest sub-slice in pixels
        (:func:`pipeline.surface.volume.sub_slices`); slices closer than twice it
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
    """Let VTK's SMP filters use threads (1.5x faster flying edges on 2 cores)."""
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
                outlined=mask.reshape(mask.shape[0], -1).any(axis=1),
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
    labelled = _face_components(world.shape[0], faces)
    face_label = labelled[1][faces[:, 0]]
    if params.keep_largest:
        world, faces, dropped = keep_largest_component(world, faces, components=labelled)
        if dropped:
            enclosed = signed_volume(world, faces)
            face_label = _face_components(world.shape[0], faces)[1][faces[:, 0]]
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
    if params.method in ("flying-edges", "shape-based"):
        from vtkmodules.vtkFiltersCore import vtkFlyingEdges3D

        alg = vtkFlyingEdges3D()
        alg.SetValue(0, 0.0 if params.method == "shape-based" else params.level)
        alg.ComputeNormalsOff()
        alg.ComputeGradientsOff()
        alg.ComputeScalarsOff()
    elif params.method == "discrete-flying-edges":
        from vtkmodules.vtkFiltersGeneral import vtkDiscreteFlyingEdges3D

        alg = vtkDiscreteFlyingEdges3D()
        alg.SetValue(0, 1)
        alg.ComputeNormalsOff()
        alg.ComputeGradientsOff()
        alg.ComputeScalarsOff()
    else:
        from vtkmodules.vtkFiltersCore import vtkSurfaceNets3D

        alg = vtkSurfaceNets3D()
        alg.SetValue(0, 1)
        alg.SetBackgroundLabel(0)
        alg.SetOutputMeshTypeToTriangles()
        alg.SetSmoothing(params.nets_iterations > 0)
        alg.SetNumberOfIterations(max(params.nets_iterations, 1))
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
    """Whether a large flying-edges surface can skip ``clean``.

    Flying edges puts one point on each grid edge the level crosses, so its
    points are distinct unless the field takes the level exactly at a grid
    point (then the point has integer grid coordinates, which is what is
    tested); otherwise cleaning would only renumber them, which on a million
    vertices costs half a second. Smaller surfaces are always cleaned, so
    their vertex order stays what it was.
    """
    from pipeline.surface.decimation import LARGE_MESH_TRIANGLES

    if params.method not in ("flying-edges", "shape-based") or out.n_cells <= LARGE_MESH_TRIANGLES:
        return False
    # a point of flying edges sits on a grid point exactly when the field
    # takes the level there: test the points, not the whole field
    points = np.asarray(out.points)
    return not np.any(np.all(points == np.round(points), axis=1))


def polydata(points: np.ndarray, faces: np.ndarray) -> pv.PolyData:
    """A pyvista triangle mesh from ``(N, 3)`` points and ``(M, 3)`` faces."""
    faces = np.asarray(faces, dtype=np.int64)
    cells = np.hstack([np.full((faces.shape[0], 1), 3, dtype=np.int64), faces]).ravel()
    return pv.PolyData(np.asarray(points, dtype=float), cells)


def triangles_of(mesh: pv.PolyData) -> np.ndarray:
    """The ``(M, 3)`` vertex indices of a triangle mesh's faces."""
    faces = np.asarray(mesh.faces, dtype=np.int64)
    if faces.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    if faces.size % 4 or np.any(faces[::4] != 3):
        raise MuscleBenchError("mesh must hold triangles only (triangulate it first)")
    return faces.reshape(-1, 4)[:, 1:]


def signed_volume(points: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume by the divergence theorem, positive for outward normals."""
    return float(face_signed_volumes(points, faces).sum())


def face_signed_volumes(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each triangle's signed tetrahedron volume with the origin, ``(M,)``.

    The triple product is written out on coordinate columns: on a
    million-vertex surface that is four times faster than gathering
    ``(M, 3)`` corners and calling ``np.cross``. It runs on blocks of
    :data:`FACE_BLOCK` triangles, whose temporaries stay in the cache and
    the allocator's pool (whole-mesh temporaries are fresh pages every
    time: twice the time on two million triangles); the values are the
    same bit for bit.
    """
    x, y, z = (np.ascontiguousarray(col, dtype=float) for col in np.asarray(points).T)
    faces = np.asarray(faces)
    out = np.empty(faces.shape[0], dtype=float)
    for start in range(0, faces.shape[0], FACE_BLOCK):
        block = faces[start : start + FACE_BLOCK]
        a, b, c = block[:, 0], block[:, 1], block[:, 2]
        xb, yb, zb, xc, yc, zc = x[b], y[b], z[b], x[c], y[c], z[c]
        triple = x[a] * (yb * zc - zb * yc)
        triple += y[a] * (zb * xc - xb * zc)
        triple += z[a] * (xb * yc - yb * xc)
        out[start : start + FACE_BLOCK] = triple
    out /= 6.0
    return out


#: Triangles per block of :func:`face_signed_volumes`.
FACE_BLOCK = 1 << 16


def mesh_volume(mesh: pv.PolyData) -> float:
    """Enclosed volume of a closed, outward-oriented triangle mesh, in mm^3."""
    return signed_volume(mesh.points, triangles_of(mesh))


def orient_outward(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Wind every triangle so the enclosed volume is positive (normals outward).

    The contouring methods wind all triangles consistently; only the overall
    sign depends on the grid's handedness (the study's z decreases with k).
    """
    return faces[:, ::-1].copy() if signed_volume(points, faces) < 0 else faces


def _face_components(n_points: int, faces: np.ndarray) -> tuple[int, np.ndarray]:
    # two edges of each triangle already join its three corners
    rows = np.concatenate([faces[:, 0], faces[:, 1]])
    cols = np.concatenate([faces[:, 1], faces[:, 2]])
    graph = sparse.coo_matrix((np.ones(rows.size, dtype=np.int8), (rows, cols)), shape=(n_points, n_points))
    return csgraph.connected_components(graph, directed=False)


def keep_largest_component(
    points: np.ndarray, faces: np.ndarray, *, components: tuple[int, np.ndarray] | None = None
) -> tuple[np.ndarray, np.ndarray, list[dict]]:
    """Keep the largest outer surface and the cavities it encloses.

    Components of positive enclosed volume are outer surfaces; negative ones
    are cavities (a hole kept through the outlines, closed at both ends).
    The largest outer surface is kept with every cavity whose box lies inside
    its box; the other outer surfaces are dropped and described.

    ``components``, the count and per-vertex labels of the connected pieces
    when already known, saves finding them again.

    Returns
    -------
    points : (N', 3) ndarray
    faces : (M', 3) ndarray
        Re-indexed, unused points removed.
    dropped : list of dict
        ``vertices``, ``volume_mm3`` and ``bounds`` of each dropped outer
        surface, largest first.
    """
    n, labels = components if components is not None else _face_components(points.shape[0], faces)
    face_label = labels[faces[:, 0]]
    if n == 1 or np.unique(face_label).size == 1:
        keep_faces = faces
        dropped: list[dict] = []
    else:
        p = np.asarray(points, float)
        per_face = face_signed_volumes(p, faces)
        volumes = np.bincount(face_label, weights=per_face, minlength=n)
        used = np.unique(face_label)
        outer = used[volumes[used] > 0]
        main = outer[np.argmax(volumes[outer])] if outer.size else used[np.argmax(np.abs(volumes[used]))]
        lo = np.full((n, 3), np.inf)
        hi = np.full((n, 3), -np.inf)
        np.minimum.at(lo, labels, p)
        np.maximum.at(hi, labels, p)
        cavities = used[
            (volumes[used] <= 0) & np.all(lo[used] >= lo[main], axis=1) & np.all(hi[used] <= hi[main], axis=1)
        ]
        kept = np.isin(face_label, np.concatenate([[main], cavities]))
        keep_faces = faces[kept]
        others = [c for c in used if c != main and c not in set(cavities.tolist())]
        counts = np.bincount(labels, minlength=n)
        dropped = sorted(
            (
                {
                    "vertices": int(counts[c]),
                    "volume_mm3": float(volumes[c]),
                    "bounds": [float(v) for pair in zip(lo[c], hi[c]) for v in pair],
                }
                for c in others
            ),
            key=lambda d: -abs(d["volume_mm3"]),
        )
    used_points = np.flatnonzero(np.bincount(keep_faces.ravel(), minlength=points.shape[0]))
    if used_points.size == points.shape[0]:
        return np.asarray(points), keep_faces, dropped
    remap = np.full(points.shape[0], -1, dtype=np.int64)
    remap[used_points] = np.arange(used_points.size)
    return np.asarray(points)[used_points], remap[keep_faces], dropped


def mesh_topology(mesh: pv.PolyData, *, thorough: bool = False, components: int | None = None) -> dict:
    """Closedness and manifoldness of a triangle mesh.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A triangle mesh.
    thorough : bool
        Also ask pymeshlab's topological measures (non-manifold vertices,
        genus), which catch what edge counts alone miss.
    components : int, optional
        The connected pieces when already counted (:class:`SurfaceResult`),
        not counted again.

    Returns
    -------
    dict
        ``boundary_edges`` (edges used by one triangle), ``non_manifold_edges``
        (used by more than two), ``components``, ``euler``, ``closed`` and
        ``manifold``; with ``thorough`` also ``non_manifold_vertices`` and
        ``genus`` from pymeshlab.
    """
    faces = triangles_of(mesh)
    # each edge as (smaller, larger) vertex index, by element-wise min and max
    # (a row sort of six million pairs costs five times as much)
    start = faces.T.ravel()
    end = faces[:, [1, 2, 0]].T.ravel()
    key = np.minimum(start, end) * np.int64(max(mesh.n_points, 1)) + np.maximum(start, end)
    key.sort()
    change = np.flatnonzero(np.diff(key)) + 1
    counts = np.diff(np.concatenate([[0], change, [key.size]])) if key.size else np.zeros(0, dtype=np.int64)
    # bincounts, not np.unique: on a million-vertex surface they are ten times faster
    used = np.flatnonzero(np.bincount(faces.ravel(), minlength=mesh.n_points))
    if components is None:
        n_comp, labels = _face_components(mesh.n_points, faces) if faces.size else (0, np.zeros(0, int))
        components = int(np.count_nonzero(np.bincount(labels[used], minlength=n_comp))) if faces.size else 0
    out = {
        "boundary_edges": int(np.count_nonzero(counts == 1)),
        "non_manifold_edges": int(np.count_nonzero(counts > 2)),
        "components": int(components),
        "euler": int(used.size - counts.size + faces.shape[0]),
    }
    out["closed"] = out["boundary_edges"] == 0 and faces.shape[0] > 0
    out["manifold"] = out["non_manifold_edges"] == 0
    if thorough:
        import pymeshlab

        ms = pymeshlab.MeshSet()
        ms.add_mesh(pymeshlab.Mesh(vertex_matrix=np.asarray(mesh.points, float), face_matrix=faces.astype(np.int32)))
        measures = ms.get_topological_measures()
        out["non_manifold_vertices"] = int(measures["non_two_manifold_vertices"])
        out["genus"] = int(measures["genus"]) if measures.get("genus", -1) is not None else -1
        out["boundary_edges"] = max(out["boundary_edges"], int(measures["boundary_edges"]))
        out["closed"] = out["closed"] and int(measures["boundary_edges"]) == 0
        out["manifold"] = out["manifold"] and bool(measures["is_mesh_two_manifold"])
    return out


def sample_surface(mesh: pv.PolyData, n: int, *, seed: int = 0) -> np.ndarray:
    """``n`` points spread uniformly by area over a triangle mesh, ``(n, 3)``.

    Deterministic for a given ``seed``; used to measure distances between
    surfaces whose vertices are unevenly spaced (marching-cubes vertices
    crowd on the slices, decimated triangles are large).
    """
    faces = triangles_of(mesh)
    p = np.asarray(mesh.points, dtype=float)
    a, b, c = p[faces[:, 0]], p[faces[:, 1]], p[faces[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    if faces.shape[0] == 0 or area.sum() <= 0:
        raise MuscleBenchError("cannot sample a surface with no area")
    rng = np.random.default_rng(seed)
    tri = rng.choice(faces.shape[0], size=n, p=area / area.sum())
    r1 = np.sqrt(rng.random(n))[:, None]
    r2 = rng.random(n)[:, None]
    return (1.0 - r1) * a[tri] + r1 * (1.0 - r2) * b[tri] + r1 * r2 * c[tri]


class SurfaceDistance:
    """Exact distances from points to a triangle mesh.

    VTK's implicit poly-data distance builds a cell locator on the mesh once
    and then finds, for a whole array of points in one compiled loop, the
    closest point on the closest triangle; measuring the same mesh again
    costs no new locator (the decimation search measures every trial
    against the smoothed mesh).

    Parameters
    ----------
    mesh : pyvista.PolyData
        The triangle mesh measured against.
    """

    def __init__(self, mesh: pv.PolyData):
        from vtkmodules.vtkFiltersCore import vtkImplicitPolyDataDistance

        if triangles_of(mesh).shape[0] == 0:
            raise MuscleBenchError("cannot measure distances to a mesh with no triangles")
        self._mesh = mesh
        self._implicit = vtkImplicitPolyDataDistance()
        self._implicit.SetInput(mesh)

    def closest(self, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest points on the mesh and their distances: ``(N, 3)``, ``(N,)``."""
        q = np.asarray(points, dtype=float).reshape(-1, 3)
        if q.shape[0] == 0:
            return np.zeros((0, 3)), np.zeros(0)
        _, cp = self._mesh.find_closest_cell(q, return_closest_point=True)
        cp = np.asarray(cp, dtype=float).reshape(-1, 3)
        return cp, np.linalg.norm(cp - q, axis=1)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Distances ``(N,)`` from ``points`` to the mesh."""
        from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
        from vtkmodules.vtkCommonCore import vtkDoubleArray

        q = np.ascontiguousarray(np.asarray(points, dtype=float).reshape(-1, 3))
        if q.shape[0] == 0:
            return np.zeros(0)
        out = vtkDoubleArray()
        self._implicit.FunctionValue(numpy_to_vtk(q, deep=True), out)
        return np.abs(vtk_to_numpy(out)).astype(float)


def surface_distances(
    mesh: pv.PolyData, reference: pv.PolyData, *, samples: int = 50_000, seed: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """Distances both ways between two surfaces.

    Returns
    -------
    to_reference : (samples + N_mesh,) ndarray
        From area samples and vertices of ``mesh`` to ``reference``.
    to_mesh : (samples + N_reference,) ndarray
        From area samples and vertices of ``reference`` to ``mesh``.
    """
    a = np.vstack([sample_surface(mesh, samples, seed=seed), mesh.points])
    b = np.vstack([sample_surface(reference, samples, seed=seed + 1), reference.points])
    return SurfaceDistance(reference)(a), SurfaceDistance(mesh)(b)
