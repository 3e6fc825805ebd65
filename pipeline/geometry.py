"""Small geometric concepts shared by every stage: polygon areas, point-in-polygon,
segment crossings, signed distance fields and the Cardinal spline.

Arrays in, arrays out; nothing here knows of studies or files, so each stage
uses the one definition of each concept.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

#: The name of the world frame of every study, mesh and label file. x grows
#: along the columns, y along the rows (down the image: posterior, since
#: anterior is up) and z superior. With y posterior and z superior a
#: right-handed frame has x towards the patient's left: the transverse image
#: is seen from the feet, as radiology shows it. NRRD and DICOM call this
#: frame left-posterior-superior; NIfTI's is right-anterior-superior, the same
#: axes with x and y negated.
WORLD_SPACE = "left-posterior-superior"


# -- polygons ---------------------------------------------------------------
def ring_signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a closed ring ``(N, 2)``; positive when clockwise on screen."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def point_in_ring(point: np.ndarray, ring: np.ndarray, *, eps: float = 1e-9) -> bool:
    """Even-odd test of ``point`` ``(x, y)`` against a closed ring ``(N, 2)``.

    A point on an edge (within ``eps``) counts as inside, so a hole's own
    vertex lies in the ring that owns the hole.
    """
    x, y = float(point[0]), float(point[1])
    xa, ya = ring[:, 0], ring[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    on_edge = (
        (np.abs((xb - xa) * (y - ya) - (yb - ya) * (x - xa)) < eps)
        & (np.minimum(xa, xb) - eps <= x)
        & (x <= np.maximum(xa, xb) + eps)
        & (np.minimum(ya, yb) - eps <= y)
        & (y <= np.maximum(ya, yb) + eps)
    )
    if on_edge.any():
        return True
    crosses = (ya > y) != (yb > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = xa + (y - ya) * (xb - xa) / (yb - ya)
    return bool(np.count_nonzero(crosses & (x < xs)) % 2)


def segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Whether the 2D segments ``a-b`` and ``c-d`` properly cross (broadcast over leading axes).

    Segments that only touch (an end on the other segment) or are collinear
    do not cross.
    """

    def orient(p, q, r):
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    d1, d2 = orient(a, b, c), orient(a, b, d)
    d3, d4 = orient(c, d, a), orient(c, d, b)
    return (d1 * d2 < 0) & (d3 * d4 < 0)


#: Edge pairs tested at once by :func:`self_intersection`, which bounds its memory.
_PAIRS_PER_BLOCK = 1 << 20


def self_intersection(ring: np.ndarray) -> tuple[int, int] | None:
    """The first pair ``(i, j)`` of non-adjacent edges of a closed ring that cross, or ``None``.

    Edge ``i`` runs from vertex ``i`` to vertex ``i + 1`` (the last back to
    the first). Edges are tested a block of rows at a time against the edges
    after them, after a bounding-box test, so memory stays bounded however
    many vertices the ring has.
    """
    a = np.asarray(ring, float)
    n = len(a)
    if n < 4:
        return None
    b = np.roll(a, -1, axis=0)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    rows = max(1, _PAIRS_PER_BLOCK // n)
    for start in range(0, n - 2, rows):
        i = np.arange(start, min(start + rows, n - 2))
        j = np.arange(n)
        i, j = np.broadcast_arrays(i[:, None], j[None, :])
        keep = (j >= i + 2) & ~((i == 0) & (j == n - 1))
        keep &= np.all((lo[i] <= hi[j]) & (lo[j] <= hi[i]), axis=-1)
        i, j = i[keep], j[keep]
        hit = segments_cross(a[i], b[i], a[j], b[j])
        if hit.any():
            k = int(np.flatnonzero(hit)[0])
            return int(i[k]), int(j[k])
    return None


def loop_moments(loop: np.ndarray, normal: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    """Signed area about ``normal``, area centroid and mean (the offset) of a closed planar loop ``(N, 3)``.

    The area and centroid are those of the loop's fan tessellation about its
    mean, so they hold for any simple loop, convex or not.
    """
    offset = loop.mean(axis=0)
    rel = loop - offset
    nxt = np.roll(rel, -1, axis=0)
    areas = 0.5 * np.cross(rel, nxt) @ normal
    total = float(areas.sum())
    if total == 0.0:
        return 0.0, offset, offset
    centroid = offset + (areas[:, None] * (rel + nxt)).sum(axis=0) / (3.0 * total)
    return total, centroid, offset


# -- distance fields --------------------------------------------------------
def signed_distance(
    mask: np.ndarray, *, sampling: float | tuple[float, ...] | None = None, at_pixel_edges: bool = False
) -> np.ndarray:
    """Signed Euclidean distance to the border of ``mask``: negative inside, positive outside.

    Parameters
    ----------
    mask : ndarray of bool
        Any dimension.
    sampling : float or tuple of float, optional
        The pixel's size along each axis (1 px when not given).
    at_pixel_edges : bool
        Shift both sides by half a pixel so the zero level lies on the edges
        between set and clear pixels rather than on the set pixels' centres;
        blending two such fields then keeps a shape's size.

    Returns
    -------
    ndarray of float32
        ``+inf`` everywhere when ``mask`` is empty.
    """
    mask = np.asarray(mask, bool)
    if not mask.any():
        return np.full(mask.shape, np.inf, np.float32)
    inside = ndimage.distance_transform_edt(mask, sampling=sampling)
    outside = ndimage.distance_transform_edt(~mask, sampling=sampling)
    field = (outside - inside).astype(np.float32)
    if at_pixel_edges:
        field += np.where(mask, 0.5, -0.5).astype(np.float32)
    return field


# -- Cardinal splines -------------------------------------------------------
#: The Cardinal spline's Hermite basis matrix, rows for t^3, t^2, t, 1, columns
#: for the two boundary points and their two tangents.
CARDINAL_MATRIX = np.array([[2.0, -2.0, 1.0, 1.0], [-3.0, 3.0, -2.0, -1.0], [0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]])


def cardinal_weights(t: np.ndarray, *, tension: float = 0.5) -> np.ndarray:
    """Weights ``(..., 4)`` of ``p0, p1, p2, p3`` in a Cardinal spline segment at ``t``.

    The segment runs from ``p1`` (``t = 0``) to ``p2`` (``t = 1``) with
    tangents ``tension (p2 - p0)`` and ``tension (p3 - p1)``; ``tension = 0.5``
    is the Catmull-Rom spline. The weights keep ``t``'s floating dtype.
    """
    t = np.asarray(t)
    dtype = t.dtype if np.issubdtype(t.dtype, np.floating) else np.dtype(float)
    t = t.astype(dtype)[..., None]
    hermite = np.concatenate([t**3, t**2, t, np.ones_like(t)], axis=-1) @ CARDINAL_MATRIX.astype(dtype)
    h1, h2, m1, m2 = (hermite[..., i] for i in range(4))
    s = np.asarray(tension, dtype)
    return np.stack([-s * m1, h1 - s * m2, h2 + s * m1, s * m2], axis=-1)


def cardinal_segments(
    p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, t: np.ndarray, *, tension: float = 0.5
) -> np.ndarray:
    """Points ``(..., D)`` on Cardinal spline segments from ``p1`` to ``p2`` at ``t`` in [0, 1].

    ``p0`` and ``p3`` are the points before and after each segment (all
    broadcast together, ``t`` with their leading axes).
    """
    w = cardinal_weights(np.asarray(t, float), tension=tension)
    return w[..., 0:1] * p0 + w[..., 1:2] * p1 + w[..., 2:3] * p2 + w[..., 3:4] * p3
