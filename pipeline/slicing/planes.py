"""Slicing a muscle surface with planes perpendicular to its line of action
(thesis section 3.3, SPEC section 5, issue 6).

A plane cuts a closed triangle mesh; as in the thesis, every crossed triangle
gives two points, where the plane crosses its two edges that leave the odd
vertex. The points of edges shared by two triangles are merged, so the
segments join into closed loops. Per slice we keep the loop the line of action
passes through, its mean (the *offset*), the area-weighted centroid of its
tessellation (the *centroid*, a point on the line of action), its area and the
plane's matrix in the ``.points`` convention.

:func:`auto_slice` places N such planes at equal arc length along a smoothed
centreline and refines it from their centroids until they stop moving;
:func:`tendon_fractions` measures how much of each cross-section is tendon in
a study's label volumes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import pyvista as pv
from scipy.interpolate import BSpline
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, depth_first_order
from skimage.measure import points_in_poly

from pipeline.errors import MuscleBenchError
from pipeline.io.points import Plane, PointsMuscle
from pipeline.slicing.axis import principal_axis

__all__ = [
    "AutoSliceParams",
    "AutoSliceResult",
    "MeshSlice",
    "auto_slice",
    "check_slice_order",
    "line_of_action",
    "plane_frame",
    "slice_mesh",
    "tendon_fractions",
]


# ---------------------------------------------------------------------------
# The mesh, checked once


@dataclass(frozen=True)
class _Surface:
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


def _prepare(mesh: pv.PolyData, *, reoriented: bool = False) -> _Surface:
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
        return _prepare(oriented, reoriented=True)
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
    return _Surface(points, faces, edges, edge_of.reshape(-1, 3), abs(volume), scale)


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
    _prepare(mesh)


def _unit(vector, what: str) -> np.ndarray:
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
    n = _unit(normal, "the plane normal")
    if not (math.isfinite(size) and size > 0):
        raise MuscleBenchError(f"slicing: expected a plane size > 0, got {size}")
    hint = None if in_plane_axis is None else _unit(in_plane_axis, "the in-plane axis")
    if hint is None or np.linalg.norm(hint - (hint @ n) * n) < 1e-6:
        hint = np.eye(3)[int(np.argmin(np.abs(n)))]
    u = hint - (hint @ n) * n
    u /= np.linalg.norm(u)
    matrix = np.eye(4)
    matrix[:3, :3] = np.stack([u, np.cross(n, u), n]) * size
    return matrix


def _loops(surface: _Surface, origin: np.ndarray, normal: np.ndarray) -> list[np.ndarray]:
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


def _fan(loop: np.ndarray, normal: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Signed area (about ``normal``), tessellation centroid and offset of a loop."""
    offset = loop.mean(axis=0)
    rel = loop - offset
    nxt = np.roll(rel, -1, axis=0)
    areas = 0.5 * np.cross(rel, nxt) @ normal
    total = float(areas.sum())
    if total == 0.0:
        return 0.0, offset, offset
    centroid = offset + (areas[:, None] * (rel + nxt)).sum(axis=0) / (3.0 * total)
    return total, centroid, offset


def _cut(
    surface: _Surface,
    origin: np.ndarray,
    normal: np.ndarray,
    *,
    line_point: np.ndarray | None,
    size: float,
    in_plane_axis: np.ndarray | None,
) -> MeshSlice:
    where = f"plane through {np.round(origin, 3).tolist()} with normal {np.round(normal, 4).tolist()}"
    loops = _loops(surface, origin, normal)
    if not loops:
        d = (surface.points - origin) @ normal
        raise MuscleBenchError(
            f"slicing: the {where} does not cut the mesh (signed distances of its points "
            f"from {d.min():.3f} to {d.max():.3f} mm)"
        )
    eps = 1e-9 * surface.scale_mm
    loops = [_drop_repeats(loop, eps) for loop in loops]
    fans = [_fan(loop, normal) for loop in loops]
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
            chosen = min(inside, key=lambda i: abs(signed[i]))
        else:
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
        on the plane is kept (the innermost if nested).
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
    surface = _prepare(mesh)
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
    return _cut(surface, o, _unit(normal, "the plane normal"), line_point=lp, size=size, in_plane_axis=in_plane_axis)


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


# ---------------------------------------------------------------------------
# Automatic slicing


@dataclass(frozen=True)
class AutoSliceParams:
    """Options of :func:`auto_slice`, checked on creation.

    Attributes
    ----------
    n_planes : int
        Number of planes, >= 2.
    origin : {"superior", "inferior"}
        Which end comes first (the origin): the one with the larger z
        (superior, the default) or the smaller.
    tol_mm : float
        Refinement stops when no centroid moves more than this, > 0.
    max_iter : int
        At most this many refinements, >= 1.
    size : float
        Scale of the plane matrices, > 0.
    degree : int
        Degree of the polynomial (in chord length) that smooths the first
        centreline, through slab centroids of the surface, 1 to 9.
    end_inset : float
        Distance of the end planes from the tips, as a fraction of the
        tip-to-tip length, in (0, 0.25). The default, 5%, keeps them "just
        inside the tips" where a cross-section still means something: a
        spindle's area vanishes at its tip like a power of the distance, so
        closer in the area of a slice changes by tens of percent for a
        degree of tilt or a millimetre of shift, while the volume left out
        beyond both end planes stays under about 1.5% (phantom, seed 0).
        A blunt end keeps its plane nearer (see ``end_volume``).
    end_volume : float
        At most this fraction of the volume is left beyond each end plane,
        in (0, 0.25): where ``end_inset`` would leave more (a blunt end,
        whose section is still large near its tip), the end plane moves
        towards the tip until it leaves this much (the volume beyond is the
        integral of the surface's cross-sections between the plane and the
        tip). The model built from the planes ends at the end planes, so this
        bounds the volume it loses there: the phantom's deltoid left 2.7% of
        its volume beyond its broad superior end plane (model volume -3.2%),
        1.0% with the default (-1.6%); the spindles' planes stay put.
    smoothing : float
        Weight of the bending penalty of the refined centreline, >= 0
        (see :func:`auto_slice`); larger is straighter. Bending is penalised
        by the tilt it gives the planes across each section (``r^2`` times
        the curvature, ``r`` the section radius but not less than the
        muscle's area-weighted mean one, so thin tips bend no more easily
        than the body), so with the default the centroids of a 5 mm tube
        bent through 90 degrees on a 40 mm radius lie within 0.01 mm of its
        arc (the planes next to its ends tilt by 5 to 8 degrees, the end
        planes in its round tips by 10), while a wide muscle's centreline does not
        follow the sideways steps of its centroids where a neighbour or a
        bone clips it (they tilted planes by up to 20 degrees and made wide
        neighbouring planes cross).
    axis_weight : float
        With an ``axis`` given to :func:`auto_slice`, the weight of the
        penalty on the centreline's local tilt away from the muscle's
        overall direction in the stack (``r^2`` times the squared sine of the
        tilt, against the centroids' misfit), >= 0. That direction is the
        area-weighted line through the centroids of the surface's sections
        across the axis, which are fixed planes; the refined centreline's
        area-weighted mean tangent is held parallel to it. A muscle wider
        than about a third of its length has no stable perpendicular: tilted
        planes reach towards its belly on one side and its tip on the other,
        so their centroids slide the way that tilts the refitted line
        further (the phantom's deltoid turned from the vertical to 78
        degrees in four passes, the brachialis settled at 22 degrees); the
        mean-tangent condition stops that turn. Pulled towards the axis
        itself instead, the deltoid, whose line is 7.9 degrees off the
        vertical, settled 3.5 to 5.3 degrees off its line (area errors +3.5%
        to -2.0%); held to the direction alone with this weight 0 it settled,
        but with the weight 0 the phantom's triceps medial's planes
        follow its centroids at its thin origin 6 degrees further (-3.5%).
        When some plane across the axis cuts the surface in two or more
        pieces (a muscle bending back along the axis) there is no such
        direction: the penalty then pulls towards the axis itself, without
        the mean-tangent condition, and the result carries a warning.
    """

    n_planes: int
    origin: str = "superior"
    tol_mm: float = 0.1
    max_iter: int = 20
    size: float = 1.0
    degree: int = 4
    end_inset: float = 0.05
    end_volume: float = 0.01
    smoothing: float = 3.0
    axis_weight: float = 1.0

    def __post_init__(self):
        checks = [
            (isinstance(self.n_planes, (int, np.integer)) and self.n_planes >= 2, "n_planes >= 2", self.n_planes),
            (self.origin in ("superior", "inferior"), "origin 'superior' or 'inferior'", self.origin),
            (math.isfinite(self.tol_mm) and self.tol_mm > 0, "tol_mm > 0", self.tol_mm),
            (isinstance(self.max_iter, (int, np.integer)) and self.max_iter >= 1, "max_iter >= 1", self.max_iter),
            (math.isfinite(self.size) and self.size > 0, "size > 0", self.size),
            (isinstance(self.degree, (int, np.integer)) and 1 <= self.degree <= 9, "degree from 1 to 9", self.degree),
            (math.isfinite(self.end_inset) and 0 < self.end_inset < 0.25, "end_inset in (0, 0.25)", self.end_inset),
            (math.isfinite(self.end_volume) and 0 < self.end_volume < 0.25, "end_volume in (0, 0.25)", self.end_volume),
            (math.isfinite(self.smoothing) and self.smoothing >= 0, "smoothing >= 0", self.smoothing),
            (math.isfinite(self.axis_weight) and self.axis_weight >= 0, "axis_weight >= 0", self.axis_weight),
        ]
        for ok, expected, got in checks:
            if not ok:
                raise MuscleBenchError(f"auto-slice: expected {expected}, got {got!r}")


@dataclass(frozen=True)
class AutoSliceResult:
    """The planes :func:`auto_slice` placed.

    Attributes
    ----------
    slices : list of MeshSlice
        Origin to insertion.
    iterations : int
        Refinements made.
    history : list of dict
        Per refinement: ``iteration``, ``max_move_mm`` (the largest move of
        a plane inside its cross-section: the shift of its origin plus the
        section's radius times the change of its unit normal), ``length_mm``
        (tip to tip along the centreline).
    converged : bool
        Whether the last move was under the tolerance.
    centreline : (M, 3) ndarray
        The final smoothed centreline, tip to tip, origin first.
    """

    slices: list[MeshSlice]
    iterations: int
    history: list[dict]
    converged: bool
    centreline: np.ndarray
    warnings: tuple[str, ...] = field(default=())

    @property
    def planes(self) -> list[Plane]:
        """The slices as ``.points`` planes (tendon 0)."""
        return [s.to_plane() for s in self.slices]

    @property
    def line_of_action(self) -> np.ndarray:
        """(P, 3) centroids, origin to insertion."""
        return line_of_action(self.slices)

    def to_muscle(self, name: str, tendon=None) -> PointsMuscle:
        """A :class:`PointsMuscle` of these slices, with per-plane tendon
        fractions (default all 0)."""
        t = np.zeros(len(self.slices)) if tendon is None else np.asarray(tendon, float).reshape(-1)
        if len(t) != len(self.slices):
            raise MuscleBenchError(f"auto-slice: expected {len(self.slices)} tendon values, got {len(t)}")
        return PointsMuscle(name=name, planes=[s.to_plane(float(v)) for s, v in zip(self.slices, t)])


_DENSE = 512
#: The centreline is refitted to the centroids of at least this many planes per
#: refinement (the N planes themselves when there are more).
_SAMPLES = 24
#: Cross-sections between a tip and its default end plane that measure the volume beyond it.
_END_STEPS = 16


class _Centreline:
    """A smooth curve sampled densely (``core``) and extended straight beyond
    both ends along its end tangents, far enough to reach the mesh's tips."""

    def __init__(self, core: np.ndarray, tangent: np.ndarray, extension: float):
        tangent = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
        reach = extension * float(np.linalg.norm(np.diff(core, axis=0), axis=1).sum())
        steps = np.linspace(1.0, 0.0, _DENSE // 4, endpoint=False)[:, None] * reach
        before = core[0] - steps * tangent[0]
        after = core[-1] + steps[::-1] * tangent[-1]
        self.points = np.vstack([before, core, after])
        self.tangents = np.vstack(
            [np.repeat(tangent[:1], len(before), 0), tangent, np.repeat(tangent[-1:], len(after), 0)]
        )
        self.arc = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(self.points, axis=0), axis=1))]
        self.core = (len(before), len(before) + len(core) - 1)

    @classmethod
    def polynomial(cls, through: np.ndarray, degree: int, extension: float) -> "_Centreline":
        """Least-squares polynomial of ``degree`` in normalised chord length."""
        chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(through, axis=0), axis=1))]
        u = 2.0 * chord / chord[-1] - 1.0
        coef = np.linalg.lstsq(np.polynomial.legendre.legvander(u, min(degree, len(through) - 1)), through, rcond=None)[
            0
        ]
        ud = np.linspace(-1.0, 1.0, _DENSE)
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
    ) -> "_Centreline":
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
        bend its ends more sharply than its belly could bend (with the local
        radius there, the planes at the phantom's triceps medial's thin
        origin followed its centroids to 15 degrees from its line: -11% area).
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
        sd = np.linspace(0.0, length, _DENSE)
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


def _fit_centreline(fit, vertices: np.ndarray) -> tuple[_Centreline, float, float]:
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


def _initial_points(surface: _Surface, slabs: int, axis: np.ndarray | None) -> np.ndarray:
    """Area-weighted centroids of the surface in slabs across ``axis``,
    by default its principal axis (the direction it is longest in)."""
    f = surface.faces
    a, b, c = (surface.points[f[:, k]] for k in range(3))
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1)
    centre = (a + b + c) / 3.0
    principal = principal_axis(surface.points, f)
    mean = principal.centre
    if axis is None:
        axis = principal.direction
    proj = (centre - mean) @ axis
    edges = np.linspace(proj.min(), proj.max(), slabs + 1)
    which = np.clip(np.searchsorted(edges, proj, side="right") - 1, 0, slabs - 1)
    weight = np.bincount(which, weights=area, minlength=slabs)
    sums = np.stack([np.bincount(which, weights=area * centre[:, k], minlength=slabs) for k in range(3)], axis=1)
    keep = weight > 0
    return sums[keep] / weight[keep, None]


def _transverse_line(surface: _Surface, axis: np.ndarray, levels: int) -> tuple[np.ndarray | None, int]:
    """The overall direction of a muscle cut across ``axis``, as a stack is.

    It is the unit direction (pointing along ``axis``) of the area-weighted
    straight line through the centroids of the surface's whole cross-sections
    across the axis (holes subtracted), on ``levels`` planes spread evenly
    between its extremes along it. These planes are fixed, so unlike the
    sections perpendicular to a refined centreline their centroids do not
    slide when the line tilts.

    Returns
    -------
    direction : (3,) ndarray or None
        None when the muscle does not run along the axis: some plane cuts it
        into two or more pieces (each over 5% of the largest), as across a
        muscle that bends back along the axis, whose sections then mix both
        of its arms.
    split : int
        How many of the planes cut it into two or more such pieces.
    """
    height = surface.points @ axis
    lo, hi = float(height.min()), float(height.max())
    areas, centroids, split = [], [], 0
    for level in lo + (np.arange(levels) + 0.5) / levels * (hi - lo):
        fans = [_fan(loop, axis) for loop in _loops(surface, level * axis, axis) if len(loop) >= 3]
        signed = np.array([f[0] for f in fans])
        if not len(signed) or signed.max() <= 0.0:
            continue
        split += int((signed > 0.05 * signed.max()).sum() > 1)
        areas.append(float(signed.sum()))
        centroids.append((signed[:, None] * np.array([f[1] for f in fans])).sum(axis=0) / signed.sum())
    if split or len(areas) < 2:
        return None, split
    w = np.asarray(areas)
    c = np.asarray(centroids)
    t = c @ axis
    tm, cm = np.average(t, weights=w), np.average(c, axis=0, weights=w)
    slope = (w[:, None] * (t - tm)[:, None] * (c - cm)).sum(axis=0) / float((w * (t - tm) ** 2).sum())
    return slope / np.linalg.norm(slope), 0


def _section_area(surface: _Surface, origin: np.ndarray, normal: np.ndarray) -> float:
    """Area of the surface's whole cross-section by a plane: every loop, holes
    subtracted (0 where the plane misses the surface)."""
    return float(sum(_fan(loop, normal)[0] for loop in _loops(surface, origin, normal) if len(loop) >= 3))


def _end_planes(
    surface: _Surface, curve: _Centreline, s0: float, s1: float, end_inset: float, end_volume: float
) -> tuple[float, float]:
    """Arc lengths of the first and last planes: ``end_inset`` of the tip-to-tip
    length inside the tips, or nearer a blunt tip, where that would leave more
    than ``end_volume`` of the surface's volume beyond the plane.

    The volume beyond is the integral of the whole cross-sections of
    ``_END_STEPS`` planes between the tip and the default plane (trapezoids,
    zero area at the tip).
    """
    inset = end_inset * (s1 - s0)
    target = end_volume * surface.volume_mm3
    depth = np.linspace(0.0, inset, _END_STEPS + 1)
    ends = []
    for tip, sign in ((s0, 1.0), (s1, -1.0)):
        positions, tangents = curve.at(tip + sign * depth[1:])
        areas = np.r_[0.0, [_section_area(surface, p, t) for p, t in zip(positions, tangents)]]
        beyond = np.r_[0.0, np.cumsum(0.5 * (areas[1:] + areas[:-1]) * np.diff(depth))]
        ends.append(tip + sign * (float(np.interp(target, beyond, depth)) if beyond[-1] > target else inset))
    return ends[0], ends[1]


def auto_slice(
    mesh: pv.PolyData,
    n_planes: int,
    *,
    origin: str = "superior",
    tol_mm: float = 0.1,
    max_iter: int = 20,
    size: float = 1.0,
    degree: int = 4,
    end_inset: float = 0.05,
    end_volume: float = 0.01,
    smoothing: float = 3.0,
    axis=None,
    axis_weight: float = 1.0,
) -> AutoSliceResult:
    """Slice a muscle surface with N planes perpendicular to its centreline.

    The first centreline runs through the area-weighted centroids of slabs of
    the surface across its principal axis, smoothed by a polynomial. N planes
    are placed perpendicular to it at equal arc length, the end ones
    ``end_inset`` of the length inside the tips (the extreme points of the
    surface along the centreline's end tangents), nearer a blunt tip (see
    ``end_volume``). Then, as SPEC section 5
    asks, the centroids of the cross-sections define a new centreline and the
    planes are placed again, until no plane moves more than ``tol_mm``.

    The refit is what keeps the refinement stable. It is a penalised cubic
    spline (see ``smoothing``) through the centroids of ``max(N, 24)``
    planes along the current centreline, parametrised by their arc length on
    it (so each pass corrects the previous curve in place) and weighted by
    their cross-section's area, so the thin sections near the tips, whose
    centroids slide sideways as soon as their plane tilts, cannot turn the
    curve's ends: refitted unweighted with a polynomial, each pass tilted the
    end planes of wide tapering muscles further until they crossed. Its
    bending is penalised by ``smoothing`` times the squared section radius,
    and beyond the outermost sections it is extended straight along its end
    tangents to the tips.

    Parameters
    ----------
    mesh : pyvista.PolyData
        A closed triangle surface in mm.
    n_planes : int
        Number of planes (>= 2).
    origin, tol_mm, max_iter, size, degree, end_inset, end_volume, smoothing : keyword-only
        See :class:`AutoSliceParams`.
    axis : (3,) array_like, optional, keyword-only
        The direction the muscle runs in (either way), as the normal of a
        stack's slices: the muscle's overall direction is measured from its
        sections across it, the first centreline runs through slabs across
        that direction, and the refinement keeps the centreline's mean
        tangent along it (see ``axis_weight``). Default none: the
        principal axis, the direction the surface is longest in, for the
        first centreline, and no such constraint; pass ``(0, 0, 1)`` for a
        muscle along a limb in a transverse stack, as it may be wider than
        it is long (the phantom's deltoid).
    axis_weight : float, keyword-only
        See :class:`AutoSliceParams`.

    Returns
    -------
    AutoSliceResult

    Raises
    ------
    MuscleBenchError
        For a bad mesh (see :func:`slice_mesh`), bad options, a plane that
        does not cut the mesh, or planes that cross inside the muscle.
    """
    params = AutoSliceParams(
        n_planes=n_planes,
        origin=origin,
        tol_mm=tol_mm,
        max_iter=max_iter,
        size=size,
        degree=degree,
        end_inset=end_inset,
        end_volume=end_volume,
        smoothing=smoothing,
        axis_weight=axis_weight,
    )
    surface = _prepare(mesh)
    n, m = params.n_planes, max(params.n_planes, _SAMPLES)
    direction, split = (None, 0) if axis is None else _transverse_line(surface, _unit(axis, "the muscle's axis"), m)
    if axis is not None and direction is None:
        direction = _unit(axis, "the muscle's axis")
    slabs = _initial_points(surface, m, direction)
    curve, s0, s1 = _fit_centreline(lambda reach: _Centreline.polynomial(slabs, params.degree, reach), surface.points)
    history: list[dict] = []
    converged = False
    stopped = ""
    previous: tuple[np.ndarray, np.ndarray] | None = None
    slices: list[MeshSlice] = []
    for iteration in range(params.max_iter + 1):
        first, last = _end_planes(surface, curve, s0, s1, params.end_inset, params.end_volume)
        along = np.linspace(first, last, m)
        positions, tangents = curve.at(along)
        try:
            samples = _cut_along(surface, positions, tangents, params.size)
        except MuscleBenchError as exc:
            if not slices:
                raise MuscleBenchError(f"auto-slice: {exc}") from exc
            stopped = f"refinement {iteration} failed ({exc}); kept refinement {iteration - 1}"
            break
        slices, kept = samples, (curve, s0, s1, first, last)
        areas = np.array([c.area_mm2 for c in samples])
        planes = curve.at(np.linspace(first, last, n))
        if previous is not None:
            reach = np.sqrt(np.interp(np.linspace(0, 1, n), np.linspace(0, 1, m), areas) / np.pi)
            move = np.linalg.norm(planes[0] - previous[0], axis=1) + reach * np.linalg.norm(
                planes[1] - previous[1], axis=1
            )
            history.append({"iteration": iteration, "max_move_mm": float(move.max()), "length_mm": float(s1 - s0)})
            if move.max() < params.tol_mm:
                converged = True
                break
        if iteration == params.max_iter:
            break
        previous = planes
        centroids = np.array([c.centroid for c in samples])
        curve, s0, s1 = _fit_centreline(
            lambda reach: _Centreline.smoothing(
                centroids,
                along,
                areas,
                params.smoothing,
                reach,
                direction,
                params.axis_weight,
                axis is not None and not split,
            ),
            surface.points,
        )
    curve, s0, s1, first, last = kept
    if m != n:
        slices = _cut_along(surface, *curve.at(np.linspace(first, last, n)), params.size)
    line = curve.at(np.linspace(s0, s1, 101))[0]
    first_z, last_z = slices[0].centroid[2], slices[-1].centroid[2]
    if (params.origin == "superior") == (last_z > first_z):
        slices = [_reverse(c) for c in slices[::-1]]
        line = line[::-1].copy()
    check_slice_order(slices)
    warnings = tuple(f"plane {k}: {w}" for k, c in enumerate(slices) for w in c.warnings)
    if split:
        warnings += (
            f"the muscle does not run along the axis {np.round(direction, 4).tolist()}: {split} of {m} planes "
            "across it cut it in two or more pieces; the axis only pulls the planes' tilt",
        )
    if stopped:
        warnings += (stopped,)
    elif not converged:
        warnings += (f"planes still moved {history[-1]['max_move_mm']:.3f} mm after {params.max_iter} refinements",)
    return AutoSliceResult(
        slices=slices, iterations=len(history), history=history, converged=converged, centreline=line, warnings=warnings
    )


def _cut_along(surface: _Surface, positions: np.ndarray, tangents: np.ndarray, size: float) -> list[MeshSlice]:
    """One slice per position, perpendicular to the tangent there, keeping the
    loop around the position and carrying the in-plane axis from plane to plane."""
    slices: list[MeshSlice] = []
    axis = None
    for k, (p, t) in enumerate(zip(positions, tangents)):
        try:
            cut = _cut(surface, p, t, line_point=p, size=size, in_plane_axis=axis)
        except MuscleBenchError as exc:
            raise MuscleBenchError(f"plane {k}: {exc}") from exc
        slices.append(cut)
        axis = cut.matrix[0, :3]
    return slices


def _reverse(s: MeshSlice) -> MeshSlice:
    """The same slice seen from the other side (normal flipped, loop kept
    counter-clockwise about the new normal, frame still right-handed)."""
    matrix = s.matrix.copy()
    matrix[1:3, :3] *= -1.0
    return MeshSlice(
        points=s.points[::-1].copy(),
        offset=s.offset,
        centroid=s.centroid,
        area_mm2=s.area_mm2,
        origin=s.origin,
        normal=-s.normal,
        matrix=matrix,
        loop_areas_mm2=tuple(-a for a in s.loop_areas_mm2),
        warnings=s.warnings,
    )


# ---------------------------------------------------------------------------
# Tendon


def tendon_fractions(planes, tendon_mask, muscle_mask, affine, *, step_mm: float | None = None) -> np.ndarray:
    """Fraction of each cross-section that is tendon (SPEC section 3, thesis 6.2.1).

    Each plane's polygon is sampled on a square grid in its own plane; each
    sample is looked up in the label volumes at its nearest voxel through the
    inverse of ``affine``. The fraction is the tendon samples over the samples
    that are muscle or tendon (over all samples where neither label is found).

    Parameters
    ----------
    planes : sequence of Plane or MeshSlice
        Cross-sections with ``points`` (an ordered loop) and ``matrix`` or ``normal``.
    tendon_mask, muscle_mask : (K, H, W) array_like of bool
        The tendon part and the whole muscle on the image grid.
    affine : (4, 4) array_like
        Maps ``[col, row, k, 1]`` to world mm (column-vector convention, as
        :attr:`pipeline.io.study.Study.affine`).
    step_mm : float, optional, keyword-only
        Grid spacing; default half the smallest voxel size.

    Returns
    -------
    (P,) ndarray
        In [0, 1]; all 0 when the volume has no tendon.
    """
    tendon = np.asarray(tendon_mask, bool)
    muscle = np.asarray(muscle_mask, bool)
    if tendon.ndim != 3 or tendon.shape != muscle.shape:
        raise MuscleBenchError(
            f"tendon fractions: expected two (K, H, W) masks of one shape, got {tendon.shape} and {muscle.shape}"
        )
    A = np.asarray(affine, float)
    if A.shape != (4, 4) or not np.all(np.isfinite(A)) or abs(np.linalg.det(A[:3, :3])) < 1e-12:
        raise MuscleBenchError(f"tendon fractions: expected an invertible 4x4 affine, got {A.tolist()}")
    inverse = np.linalg.inv(A)
    if step_mm is None:
        step_mm = 0.5 * float(np.linalg.norm(A[:3, :3], axis=0).min())
    if not (math.isfinite(step_mm) and step_mm > 0):
        raise MuscleBenchError(f"tendon fractions: expected step_mm > 0, got {step_mm}")
    out = np.zeros(len(planes))
    if not tendon.any():
        return out
    labelled = tendon | muscle
    for i, plane in enumerate(planes):
        pts = np.asarray(plane.points, float)
        normal = plane.normal if hasattr(plane, "normal") else np.asarray(plane.matrix, float)[2, :3]
        frame = plane_frame(normal)[:2, :3]
        centre = pts.mean(axis=0)
        poly = (pts - centre) @ frame.T
        lo, hi = poly.min(axis=0), poly.max(axis=0)
        ga = np.arange(lo[0] + step_mm / 2, hi[0], step_mm)
        gb = np.arange(lo[1] + step_mm / 2, hi[1], step_mm)
        grid = np.stack(np.meshgrid(ga, gb, indexing="ij"), axis=-1).reshape(-1, 2)
        if len(grid) == 0:
            continue
        grid = grid[points_in_poly(grid, poly)]
        world = centre + grid @ frame
        voxel = np.rint(world @ inverse[:3, :3].T + inverse[:3, 3]).astype(np.int64)
        col, row, k = voxel.T
        K, H, W = tendon.shape
        valid = (col >= 0) & (col < W) & (row >= 0) & (row < H) & (k >= 0) & (k < K)
        hits_tendon = np.zeros(len(grid), bool)
        hits_any = np.zeros(len(grid), bool)
        hits_tendon[valid] = tendon[k[valid], row[valid], col[valid]]
        hits_any[valid] = labelled[k[valid], row[valid], col[valid]]
        denominator = hits_any.sum() if hits_any.any() else len(grid)
        out[i] = hits_tendon.sum() / denominator if denominator else 0.0
    return out
