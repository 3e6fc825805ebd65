"""A triangle mesh's measures: volume, topology, components, area samples and
distances to it; shared by extraction, smoothing, decimation and evaluation.
"""

from __future__ import annotations

from typing import cast

import numpy as np
import pyvista as pv
from scipy import sparse
from scipy.sparse import csgraph

from pipeline.errors import MuscleBenchError

#: Meshes with more triangles than this take the large-mesh paths: extraction
#: skips a merge that cannot merge anything, and the reconstruction first
#: reduces them in one quadric run (:func:`pipeline.surface.decimation.prereduce`).
LARGE_MESH_TRIANGLES = 600_000


def polydata(points: np.ndarray, faces: np.ndarray) -> pv.PolyData:
    """A pyvista triangle mesh from ``(N, 3)`` points and ``(M, 3)`` faces."""
    return pv.PolyData.from_regular_faces(np.asarray(points, dtype=float), np.asarray(faces, dtype=int))


def triangles_of(mesh: pv.PolyData) -> np.ndarray:
    """The ``(M, 3)`` vertex indices of a triangle mesh's faces."""
    if mesh.faces.size == 0:
        return np.zeros((0, 3), dtype=np.int64)
    try:
        faces = mesh.regular_faces
    except ValueError:  # faces of mixed sizes
        faces = np.zeros((0, 0), dtype=int)
    if faces.ndim != 2 or faces.shape[1] != 3:
        raise MuscleBenchError("mesh must hold triangles only (triangulate it first)")
    return np.asarray(faces, dtype=np.int64)


def signed_volume(points: np.ndarray, faces: np.ndarray) -> float:
    """Enclosed volume by the divergence theorem, positive for outward normals."""
    return float(face_signed_volumes(points, faces).sum())


def face_signed_volumes(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Each triangle's signed tetrahedron volume with the origin, ``(M,)``.

    The triple product is written out on coordinate columns rather than
    gathering ``(M, 3)`` corners for ``np.cross``, and runs on blocks of
    :data:`FACE_BLOCK` triangles, whose temporaries stay in the cache and
    the allocator's pool.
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


def face_components(n_points: int, faces: np.ndarray) -> tuple[int, np.ndarray]:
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
    n, labels = components if components is not None else face_components(points.shape[0], faces)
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
    # (cheaper than sorting each row)
    start = faces.T.ravel()
    end = faces[:, [1, 2, 0]].T.ravel()
    key = np.minimum(start, end) * np.int64(max(mesh.n_points, 1)) + np.maximum(start, end)
    key.sort()
    change = np.flatnonzero(np.diff(key)) + 1
    counts = np.diff(np.concatenate([[0], change, [key.size]])) if key.size else np.zeros(0, dtype=np.int64)
    # bincounts rather than np.unique: no sort of every vertex index
    used = np.flatnonzero(np.bincount(faces.ravel(), minlength=mesh.n_points))
    if components is None:
        n_comp, labels = face_components(mesh.n_points, faces) if faces.size else (0, np.zeros(0, int))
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
        found = cast(tuple, self._mesh.find_closest_cell(q, return_closest_point=True))
        cp = found[1]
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
