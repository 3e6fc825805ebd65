"""Compiled loops of the skeleton's vertex-level work: how deep points lie
inside a wrap object, and the push of pressed vertices towards their slices'
centres.

The push takes a dozen first-order moves per pressed vertex on a few
vertices at a time, where numpy's call overhead is all the cost; here every
vertex runs its own moves in one loop. A wrap object is given by its kind's
code (its index in :data:`pipeline.skeleton.wrap.KINDS`), three dimensions
(:func:`pipeline.skeleton.wrap.kernel_dimensions`) and its 4x4 pose in
ground, and the formulas are those of :func:`pipeline.skeleton.wrap.wrap_depth`,
fallbacks included. Like :mod:`pipeline.model.kernels`, the loops are
compiled by numba on first use (cached on disk) and release the GIL; this
module imports numba, its callers import it lazily.
"""

from __future__ import annotations

import numpy as np
from numba import njit

#: The kinds' codes: their indices in :data:`pipeline.skeleton.wrap.KINDS`.
CYLINDER, SPHERE, ELLIPSOID, TORUS = 0, 1, 2, 3


@njit(cache=True, nogil=True, error_model="numpy")
def _depth_normal(x, y, z, kind, a, b, c, ground):
    """Depth (mm, 0 outside) of the ground point ``(x, y, z)`` inside a wrap
    object and the outward unit normal (ground axes) of its nearest surface."""
    dx, dy, dz = x - ground[0, 3], y - ground[1, 3], z - ground[2, 3]
    px = dx * ground[0, 0] + dy * ground[1, 0] + dz * ground[2, 0]
    py = dx * ground[0, 1] + dy * ground[1, 1] + dz * ground[2, 1]
    pz = dx * ground[0, 2] + dy * ground[1, 2] + dz * ground[2, 2]
    nx, ny, nz = 1.0, 0.0, 0.0
    if kind == SPHERE:
        length = np.sqrt(px * px + py * py + pz * pz)
        depth = a - length
        if length > 1e-12:
            nx, ny, nz = px / length, py / length, pz / length
    elif kind == CYLINDER:
        length = np.sqrt(px * px + py * py)
        to_side = a - length
        to_end = 0.5 * b - abs(pz)
        depth = min(to_side, to_end)
        if to_side <= to_end:
            if length > 1e-12:
                nx, ny, nz = px / length, py / length, 0.0
        else:
            nx, ny, nz = 0.0, 0.0, np.sign(pz) + (1.0 if pz == 0.0 else 0.0)
    elif kind == ELLIPSOID:
        qx, qy, qz = px / a, py / b, pz / c
        k = np.sqrt(qx * qx + qy * qy + qz * qz)
        gx, gy, gz = px / (a * a), py / (b * b), pz / (c * c)
        g = np.sqrt(gx * gx + gy * gy + gz * gz)
        if g > 1e-12:
            depth = (1.0 - k) * k / g
            nx, ny, nz = gx / g, gy / g, gz / g
        else:
            depth = min(a, min(b, c))
    else:
        length = np.sqrt(px * px + py * py)
        rx, ry = b, 0.0
        if length > 1e-12:
            rx, ry = px / length * b, py / length * b
        ox, oy, oz = px - rx, py - ry, pz
        length = np.sqrt(ox * ox + oy * oy + oz * oz)
        depth = a - length
        nx, ny, nz = 0.0, 0.0, 1.0
        if length > 1e-12:
            nx, ny, nz = ox / length, oy / length, oz / length
    if depth < 0.0:
        depth = 0.0
    return (
        depth,
        nx * ground[0, 0] + ny * ground[0, 1] + nz * ground[0, 2],
        nx * ground[1, 0] + ny * ground[1, 1] + nz * ground[1, 2],
        nx * ground[2, 0] + ny * ground[2, 1] + nz * ground[2, 2],
    )


@njit(cache=True, nogil=True, error_model="numpy")
def depth_normal(points, kind, a, b, c, ground):
    """:func:`pipeline.skeleton.wrap.wrap_depth` of ``points`` (N, 3): the
    depths (N,) and the outward normals (N, 3)."""
    count = points.shape[0]
    depth = np.empty(count)
    normal = np.empty((count, 3))
    for i in range(count):
        depth[i], normal[i, 0], normal[i, 1], normal[i, 2] = _depth_normal(
            points[i, 0], points[i, 1], points[i, 2], kind, a, b, c, ground
        )
    return depth, normal


@njit(cache=True, nogil=True, error_model="numpy")
def deepest(points, kind, a, b, c, ground):
    """The largest depth of ``points`` (N, 3) inside a wrap object (0 for none)."""
    out = 0.0
    for i in range(points.shape[0]):
        depth = _depth_normal(points[i, 0], points[i, 1], points[i, 2], kind, a, b, c, ground)[0]
        if depth > out:
            out = depth
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def push_to_centres(points, centres, kind, a, b, c, ground, held_depth, passes, tol, reach, facing):
    """Move the vertices ``points`` (N, 3) inside a wrap object towards their
    ``centres`` (N, 3), in place; returns the deepest depth found before.

    A vertex whose centre lies more than ``held_depth`` inside stays. Any
    other inside vertex makes at most ``passes`` first-order moves along its
    unit way to its centre, each its depth over the cosine between that way
    and the normal (at least ``facing``), and all of them together at most
    ``reach`` of the way; it stops once it is at most ``tol`` deep.
    """
    out = 0.0
    for i in range(points.shape[0]):
        x, y, z = points[i, 0], points[i, 1], points[i, 2]
        cx, cy, cz = centres[i, 0], centres[i, 1], centres[i, 2]
        if _depth_normal(cx, cy, cz, kind, a, b, c, ground)[0] > held_depth:
            continue
        depth = _depth_normal(x, y, z, kind, a, b, c, ground)[0]
        if not depth > 0.0:
            continue
        if depth > out:
            out = depth
        ox, oy, oz = x - cx, y - cy, z - cz
        room = reach * np.sqrt(ox * ox + oy * oy + oz * oz)
        length = max(room / reach, 1e-12)
        ix, iy, iz = -ox / length, -oy / length, -oz / length
        for _ in range(passes):
            depth, nx, ny, nz = _depth_normal(x, y, z, kind, a, b, c, ground)
            if not (depth > tol and room > 1e-9):
                break
            move = min(depth / max(ix * nx + iy * ny + iz * nz, facing), room)
            room -= move
            x += move * ix
            y += move * iy
            z += move * iz
        points[i, 0], points[i, 1], points[i, 2] = x, y, z
    return out
