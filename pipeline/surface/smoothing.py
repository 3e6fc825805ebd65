"""Smoothing a reconstructed muscle surface.

The thesis (section 2.2.7, Garner's *smoothbone*) moves every vertex onto a
polynomial surface fitted to the vertices within a patch radius, computes
every new position before any replaces the old one, and runs three passes
with radii 3.0, 3.5 and 4.0 mm. :func:`polynomial_patch_smooth` does one such
pass, vectorised: one threaded fixed-k query of a k-d tree finds every patch
(as a dense block of neighbour indices), and the 6 x 6 normal equations of
all the local quadratic least-squares fits are built by batched matrix
products and solved together.
With ``patch_points`` set, each patch is represented by the means of the
vertices in cells of a grid about ``radius * sqrt(pi / patch_points)`` wide
(the same surface sampled evenly over the whole patch, a few dozen points
instead of hundreds), which is faster and as accurate; with
``patch_points=None`` every vertex within the radius enters the fit, exactly
as the thesis describes. Windowed-sinc smoothing (Taubin 1995, what 3D
Slicer uses) is the alternative.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import pyvista as pv
from scipy.spatial import cKDTree

from pipeline.errors import CancelledError, MuscleBenchError
from pipeline.surface.mesh import polydata, signed_volume, triangles_of

#: The smoothing methods, by their CLI names.
SMOOTHING_METHODS = ("thesis", "sinc", "none")

#: Vertex-sample pairs fitted at once: bounds the memory of a pass (~100 MB).
_PAIRS_PER_BATCH = 1_000_000

#: Neighbours asked of the k-d tree first; rows that fill them are asked again
#: with twice as many, until every patch is complete.
_FIRST_K = 48

#: Exponents (of u, w) of the quadratic's terms: 1, u, w, u^2, u w, w^2.
_BASIS = [(0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2)]
#: Exponents of the moments the normal equations need.
_MOMENTS = [(a, b) for a in range(5) for b in range(5 - a)]
#: ``gram[i, j] = moments[_GRAM_INDEX[i, j]]``.
_GRAM_INDEX = np.array([[_MOMENTS.index((ai + aj, bi + bj)) for (aj, bj) in _BASIS] for (ai, bi) in _BASIS])


@dataclass(frozen=True)
class SmoothingParams:
    """Options of :func:`smooth_mesh`.

    Attributes
    ----------
    method : str
        ``"thesis"`` (polynomial patch fit), ``"sinc"`` (windowed sinc) or
        ``"none"``.
    radii : tuple of float
        Patch radius of each thesis pass, in mm (the thesis: 3.0, 3.5, 4.0).
    patch_points : int or None
        Points representing each patch in the thesis fit (see the module
        docstring); ``None``: every vertex within the radius, the exact thesis.
    sinc_iterations : int
        Iterations of the windowed-sinc filter (3D Slicer: 20).
    sinc_pass_band : float
        Its pass band, 0 to 2 (3D Slicer's default smoothing factor 0.5 gives
        ``10 ** (-4 * 0.5) = 0.01``).
    """

    method: str = "thesis"
    radii: tuple[float, ...] = (3.0, 3.5, 4.0)
    patch_points: int | None = 40
    sinc_iterations: int = 20
    sinc_pass_band: float = 0.01

    def __post_init__(self) -> None:
        if self.method not in SMOOTHING_METHODS:
            raise MuscleBenchError(
                f"smoothing method must be one of {', '.join(SMOOTHING_METHODS)}, got {self.method!r}"
            )
        radii = tuple(float(r) for r in self.radii)
        object.__setattr__(self, "radii", radii)
        if self.method == "thesis" and not radii:
            raise MuscleBenchError("thesis smoothing needs at least one patch radius")
        if any(not np.isfinite(r) or r <= 0 for r in radii):
            raise MuscleBenchError(f"patch radii must be positive millimetres, got {list(radii)}")
        if self.patch_points is not None and self.patch_points < 6:
            raise MuscleBenchError(
                f"patch_points must be at least 6 (a quadratic has 6 coefficients) or None, got {self.patch_points}"
            )
        if self.sinc_iterations < 1:
            raise MuscleBenchError(f"sinc iterations must be >= 1, got {self.sinc_iterations}")
        if not 0.0 < self.sinc_pass_band < 2.0:
            raise MuscleBenchError(f"sinc pass band must lie in (0, 2), got {self.sinc_pass_band}")


@dataclass(frozen=True)
class SmoothingResult:
    """A smoothed mesh and what each pass did to it.

    Attributes
    ----------
    mesh : pyvista.PolyData
        Same triangles as the input, vertices moved.
    passes : list of dict
        Per pass: ``name``, ``radius_mm`` (thesis passes),
        ``volume_change_pct`` (against the volume before the pass) and
        ``max_displacement_mm``.
    volume_mm3 : float
        The volume the smoothed mesh encloses (summed once, for the chain).
    """

    mesh: pv.PolyData
    passes: list[dict] = field(default_factory=list)
    volume_mm3: float = 0.0


def vertex_normals(points: np.ndarray, faces: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals of a triangle mesh, ``(N, 3)``."""
    p = np.asarray(points, dtype=float)
    face_n = np.cross(p[faces[:, 1]] - p[faces[:, 0]], p[faces[:, 2]] - p[faces[:, 0]])
    idx = faces.ravel()
    n = np.stack([np.bincount(idx, weights=np.repeat(face_n[:, c], 3), minlength=p.shape[0]) for c in range(3)], axis=1)
    length = np.linalg.norm(n, axis=1, keepdims=True)
    return np.divide(n, length, out=np.zeros_like(n), where=length > 0)


def _patch_samples(points: np.ndarray, normals: np.ndarray, cell: float) -> tuple[np.ndarray, np.ndarray]:
    """Means of points and normals per grid cell of edge ``cell`` (order-free)."""
    keys = np.floor((points - points.min(axis=0)) / cell).astype(np.int64)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    _, inverse, counts = np.unique(flat, return_inverse=True, return_counts=True)
    m = counts.size
    mean_p = np.stack([np.bincount(inverse, weights=points[:, c], minlength=m) for c in range(3)], axis=1)
    sum_n = np.stack([np.bincount(inverse, weights=normals[:, c], minlength=m) for c in range(3)], axis=1)
    return mean_p / counts[:, None], sum_n


def patch_neighbours(centres: np.ndarray, tree: cKDTree, radius: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every sample within ``radius`` of each centre, as dense index blocks.

    A fixed-``k`` query with an upper distance bound is one compiled call
    (and threaded); rows whose ``k`` neighbours all lie within the radius may
    have more, so they are asked again with twice the ``k``.

    Returns
    -------
    list of (rows, neighbours)
        ``rows`` (B,) indices into ``centres``; ``neighbours`` (B, k) sample
        indices, ``tree.n`` where a row has fewer than ``k`` within the radius.
        Every centre appears in exactly one block.
    """
    n_samples = tree.n
    rows = np.arange(centres.shape[0])
    k = min(_FIRST_K, n_samples)
    blocks = []
    while rows.size:
        dist, idx = tree.query(centres[rows], k=k, distance_upper_bound=radius, workers=-1)
        idx = idx.reshape(rows.size, k)
        full = np.isfinite(dist.reshape(rows.size, k)[:, -1]) & (k < n_samples)
        blocks.append((rows[~full], idx[~full]))
        rows = rows[full]
        k = min(2 * k, n_samples)
    return blocks


def polynomial_patch_smooth(
    points: np.ndarray,
    faces: np.ndarray,
    *,
    radius: float,
    patch_points: int | None = None,
    cancelled: Callable[[], bool] | None = None,
) -> np.ndarray:
    """One pass of the thesis' polynomial patch smoothing.

    For each vertex, the points within ``radius`` are expressed in a local
    frame (origin the vertex, third axis the mean normal of the patch), a
    quadratic height ``h = a + b u + c w + d u^2 + e u w + f w^2`` is fitted
    to them by least squares, and the vertex moves along that axis onto the
    fitted surface (by ``a``). All new positions are computed from the old
    ones (a Jacobi step), so the result does not depend on vertex order.

    Parameters
    ----------
    points : (N, 3) ndarray
        Vertices in mm.
    faces : (M, 3) ndarray of int
        Triangles (used for the vertex normals).
    radius : float
        Patch radius in mm.
    patch_points : int or None
        ``None``: every vertex within the radius enters each fit. Otherwise
        the patch is sampled by grid-cell means so that about this many
        points fall within the radius.
    cancelled : callable, optional
        Checked between batches; when it returns True, raise
        :class:`~pipeline.errors.CancelledError`.

    Returns
    -------
    (N, 3) ndarray
        The new vertex positions. A vertex whose patch holds fewer than six
        points moves onto the plane of its patch instead.
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or not np.all(np.isfinite(p)):
        raise MuscleBenchError(f"points must be a finite (N, 3) array, got shape {p.shape}")
    if not np.isfinite(radius) or radius <= 0:
        raise MuscleBenchError(f"patch radius must be positive, got {radius}")
    normals = vertex_normals(p, faces)
    if patch_points is None:
        sample_p, sample_n = p, normals
    else:
        sample_p, sample_n = _patch_samples(p, normals, radius * np.sqrt(np.pi / patch_points))
    # one padding row (zero normal, far away) stands for "no neighbour"
    pad_p = np.vstack([sample_p, np.zeros((1, 3))])
    pad_n = np.vstack([sample_n, np.zeros((1, 3))])
    out = p.copy()
    for rows, neighbours in patch_neighbours(p, cKDTree(sample_p), radius):
        per_batch = max(1, _PAIRS_PER_BATCH // max(1, neighbours.shape[1]))
        for start in range(0, rows.size, per_batch):
            if cancelled is not None and cancelled():
                raise CancelledError("smoothing cancelled")
            sel = slice(start, start + per_batch)
            out[rows[sel]] = _fit_patches(p[rows[sel]], neighbours[sel], pad_p, pad_n, radius)
    return out


def _fit_patches(
    centres: np.ndarray, neighbours: np.ndarray, sample_p: np.ndarray, sample_n: np.ndarray, radius: float
) -> np.ndarray:
    """Move ``centres`` (B, 3) onto the quadratics fitted to their neighbours (B, k).

    The per-pair arithmetic runs in float32 (coordinates relative to the
    centre, scaled by the radius: exact to about 1e-6 of it), the 6 x 6
    systems are summed and solved in float64.
    """
    valid = neighbours < sample_p.shape[0] - 1
    normal = sample_n[neighbours].sum(axis=1)
    length = np.linalg.norm(normal, axis=1, keepdims=True)
    normal = np.divide(normal, length, out=np.zeros_like(normal), where=length > 0)
    helper = np.where(np.abs(normal[:, :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    t1 = np.cross(normal, helper)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    t2 = np.cross(normal, t1)
    frame = (np.stack([t1, t2, normal], axis=1) / radius).astype(np.float32)
    d = (sample_p[neighbours] - centres[:, None, :]).astype(np.float32)
    u, w, h = np.matmul(frame, d.transpose(0, 2, 1)).transpose(1, 0, 2)
    # the normal equations need the sums of u^a w^b (a + b <= 4) over each
    # patch, the right-hand side the sums of h u^a w^b (a + b <= 2)
    pu = [valid.astype(np.float32)]
    pw = [np.ones_like(w)]
    for _ in range(4):
        pu.append(pu[-1] * u)
        pw.append(pw[-1] * w)
    moments = np.stack([(pu[a] * pw[b]).sum(axis=1, dtype=np.float64) for a, b in _MOMENTS], axis=1)
    h = h * pu[0]
    rhs = radius * np.stack([(h * pu[a] * pw[b]).sum(axis=1, dtype=np.float64) for a, b in _BASIS], axis=1)
    gram = moments[:, _GRAM_INDEX]
    n_fit = valid.sum(axis=1)
    height = np.zeros(centres.shape[0])
    full = n_fit >= 6
    if np.any(full):
        g = gram[full]
        ridge = 1e-9 * np.trace(g, axis1=1, axis2=2)[:, None, None] * np.eye(6)
        height[full] = np.linalg.solve(g + ridge, rhs[full][:, :, None])[:, 0, 0]
    few = ~full & (n_fit > 0)
    height[few] = rhs[few, 0] / n_fit[few]
    return centres + height[:, None] * normal


def windowed_sinc_smooth(mesh: pv.PolyData, *, iterations: int = 20, pass_band: float = 0.01) -> pv.PolyData:
    """Windowed-sinc smoothing with 3D Slicer's settings (normalised coordinates,
    no boundary or feature-edge smoothing, non-manifold smoothing on)."""
    from vtkmodules.vtkFiltersCore import vtkWindowedSincPolyDataFilter

    alg = vtkWindowedSincPolyDataFilter()
    alg.SetInputData(mesh)
    alg.SetNumberOfIterations(iterations)
    alg.SetPassBand(pass_band)
    alg.NormalizeCoordinatesOn()
    alg.BoundarySmoothingOff()
    alg.FeatureEdgeSmoothingOff()
    alg.NonManifoldSmoothingOn()
    alg.Update()
    return pv.wrap(alg.GetOutput())


def smooth_mesh(
    mesh: pv.PolyData,
    *,
    params: SmoothingParams = SmoothingParams(),
    progress: Callable[[float], None] | None = None,
    cancelled: Callable[[], bool] | None = None,
    volume_mm3: float | None = None,
) -> SmoothingResult:
    """Smooth a closed triangle mesh by the chosen method.

    Parameters
    ----------
    mesh : pyvista.PolyData
        Triangle mesh in mm.
    params : SmoothingParams
        Method and options.
    progress : callable, optional
        Called with the fraction done after each pass.
    cancelled : callable, optional
        Checked between passes and batches (raises
        :class:`~pipeline.errors.CancelledError`).
    volume_mm3 : float, optional
        The input's enclosed volume when already known (the surface stage
        sums it): each pass's volume change is then measured with one sum
        instead of two.

    Returns
    -------
    SmoothingResult
        The smoothed mesh, its volume and, per pass, its volume change and
        largest displacement.
    """
    faces = triangles_of(mesh)
    points = np.asarray(mesh.points, dtype=float)
    before = signed_volume(points, faces) if volume_mm3 is None else float(volume_mm3)
    if params.method == "none":
        return SmoothingResult(mesh=polydata(points, faces), passes=[], volume_mm3=before)
    if params.method == "sinc":
        smoothed = np.asarray(
            windowed_sinc_smooth(mesh, iterations=params.sinc_iterations, pass_band=params.sinc_pass_band).points,
            dtype=float,
        )
        report, after = _pass_report("windowed sinc", None, points, smoothed, faces, before)
        if progress is not None:
            progress(1.0)
        return SmoothingResult(mesh=polydata(smoothed, faces), passes=[report], volume_mm3=after)
    passes = []
    for i, radius in enumerate(params.radii):
        if cancelled is not None and cancelled():
            raise CancelledError("smoothing cancelled")
        new = polynomial_patch_smooth(
            points, faces, radius=radius, patch_points=params.patch_points, cancelled=cancelled
        )
        report, before = _pass_report(f"patch fit {radius:g} mm", radius, points, new, faces, before)
        passes.append(report)
        points = new
        if progress is not None:
            progress((i + 1) / len(params.radii))
    return SmoothingResult(mesh=polydata(points, faces), passes=passes, volume_mm3=before)


def _pass_report(
    name: str, radius: float | None, old: np.ndarray, new: np.ndarray, faces: np.ndarray, before: float
) -> tuple[dict, float]:
    """One pass's report, and the volume after it."""
    after = signed_volume(new, faces)
    report = {
        "name": name,
        "volume_change_pct": float(100.0 * (after - before) / before) if before else 0.0,
        "max_displacement_mm": float(np.max(np.linalg.norm(new - old, axis=1))) if old.size else 0.0,
    }
    if radius is not None:
        report["radius_mm"] = float(radius)
    return report, after
