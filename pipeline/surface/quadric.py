"""The quadric edge collapse's machinery: the collapse sequence replayed for
each trial count, the one-run reduction of a large mesh, the distance
measures of a trial and the next count of the search.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pyvista as pv

from pipeline.errors import MuscleBenchError
from pipeline.surface.mesh import (
    SurfaceDistance,
    mesh_topology,
    polydata,
    triangles_of,
)


class QuadricSequence:
    """The whole quadric edge-collapse sequence of a mesh, replayed to any size.

    fast-simplification (Garland and Heckbert's quadrics) is run once down to
    ``floor`` triangles and records its collapses; the reduction to any
    larger count is the replay of a prefix of them, the same mesh a direct
    run to that count gives, at a third of the cost. The high- and the
    low-resolution sets are then two prefixes of one sequence.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    floor : int
        Fewest triangles the sequence reaches.
    replay : bool
        Record and replay the sequence; when False every :meth:`reduce` runs
        the collapses afresh. Replays of a pre-reduced mesh
        (:func:`prereduce`) put vertices at meaningless places (hundreds of
        mm outside the input), so those meshes are reduced afresh.
    """

    def __init__(self, mesh: pv.PolyData, *, floor: int, replay: bool = True):
        import fast_simplification

        self.mesh = mesh
        self.points = np.asarray(mesh.points, dtype=float)
        self.faces = triangles_of(mesh).astype(np.int32)
        self.collapses = None
        self._measures: tuple[dict, np.ndarray, SurfaceDistance] | None = None
        if replay:
            _, _, self.collapses = fast_simplification.simplify(
                self.points, self.faces, target_count=int(min(floor, self.faces.shape[0])), return_collapses=True
            )

    def input_measures(self) -> tuple[dict, np.ndarray, SurfaceDistance]:
        """The input's topology, its measured vertices and its distance function.

        Computed on first use and kept, so that the high- and low-resolution
        searches on one sequence build the input's cell locator once.
        """
        if self._measures is None:
            self._measures = (mesh_topology(self.mesh), measured_vertices(self.mesh), SurfaceDistance(self.mesh))
        return self._measures

    def reduce(self, triangles: int) -> tuple[np.ndarray, np.ndarray]:
        """About ``triangles`` triangles (each collapse removes two), flaps removed.

        Returns
        -------
        points : (N, 3) ndarray
        faces : (M, 3) ndarray
        """
        import fast_simplification

        if self.collapses is None:
            if triangles >= self.faces.shape[0]:
                return self.points.copy(), self.faces.astype(np.int64)
            p, f = fast_simplification.simplify(self.points, self.faces, target_count=int(max(triangles, 4)))
            return remove_flaps(np.asarray(p, dtype=float), np.asarray(f, dtype=np.int64))
        steps = int(np.clip((self.faces.shape[0] - triangles) // 2, 0, self.collapses.shape[0]))
        if steps == 0:
            return self.points.copy(), self.faces.astype(np.int64)
        p, f, _ = fast_simplification.replay_simplification(self.points, self.faces, self.collapses[:steps])
        p = np.asarray(p, dtype=float)
        lo, hi = self.points.min(axis=0) - 1.0, self.points.max(axis=0) + 1.0
        if not np.all((p >= lo) & (p <= hi)):
            # A replay that strays outside the input (seen on pre-reduced meshes): collapse afresh.
            p, f = fast_simplification.simplify(self.points, self.faces, target_count=int(max(triangles, 4)))
            p = np.asarray(p, dtype=float)
        return remove_flaps(p, np.asarray(f, dtype=np.int64))


#: The size of the one-run reduction of a large mesh.
PREREDUCED_TRIANGLES = 150_000

#: Most trials of each set's search on a pre-reduced mesh: every trial there
#: is a fresh collapse run (no replay), and later trials change the count little.
PREREDUCED_SEARCH_STEPS = 3


def prereduce(mesh: pv.PolyData, *, triangles: int = PREREDUCED_TRIANGLES) -> tuple[pv.PolyData, float]:
    """One quadric run of a large mesh down to ``triangles``, and its distance.

    On a very large surface the recorded collapse sequence, its replays and
    every trial's measures are slow; one plain run to a few hundred thousand
    triangles is quick and moves the surface very little. The
    high and low sets are then searched on the reduced mesh, within their
    tolerances less this distance, so that by the triangle inequality they
    stay within their tolerances of the input.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Closed triangle mesh in mm.
    triangles : int
        Triangles of the reduction.

    Returns
    -------
    mesh : pyvista.PolyData
        The reduction, flaps removed (the input itself when it is no larger).
    distance_mm : float
        Largest distance, both ways, between :data:`MEASURED_VERTICES`
        vertices of each mesh and the other surface (from the reduced
        vertices to the input an upper bound, :func:`local_distance_bound`).
    """
    import fast_simplification

    faces = triangles_of(mesh)
    if faces.shape[0] <= triangles:
        return mesh, 0.0
    points = np.asarray(mesh.points, dtype=float)
    p, f = fast_simplification.simplify(points, faces.astype(np.int32), target_count=int(triangles))
    reduced = polydata(*remove_flaps(np.asarray(p, dtype=float), np.asarray(f, dtype=np.int64)))
    to_reduced = float(SurfaceDistance(reduced)(measured_vertices(mesh)).max())
    back = local_distance_bound(mesh, measured_vertices(reduced), reach_mm=max(1.0, 4.0 * to_reduced))
    return reduced, float(max(to_reduced, back.max()))


def local_distance_bound(mesh: pv.PolyData, points: np.ndarray, *, reach_mm: float) -> np.ndarray:
    """Distances from ``points`` to the triangles of ``mesh`` near them: upper bounds.

    Only the triangles with a vertex in a cell of ``reach_mm`` next to (or
    holding) one of the points are measured, so the cell locator is built on
    a few per cent of a large mesh instead of all of it (on a two-million
    triangle surface that is most of the pre-reduction's measuring time). A
    distance to a subset of the triangles is never smaller than the distance
    to all of them, and it is the same whenever the nearest triangle has a
    vertex within ``reach_mm`` of the point, which holds whenever the point
    is closer to the surface than ``reach_mm`` minus the mesh's longest edge.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Triangle mesh in mm.
    points : (N, 3) array_like
    reach_mm : float
        Cell size of the neighbourhood, mm.

    Returns
    -------
    (N,) ndarray
        At least the exact distance of each point to ``mesh``.
    """
    if not np.isfinite(reach_mm) or reach_mm <= 0:
        raise MuscleBenchError(f"reach must be a positive number of mm, got {reach_mm}")
    q = np.asarray(points, dtype=float).reshape(-1, 3)
    vertices = np.asarray(mesh.points, dtype=float)
    origin = vertices.min(axis=0)
    size = np.floor((vertices.max(axis=0) - origin) / reach_mm).astype(np.int64) + 3

    def cell_keys(cells: np.ndarray) -> np.ndarray:
        return (cells[:, 0] * size[1] + cells[:, 1]) * size[2] + cells[:, 2]

    near = np.floor((q - origin) / reach_mm).astype(np.int64) + 1
    steps = np.stack(np.meshgrid(*([np.arange(-1, 2)] * 3), indexing="ij"), axis=-1).reshape(-1, 3)
    wanted = np.unique(cell_keys((near[:, None, :] + steps[None]).reshape(-1, 3)))
    vertex_cells = cell_keys(np.floor((vertices - origin) / reach_mm).astype(np.int64) + 1)
    faces = triangles_of(mesh)
    selected = np.isin(vertex_cells, wanted)[faces].any(axis=1)
    if not selected.any():
        return SurfaceDistance(mesh)(q)
    return SurfaceDistance(polydata(vertices, faces[selected]))(q)


def remove_flaps(points: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Drop the triangles that occur twice, and the vertices left unused.

    Quadric collapse does not check the link condition: now and then it folds
    a triangle onto a neighbour, leaving a two-sided flap hanging from one
    edge (that edge then has four triangles). Removing both copies restores
    the closed, manifold surface, and moves no vertex.
    """
    key = np.sort(faces, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    keep = counts[inverse.ravel()] == 1
    if keep.all():
        return points, faces
    faces = faces[keep]
    used = np.unique(faces)
    remap = np.full(points.shape[0], -1, dtype=np.int64)
    remap[used] = np.arange(used.size)
    return points[used], remap[faces]


def vertex_hausdorff(a: pv.PolyData, b: pv.PolyData, *, distance_to_a: SurfaceDistance | None = None) -> float:
    """Largest distance from a vertex of either mesh to the other surface."""
    to_a = distance_to_a if distance_to_a is not None else SurfaceDistance(a)
    return float(max(np.max(to_a(b.points)), np.max(SurfaceDistance(b)(a.points))))


def same_topology(candidate: pv.PolyData, reference: dict) -> bool:
    topo = mesh_topology(candidate)
    return topo["closed"] == reference["closed"] and topo["manifold"] and topo["euler"] == reference["euler"]


def next_count(
    search: list[dict], tolerance_mm: float, rejected: int, accepted: int, *, prior: Sequence[dict] = ()
) -> int:
    """The count whose distance the last two trials predict is 0.9 of the tolerance.

    After the first trial, the other point is the ``prior`` trial nearest to
    it in count, when there is one.
    """
    last = search[-1]
    slope = 1.0
    others = [t for t in prior if t["triangles"] != last["triangles"]]
    prev = None
    if len(search) >= 2:
        prev = search[-2]
    elif others:
        prev = min(others, key=lambda t: abs(np.log(t["triangles"] / last["triangles"])))
    if prev is not None:
        dn = np.log(last["triangles"] / prev["triangles"])
        dd = np.log(max(last["distance_mm"], 1e-12) / max(prev["distance_mm"], 1e-12))
        if dn != 0 and dd < 0:
            slope = float(np.clip(-dd / dn, 0.5, 2.0))
    ratio = max(last["distance_mm"], 1e-12) / (0.9 * tolerance_mm)
    guess = last["triangles"] * ratio ** (1.0 / slope)
    lo, hi = rejected * 1.05, accepted / 1.05
    if not lo < hi:
        return int(np.sqrt(rejected * accepted))
    return int(np.clip(guess, lo, hi))


#: Most input vertices whose distance to a trial reduction is measured.
MEASURED_VERTICES = 2000


def measured_vertices(mesh: pv.PolyData) -> np.ndarray:
    """A fixed, evenly spread subsample of the mesh's vertices."""
    points = np.asarray(mesh.points, dtype=float)
    if points.shape[0] <= MEASURED_VERTICES:
        return points
    pick = np.random.default_rng(0).choice(points.shape[0], size=MEASURED_VERTICES, replace=False)
    return points[np.sort(pick)]
