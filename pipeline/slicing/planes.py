"""Slicing a muscle surface with planes perpendicular to its line of action
(thesis section 3.3).

A plane cuts a closed triangle mesh; as in the thesis, every crossed triangle
gives two points, where the plane crosses its two edges that leave the odd
vertex. The points of edges shared by two triangles are merged, so the
segments join into closed loops. Per slice we keep the loop the line of action
passes through, its mean (the *offset*), the area-weighted centroid of its
tessellation (the *centroid*, a point on the line of action), its area and the
plane's matrix in the ``.points`` convention.

:func:`pipeline.slicing.auto.auto_slice` places N such planes at equal arc
length along a smoothed centreline (:mod:`pipeline.slicing.centreline`);
:func:`pipeline.slicing.tendon.tendon_fractions` measures how much of each
cross-section is tendon in a study's label volumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pyvista as pv
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order
from skimage.measure import points_in_poly

from pipeline.errors import MuscleBenchError
from pipeline.geometry import loop_moments
from pipeline.io.points import Plane

__all__ = [
    "MeshSlice",
    "Surface",
    "check_slice_order",
    "check_surface",
    "line_of_action",
    "plane_frame",
    "prepare_surface",
    "slice_mesh",
]


# ---------------------------------------------------------------------------
# The mesh, checked once


@dataclass(frozen=True)
class Surface:
    """A closed, consistently oriented triangle mesh ready to be cut.

    ``face_edges[f, k]`` is the index in ``edges`` of the directed edge from
    corner ``k`` to corner ``k + 1`` of face ``f``.
    """

    points: np.ndarray
    faces: np.ndarray
    edges: np.ndarray
    face_edges: np.ndarray
    volume_mm3: float
    scale_mm: float


def prepare_surface(mesh: pv.PolyData, *, reoriented: bool = False) -> Surface:
    """Check that ``mesh`` is a closed triangle surface with volume and index
    its edges; duplicate points (as in STL files) are merged first and
    triangles facing against their neighbours are turned (once) by VTK."""
    if not isinstance(mesh, pv.DataSet):
        raise MuscleBenchError(f"slicing: expected a pyvista.PolyData mesh, got {type(mesh).__name__}")
    if not isinstance(mesh, pv.PolyData):
        mesh = mesh.extract_surface()
    if mesh.n_points == 0 or mesh.n_faces == 0:
        raise MuscleBenchError(f"slicing: expected a mesh with triangles, got {mesh.n_points} points and no faces")
    if not mesh.is_all_triangles:
        mesh = mesh.triangulate()
    raw = np.asarray(mesh.points, float)
    if not np.all(np.isfinite(raw)):
        raise MuscleBenchError(
            f"slicing: expected finite mesh points, got {int((~np.isfinite(raw)).any(1).sum())} with NaN or infinity"
        )
    points, inverse = np.unique(raw, axis=0, return_inverse=True)
    faces = inverse.reshape(-1)[np.asarray(mesh.regular_faces, np.int64)]
    faces = faces[(faces[:, 0] != faces[:, 1]) & (faces[:, 1] != faces[:, 2]) & (faces[:, 2] != faces[:, 0])]
    if len(faces) < 4:
        raise MuscleBenchError(f"slicing: expected a closed mesh (at least 4 triangles), got {len(faces)}")
    directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
    lo, hi = directed.min(axis=1), directed.max(axis=1)
    key = lo * len(points) + hi
    unique_keys, edge_of, counts = np.unique(key, return_inverse=True, return_counts=True)
    if np.any(counts == 1):
        bad = np.flatnonzero(counts == 1)
        a, b = divmod(int(unique_keys[bad[0]]), len(points))
        raise MuscleBenchError(
            f"slicing: expected a closed mesh, got an open one with {len(bad)} boundary edges "
            f"(e.g. between {points[a].round(3).tolist()} and {points[b].round(3).tolist()})"
        )
    if np.any(counts > 2):
        raise MuscleBenchError(
            f"slicing: expected a manifold mesh, got {int((counts > 2).sum())} edges shared by more than two triangles"
        )
    forward = np.bincount(edge_of, weights=(directed[:, 0] < directed[:, 1]), minlength=len(unique_keys))
    if np.any(forward != 1) and not reoriented:
        oriented = pv.PolyData.from_regular_faces(points, faces).compute_normals(
            consistent_normals=True, auto_orient_normals=True, split_vertices=False, point_normals=False
        )
        return prepare_surface(oriented, reoriented=True)
    if np.any(forward != 1):
        raise MuscleBenchError(
            f"slicing: expected consistently oriented triangles, got {int((forward != 1).sum())} edges "
            "traversed twice in the same direction (fix the mesh's normals first)"
        )
    a, b, c = (points[faces[:, k]] for k in range(3))
    volume = float(np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6.0)
    scale = float(np.linalg.norm(points.max(axis=0) - points.min(axis=0)))
    if abs(volume) <= 1e-9 * scale**3 or scale == 0.0:
        raise MuscleBenchError(f"slicing: expected a mesh that encloses a volume, got {volume:.3g} mm^3")
    if volume < 0:
        faces = faces[:, ::-1]
        directed = faces[:, [0, 1, 1, 2, 2, 0]].reshape(-1, 2)
        key = directed.min(axis=1) * len(points) + directed.max(axis=1)
        edge_of = np.searchsorted(unique_keys, key)
    edges = np.column_stack(divmod(unique_keys, len(points)))
    return Surface(points, faces, edges, edge_of.reshape(-1, 3), abs(volume), scale)


# ---------------------------------------------------------------------------
# One plane


@dataclass(frozen=True)
class MeshSlice:
    """Where one plane crosses a closed mesh.

    Attributes
    ----------
    points : (N, 3) ndarray
        The chosen loop, ordered counter-clockwise seen from the tip of the
        normal, without a closing repeat.
    offset : (3,) ndarray
        Mean of ``points``.
    centroid : (3,) ndarray
        Area-weighted mean of the centroids of the loop's fan tessellation
        about the offset: the slice's point on the line of action.
    area_mm2 : float
        Area enclosed by the loop.
    origin, normal : (3,) ndarray
        The cutting plane (``normal`` of unit length).
    matrix : (4, 4) ndarray
        The plane's transform (see :func:`plane_frame`).
    loop_areas_mm2 : tuple of float
        Signed areas of every loop the plane cut (negative: a hole).
    warnings : tuple of str
        Why the chosen loop may not be what the user meant.
    """

    points: np.ndarray
    offset: np.ndarray
    centroid: np.ndarray
    area_mm2: float
    origin: np.ndarray
    normal: np.ndarray
    matrix: np.ndarray
    loop_areas_mm2: tuple[float, ...]
    warnings: tuple[str, ...] = ()

    @property
    def n_loops(self) -> int:
        """How many closed loops the plane cut from the mesh."""
        return len(self.loop_areas_mm2)

    def to_plane(self, tendon: float = 0.0) -> Plane:
        """This slice as a ``.points`` plane with the given tendon fraction."""
        if not (math.isfinite(tendon) and 0.0 <= tendon <= 1.0):
            raise MuscleBenchError(f"slice: expected a tendon fraction between 0 and 1, got {tendon}")
        return Plane(
            points=self.points.copy(),
            offset=self.offset.copy(),
            matrix=self.matrix.copy(),
            centroid=self.centroid.copy(),
            tendon=float(tendon),
        )


def check_surface(mesh: pv.PolyData) -> None:
    """Raise :class:`MuscleBenchError` when ``mesh`` cannot be sliced: not a
    closed, manifold, consistently orientable triangle surface with volume,
    or with NaN points. The same checks :func:`slice_mesh` makes."""
    prepare_surface(mesh)


def unit_vector(vector, what: str) -> np.ndarray:
    v = np.asarray(vector, float).reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise MuscleBenchError(f"slicing: expected a finite 3-vector for {what}, got {np.asarray(vector).tolist()}")
    norm = np.linalg.norm(v)
    if norm == 0.0:
        raise MuscleBenchError(f"slicing: expected a non-zero {what}, got {v.tolist()}")
    return v / norm


def plane_frame(normal, *, size: float = 1.0, in_plane_axis=None) -> np.ndarray:
    """The 4x4 matrix of a slicing plane in the ``.points`` convention.

    Row-vector convention of SGI GL: row 0 (``u``) and row 1 (``v``) span the
    plane, row 2 is the unit normal ``n``, with ``u x v = n``; all three are
    scaled by ``size`` (the plane widget's size). The last row and the last
    column are 0 0 0 1: the plane's translation is stored apart, as the offset.
    A point ``(a, b)`` of the plane is ``offset + (a, b, 0) @ matrix[:3, :3] / size``.

    Parameters
    ----------
    normal : (3,) array_like
        The plane's normal (any length but zero).
    size : float, keyword-only
        Scale of the three rows, > 0.
    in_plane_axis : (3,) array_like, optional, keyword-only
        A direction whose projection on the plane becomes ``u`` (used to carry
        one frame along a muscle); default the world axis least aligned
        with the normal.
    """
    n = unit_vector(normal, "the plane normal")
    if not (math.isfinite(size) and size > 0):
        raise MuscleBenchError(f"slicing: expected a plane size > 0, got {size}")
    hint = None if in_plane_axis is None else unit_vector(in_plane_axis, "the in-plane axis")
    if hint is None or np.linalg.norm(hint - (hint @ n) * n) < 1e-6:
        hint = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = hint - (hint @ n) * n
    u /= np.linalg.norm(u)
    matrix = np.eye(4)
    matrix[:3, :3] = np.stack([u, np.cross(n, u), n]) * size
    return matrix


def plane_loops(surface: Surface, origin: np.ndarray, normal: np.ndarray) -> list[np.ndarray]:
    """Every closed loop where the plane crosses the mesh, as (N, 3) arrays.

    A vertex exactly on the plane counts as being on its positive side, so
    each crossed triangle has exactly one edge entering and one leaving the
    positive side; joining each triangle's leaving edge to its entering edge
    chains the crossing edges into directed cycles.
    """
    d = (surface.points - origin) @ normal
    side = d >= 0.0
    corner = side[surface.faces]
    crossed = np.flatnonzero(corner.any(axis=1) & ~corner.all(axis=1))
    if len(crossed) == 0:
        return []
    tail = corner[crossed]
    head = np.roll(tail, -1, axis=1)
    ids = surface.face_edges[crossed]
    leaving = ids[tail & ~head]
    entering = ids[~tail & head]
    nodes, compact = np.unique(np.concatenate([leaving, entering]), return_inverse=True)
    src, dst = compact[: len(crossed)], compact[len(crossed) :]
    a, b = surface.edges[nodes, 0], surface.edges[nodes, 1]
    t = d[a] / (d[a] - d[b])
    xyz = surface.points[a] + t[:, None] * (surface.points[b] - surface.points[a])
    graph = csr_matrix((np.ones(len(src)), (src, dst)), shape=(len(nodes), len(nodes)))
    n_loops, labels = connected_components(graph, directed=True, connection="weak")
    firsts = np.unique(labels, return_index=True)[1]
    return [xyz[depth_first_order(graph, int(start), directed=True, return_predecessors=False)] for start in firsts]


def _drop_repeats(loop: np.ndarray, eps: float) -> np.ndarray:
    """Remove points equal (within ``eps``) to their predecessor around the loop."""
    step = np.linalg.norm(loop - np.roll(loop, 1, axis=0), axis=1)
    keep = step > eps
    return loop[keep] if keep.any() else loop[:1]


def cut_plane(
    surface: Surface,
    origin: np.ndarray,
    normal: np.ndarray,
    *,
    line_point: np.ndarray | None,
    size: float,
    in_plane_axis: np.ndarray | None,
) -> MeshSlice:
    where = f"plane through {np.round(origin, 3).tolist()} with normal {np.round(normal, 4).tolist()}"
    loops = plane_loops(surface, origin, normal)
    if not loops:
        d = (surface.points - origin) @ normal
        raise MuscleBenchError(
            f"slicing: the {where} does not cut the mesh (signed distances of its points "
            f"from {d.min():.3f} to {d.max():.3f} mm)"
        )
    eps = 1e-9 * surface.scale_mm
    loops = [_drop_repeats(loop, eps) for loop in loops]
    fans = [loop_moments(loop, normal) for loop in loops]
    signed = np.array([f[0] for f in fans])
    if np.all(np.abs(signed) <= 1e-12 * surface.scale_mm**2) or all(len(loop) < 3 for loop in loops):
        raise MuscleBenchError(f"slicing: the {where} only touches the mesh at a point or an edge (zero-area slice)")
    warnings: list[str] = []
    chosen = int(np.argmax(np.abs(signed)))
    if line_point is not None:
        frame = plane_frame(normal)[:3, :3]
        lp = (line_point - origin) @ frame[:2].T
        inside = [
            i
            for i, loop in enumerate(loops)
            if len(loop) >= 3 and points_in_poly(lp[None, :], (loop - origin) @ frame[:2].T)[0]
        ]
        if inside:
            # a loop turning against the largest one is a hole through the
            # section: a line passing through a hole lies in the loop around it
            solid = [i for i in inside if np.sign(signed[i]) == np.sign(signed[chosen])] or inside
            chosen = min(solid, key=lambda i: abs(signed[i]))
        elif len(loops) > 1:
            warnings.append(f"the line of action passes through none of the {len(loops)} loops; kept the largest")
    if len(loops) > 1:
        warnings.append(
            f"the plane cut {len(loops)} loops (areas {', '.join(f'{abs(s):.2f}' for s in signed)} mm^2); "
            f"kept loop {chosen} of {abs(signed[chosen]):.2f} mm^2"
        )
    area, centroid, offset = fans[chosen]
    points = loops[chosen] if area > 0 else loops[chosen][::-1]
    return MeshSlice(
        points=points,
        offset=offset,
        centroid=centroid,
        area_mm2=abs(area),
        origin=origin,
        normal=normal,
        matrix=plane_frame(normal, size=size, in_plane_axis=in_plane_axis),
        loop_areas_mm2=tuple(float(s) for s in signed),
        warnings=tuple(warnings),
    )


def slice_mesh(
    mesh: pv.PolyData, origin, normal, *, line_point=None, size: float = 1.0, in_plane_axis=None
) -> MeshSlice:
    """Cut a closed triangle mesh with a plane (thesis section 3.3).

    Each triangle with one vertex on the other side of the plane gives the two
    points where the plane crosses the edges leaving that vertex; points of
    shared edges are merged, so they join into closed loops. When the plane
    cuts several loops, the one the line of action passes through is kept,
    else the largest, and the result carries a warning.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A closed, manifold, consistently oriented surface in mm (polygons are
        triangulated, duplicate points merged).
    origin, normal : (3,) array_like
        A point of the plane and its normal (any length but zero).
    line_point : (3,) array_like, optional, keyword-only
        A point of the line of action; the loop that contains its projection
        on the plane is kept (the innermost if nested; a hole through the
        section, a loop turning against the largest, is never kept: a line
        through a hole keeps the loop around it, and the slice is that loop
        filled, as a ``.points`` plane holds one loop).
    size : float, keyword-only
        Scale of the matrix rows (the plane widget's size), default 1.
    in_plane_axis : (3,) array_like, optional, keyword-only
        Direction of the matrix's first row (see :func:`plane_frame`).

    Returns
    -------
    MeshSlice
        Use ``.to_plane(tendon)`` for a ``.points`` plane.

    Raises
    ------
    MuscleBenchError
        An open, non-manifold or zero-volume mesh, NaN, a zero normal, a plane
        that misses the mesh or only touches it at a point or an edge.

    Examples
    --------
    >>> import pyvista as pv
    >>> s = slice_mesh(pv.Sphere(radius=1.0, theta_resolution=64, phi_resolution=64), (0, 0, 0), (0, 0, 1))
    >>> round(s.area_mm2, 2)
    3.14
    """
    surface = prepare_surface(mesh)
    o = np.asarray(origin, float).reshape(-1)
    if o.shape != (3,) or not np.all(np.isfinite(o)):
        raise MuscleBenchError(
            f"slicing: expected a finite 3-vector for the plane origin, got {np.asarray(origin).tolist()}"
        )
    lp = None
    if line_point is not None:
        lp = np.asarray(line_point, float).reshape(-1)
        if lp.shape != (3,) or not np.all(np.isfinite(lp)):
            raise MuscleBenchError(
                f"slicing: expected a finite 3-vector for the line point, got {np.asarray(line_point).tolist()}"
            )
    return cut_plane(
        surface, o, unit_vector(normal, "the plane normal"), line_point=lp, size=size, in_plane_axis=in_plane_axis
    )


# ---------------------------------------------------------------------------
# Line of action


def line_of_action(planes, *, origin="first") -> np.ndarray:
    """The line of action: the polyline through the slices' centroids, origin
    to insertion.

    Parameters
    ----------
    planes : sequence of Plane or MeshSlice
        Anything with a ``centroid``; at least 2.
    origin : {"first", "superior", "inferior"} or (3,) array_like, keyword-only
        Which end is the origin: the planes' own order (``.points`` files run
        origin to insertion), the end with the larger z (superior), the one
        with the smaller z, or the end nearer to a given point.

    Returns
    -------
    (P, 3) ndarray
    """
    centroids = np.array([np.asarray(p.centroid, float) for p in planes]).reshape(-1, 3)
    if len(centroids) < 2:
        raise MuscleBenchError(f"line of action: expected at least 2 planes, got {len(centroids)}")
    if not np.all(np.isfinite(centroids)):
        raise MuscleBenchError("line of action: expected finite centroids, got NaN or infinity")
    if isinstance(origin, str):
        if origin not in ("first", "superior", "inferior"):
            raise MuscleBenchError(f"line of action: expected origin 'first', 'superior' or 'inferior', got {origin!r}")
        flip = (origin == "superior" and centroids[-1, 2] > centroids[0, 2]) or (
            origin == "inferior" and centroids[-1, 2] < centroids[0, 2]
        )
    else:
        point = np.asarray(origin, float).reshape(-1)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise MuscleBenchError(f"line of action: expected an origin point (x, y, z), got {origin!r}")
        flip = np.linalg.norm(centroids[-1] - point) < np.linalg.norm(centroids[0] - point)
    return centroids[::-1].copy() if flip else centroids


def check_slice_order(slices, *, names: str = "planes") -> None:
    """Check that consecutive slices do not cross each other inside the muscle.

    Every point of slice ``i`` must lie behind plane ``i + 1`` and every point
    of slice ``i + 1`` in front of plane ``i`` (along the planes' normals);
    otherwise the planes meet inside a cross-section (too close, or too tilted
    for the muscle's bend) and the volume between them folds over.

    Raises
    ------
    MuscleBenchError
        Naming the first pair that crosses.
    """
    for i in range(len(slices) - 1):
        a, b = slices[i], slices[i + 1]
        behind = (a.points - b.origin) @ b.normal
        ahead = (b.points - a.origin) @ a.normal
        if behind.max() >= 0.0 or ahead.min() <= 0.0:
            raise MuscleBenchError(
                f"slicing: {names} {i} and {i + 1} cross inside the muscle (they are "
                f"{np.linalg.norm(b.origin - a.origin):.2f} mm apart and "
                f"{math.degrees(math.acos(min(1.0, float(a.normal @ b.normal)))):.1f} deg apart): "
                "use fewer planes or move them"
            )
