"""Compiled loops of the muscle model's vertex-level work: placing posed
slices into the padded grids, the 3x3-rule normals, and the ring sums that
slab volumes and slice areas are made of.

Each is one pass over the grid per muscle, where the same arithmetic in numpy
takes a dozen passes and as many temporaries. The loops are compiled by
numba on first use (cached on disk, so later processes only load them) and
release the GIL, so a worker posing frames ahead does not hold up the GUI
thread. This module imports numba; its callers import it lazily, so nothing
is compiled or loaded until the first pose.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, nogil=True, error_model="numpy")
def pad(ext, grid, origins):
    """Clamp the end slices and wrap the vertices of ``ext``'s inner block,
    and write the inner block plus ``origins`` (M, 3) into ``grid``."""
    m_count, _, s_ext, l_ext = ext.shape
    s_count, l_count = s_ext - 2, l_ext - 2
    for m in range(m_count):
        for c in range(3):
            o = origins[m, c]
            for s in range(1, s_count + 1):
                row = ext[m, c, s]
                row[0] = row[l_count]
                row[l_count + 1] = row[1]
                out = grid[m, c, s - 1]
                for j in range(l_count):
                    out[j] = row[j + 1] + o
            for j in range(l_ext):
                ext[m, c, 0, j] = ext[m, c, 1, j]
                ext[m, c, s_ext - 1, j] = ext[m, c, s_count, j]


@njit(cache=True, nogil=True, error_model="numpy")
def normals(ext, normal):
    """Unit normals (M, 3, S, L) by the 3x3 rule from a padded grid (see
    :func:`pipeline.model.normals._normals_soa`)."""
    m_count, _, s_ext, l_ext = ext.shape
    for m in range(m_count):
        for s in range(s_ext - 2):
            px, py, pz = ext[m, 0, s], ext[m, 1, s], ext[m, 2, s]
            qx, qy, qz = ext[m, 0, s + 2], ext[m, 1, s + 2], ext[m, 2, s + 2]
            outx, outy, outz = normal[m, 0, s], normal[m, 1, s], normal[m, 2, s]
            for j in range(l_ext - 2):
                ax = qx[j + 2] - px[j]
                ay = qy[j + 2] - py[j]
                az = qz[j + 2] - pz[j]
                bx = px[j + 2] - qx[j]
                by = py[j + 2] - qy[j]
                bz = pz[j + 2] - qz[j]
                nx = by * az - bz * ay
                ny = bz * ax - bx * az
                nz = bx * ay - by * ax
                length = np.sqrt(nx * nx + ny * ny + nz * nz)
                outx[j] = nx / length
                outy[j] = ny / length
                outz[j] = nz / length


@njit(cache=True, nogil=True, error_model="numpy")
def place_default(frames, scales, centres, local, ext):
    """Default mode's surfaces: slice ``s`` of muscle ``m`` placed as ``c +
    F diag(1, f, f) p``, written into the inner block of the padded relative
    grids ``ext`` (M, 3, S + 2, L + 2) (then :func:`pad` them).

    Parameters
    ----------
    frames : (M, S, 3, 3) ndarray
        Posed slice frames (columns: normal, then the two in-plane axes).
    scales : (M, S) ndarray
        In-plane factors ``f``.
    centres : (M, S, 3) ndarray
        Slice centres relative to the origins.
    local : (M, S, 3, L) ndarray
        Rest coordinates ``p`` in the slices' frames.
    """
    m_count, s_count = scales.shape
    l_count = local.shape[3]
    for m in range(m_count):
        for s in range(s_count):
            f = scales[m, s]
            for c in range(3):
                a = frames[m, s, c, 0]
                b = frames[m, s, c, 1] * f
                d = frames[m, s, c, 2] * f
                e = centres[m, s, c]
                row = ext[m, c, s + 1]
                for j in range(l_count):
                    row[j + 1] = a * local[m, s, 0, j] + b * local[m, s, 1, j] + d * local[m, s, 2, j] + e


@njit(cache=True, nogil=True, error_model="numpy")
def place_thesis(rotations, scales, in_plane, off_plane, centres, ext):
    """Thesis mode's surfaces: slice ``s`` placed as ``c + R (f q + h)`` with
    ``q`` the in-plane layout and ``h`` the off-plane offset (M, 3, S, L),
    written as :func:`place_default` writes them."""
    m_count, s_count = scales.shape
    l_count = in_plane.shape[3]
    for m in range(m_count):
        for s in range(s_count):
            f = scales[m, s]
            for c in range(3):
                r0, r1, r2 = rotations[m, s, c, 0], rotations[m, s, c, 1], rotations[m, s, c, 2]
                e = centres[m, s, c]
                row = ext[m, c, s + 1]
                for j in range(l_count):
                    q0 = f * in_plane[m, 0, s, j] + off_plane[m, 0, s, j]
                    q1 = f * in_plane[m, 1, s, j] + off_plane[m, 1, s, j]
                    q2 = f * in_plane[m, 2, s, j] + off_plane[m, 2, s, j]
                    row[j + 1] = r0 * q0 + r1 * q1 + r2 * q2 + e


@njit(cache=True, nogil=True, error_model="numpy")
def fan_vectors(ext):
    """``sum over l of p_l x p_(l+1)`` of every slice of padded grids (M, 3,
    S + 2, L + 2), (M, 3, S): twice the fan's area vector, whatever its apex."""
    m_count, _, s_ext, l_ext = ext.shape
    out = np.zeros((m_count, 3, s_ext - 2))
    for m in range(m_count):
        for s in range(1, s_ext - 1):
            fx = 0.0
            fy = 0.0
            fz = 0.0
            for j in range(1, l_ext - 1):
                ax, ay, az = ext[m, 0, s, j], ext[m, 1, s, j], ext[m, 2, s, j]
                bx, by, bz = ext[m, 0, s, j + 1], ext[m, 1, s, j + 1], ext[m, 2, s, j + 1]
                fx += ay * bz - az * by
                fy += az * bx - ax * bz
                fz += ax * by - ay * bx
            out[m, 0, s - 1] = fx
            out[m, 1, s - 1] = fy
            out[m, 2, s - 1] = fz
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def slab_sides(ext):
    """Six times the volume under each slab's strip of quads (two triangles
    ``p00 p01 p11`` and ``p00 p11 p10`` each, determinants about the grid's
    reference point), (M, S - 1), from padded grids (M, 3, S + 2, L + 2)."""
    m_count, _, s_ext, l_ext = ext.shape
    out = np.zeros((m_count, s_ext - 3))
    for m in range(m_count):
        for s in range(1, s_ext - 2):
            total = 0.0
            for j in range(1, l_ext - 1):
                ax, ay, az = ext[m, 0, s, j], ext[m, 1, s, j], ext[m, 2, s, j]
                bx, by, bz = ext[m, 0, s, j + 1], ext[m, 1, s, j + 1], ext[m, 2, s, j + 1]
                cx, cy, cz = ext[m, 0, s + 1, j], ext[m, 1, s + 1, j], ext[m, 2, s + 1, j]
                ex, ey, ez = ext[m, 0, s + 1, j + 1], ext[m, 1, s + 1, j + 1], ext[m, 2, s + 1, j + 1]
                dx, dy, dz = bx - cx, by - cy, bz - cz
                total += ax * (dy * ez - dz * ey) + ay * (dz * ex - dx * ez) + az * (dx * ey - dy * ex)
            out[m, s - 1] = total
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def cubic_roots(cubic, iterations):
    """Newton's root from 0 of each muscle's cubic ``c0 + c1 x + c2 x^2 +
    c3 x^3`` (coefficients (4, M)), each muscle stepping until its own step
    is below rounding (at most ``iterations`` steps), so a muscle's root does
    not depend on the others posed with it."""
    m_count = cubic.shape[1]
    out = np.zeros(m_count)
    for m in range(m_count):
        c0, c1, c2, c3 = cubic[0, m], cubic[1, m], cubic[2, m], cubic[3, m]
        x = 0.0
        for _ in range(iterations):
            value = c0 + x * (c1 + x * (c2 + x * c3))
            slope = c1 + x * (2.0 * c2 + 3.0 * x * c3)
            step = value / (1.0 if slope == 0.0 else slope)
            x -= step
            if abs(step) <= 1e-15 * (1.0 + abs(x)):
                break
        out[m] = x
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _block_sums(q, w, transpose):
    """Sums of ``q * w`` (``q^T * w`` with ``transpose``) over the 3x3
    blocks along/across: 00, 0r, r0, rr."""
    b00 = b0r = br0 = brr = 0.0
    for i in range(3):
        for j in range(3):
            v = (q[j, i] if transpose else q[i, j]) * w[i, j]
            if i == 0:
                if j == 0:
                    b00 += v
                else:
                    b0r += v
            elif j == 0:
                br0 += v
            else:
                brr += v
    return b00, b0r, br0, brr


@njit(cache=True, nogil=True, error_model="numpy")
def slab_polynomials(frames, centres, ring_g, ring_m1, ring_m2, ring_n, ring_area, cap_heights):
    """Six times each slab's volume as a cubic in its two slices' factors,
    (M, S - 1, 8): :func:`pipeline.model.bulge.slab_polynomials` slab by slab."""
    m_count, s_count = frames.shape[0], frames.shape[1]
    k = np.zeros((m_count, s_count - 1, 8))
    q = np.zeros((3, 3))
    e = np.zeros(3)
    step = np.zeros(3)
    cq = np.zeros((3, 3))
    for m in range(m_count):
        for s in range(s_count - 1):
            for i in range(3):
                for j in range(3):
                    total = 0.0
                    for a in range(3):
                        total += frames[m, s, a, i] * frames[m, s + 1, a, j]
                    q[i, j] = total
            for i in range(3):
                total = 0.0
                for a in range(3):
                    total += frames[m, s, a, i] * (centres[m, s + 1, a] - centres[m, s, a])
                e[i] = total
            for i in range(3):
                total = 0.0
                for a in range(3):
                    total += q[a, i] * e[a]
                step[i] = total * ring_g[m, s + 1, i]
            # row a of Q^T [e] is e x (column a of Q)
            for a in range(3):
                cq[a, 0] = e[1] * q[2, a] - e[2] * q[1, a]
                cq[a, 1] = e[2] * q[0, a] - e[0] * q[2, a]
                cq[a, 2] = e[0] * q[1, a] - e[1] * q[0, a]
            am = _block_sums(q, ring_m1[m, s], False)
            bm = _block_sums(q, ring_m2[m, s], True)
            nm = _block_sums(cq, ring_n[m, s], False)
            g0, g1, g2 = ring_g[m, s, 0], ring_g[m, s, 1], ring_g[m, s, 2]
            out = k[m, s]
            out[0] = -nm[0]
            out[1] = e[1] * g1 + e[2] * g2 + am[2] - nm[1]
            out[2] = step[1] + step[2] - nm[2] - bm[2]
            out[3] = e[0] * g0 + am[0]
            out[4] = am[3] - nm[3] - bm[3]
            out[5] = step[0] - bm[0]
            out[6] = am[1]
            out[7] = -bm[1]
        k[m, 0, 1] += cap_heights[m, 0] * ring_area[m, 0, 1]
        k[m, 0, 3] += cap_heights[m, 0] * ring_area[m, 0, 0]
        k[m, s_count - 2, 2] += cap_heights[m, 1] * ring_area[m, s_count - 1, 1]
        k[m, s_count - 2, 5] += cap_heights[m, 1] * ring_area[m, s_count - 1, 0]
    return k


@njit(cache=True, nogil=True, error_model="numpy")
def _slab_cubic(c, f0, f1):
    """Six times a slab's volume: its coefficients ``c`` (8,) of
    :func:`slab_polynomials` at its two slices' factors."""
    return (
        c[0]
        + c[1] * f0
        + c[2] * f1
        + c[3] * f0 * f0
        + c[4] * f0 * f1
        + c[5] * f1 * f1
        + c[6] * f0 * f0 * f1
        + c[7] * f0 * f1 * f1
    )


@njit(cache=True, nogil=True, error_model="numpy")
def cubic_values(coefficients, scales, shape, nodes):
    """Six times each muscle's volume (len(nodes), M) with the slices'
    factors ``scales + x shape`` at the bulges ``x`` of ``nodes``."""
    m_count, slabs = coefficients.shape[0], coefficients.shape[1]
    out = np.zeros((nodes.shape[0], m_count))
    for n in range(nodes.shape[0]):
        x = nodes[n]
        for m in range(m_count):
            total = 0.0
            for s in range(slabs):
                f0 = scales[m, s] + x * shape[m, s]
                f1 = scales[m, s + 1] + x * shape[m, s + 1]
                total += _slab_cubic(coefficients[m, s], f0, f1)
            out[n, m] = total
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def crossing_depth(frames, centres, normals, factors, local_extent, local):
    """How far (mm) consecutive slices posed as ``c + F diag(1, f, f) p``
    reach past each other's planes, (M, S - 1): see
    :func:`pipeline.model.crossing._crossing`."""
    m_count, s_count = factors.shape
    l_count = local.shape[3]
    depth = np.full((m_count, s_count - 1), -np.inf)
    ahead = np.zeros((s_count - 1, 3))
    behind = np.zeros((s_count - 1, 3))
    gap_ahead = np.zeros(s_count - 1)
    gap_behind = np.zeros(s_count - 1)
    for m in range(m_count):
        near = False
        for s in range(s_count - 1):
            ga = 0.0
            gb = 0.0
            for c in range(3):
                d = centres[m, s + 1, c] - centres[m, s, c]
                ga += d * normals[m, s, c]
                gb += d * normals[m, s + 1, c]
            gap_ahead[s], gap_behind[s] = ga, gb
            reach_ahead = 0.0
            reach_behind = 0.0
            for i in range(3):
                a = 0.0
                b = 0.0
                for c in range(3):
                    a += normals[m, s, c] * frames[m, s + 1, c, i]
                    b += normals[m, s + 1, c] * frames[m, s, c, i]
                if i > 0:
                    a *= factors[m, s + 1]
                    b *= factors[m, s]
                ahead[s, i], behind[s, i] = a, b
                reach_ahead += abs(a) * local_extent[m, s + 1, i]
                reach_behind += abs(b) * local_extent[m, s, i]
            if ga - reach_ahead <= 0.0 or gb - reach_behind <= 0.0:
                near = True
        if not near:
            continue
        for s in range(s_count - 1):
            low = np.inf
            high = -np.inf
            for j in range(l_count):
                a = ahead[s, 0] * local[m, s + 1, 0, j] + ahead[s, 1] * local[m, s + 1, 1, j]
                a += ahead[s, 2] * local[m, s + 1, 2, j]
                b = behind[s, 0] * local[m, s, 0, j] + behind[s, 1] * local[m, s, 1, j]
                b += behind[s, 2] * local[m, s, 2, j]
                low = min(low, a)
                high = max(high, b)
            depth[m, s] = max(-(low + gap_ahead[s]), high - gap_behind[s])
    return depth


@njit(cache=True, nogil=True, error_model="numpy")
def hermite_points(basis, controls, offsets):
    """``basis @ controls + offsets``: (M, N, 4) Hermite weights, (M, 4, 3)
    control rows and (M, N, 3) offsets to (M, N, 3) curve points."""
    m_count, n_count = offsets.shape[0], offsets.shape[1]
    out = np.empty((m_count, n_count, 3))
    for m in range(m_count):
        for n in range(n_count):
            w0, w1, w2, w3 = basis[m, n, 0], basis[m, n, 1], basis[m, n, 2], basis[m, n, 3]
            for c in range(3):
                value = w0 * controls[m, 0, c] + w1 * controls[m, 1, c]
                value += w2 * controls[m, 2, c]
                value += w3 * controls[m, 3, c]
                out[m, n, c] = value + offsets[m, n, c]
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def arc_table(curve):
    """(M, N) arc length from the first sample of polylines (M, N, 3)."""
    m_count, n_count = curve.shape[0], curve.shape[1]
    out = np.empty((m_count, n_count))
    for m in range(m_count):
        total = 0.0
        out[m, 0] = 0.0
        for n in range(1, n_count):
            dx = curve[m, n, 0] - curve[m, n - 1, 0]
            dy = curve[m, n, 1] - curve[m, n - 1, 1]
            dz = curve[m, n, 2] - curve[m, n - 1, 2]
            total += np.sqrt(dx * dx + dy * dy + dz * dz)
            out[m, n] = total
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def along(curve, arc, targets):
    """Points (M, K, C) at arc lengths ``targets`` (M, K) along polylines
    ``curve`` (M, N, C) with arc tables ``arc`` (M, N): linear between the
    samples either side, clamped to the ends."""
    m_count, k_count = targets.shape
    n_count, c_count = arc.shape[1], curve.shape[2]
    out = np.empty((m_count, k_count, c_count))
    for m in range(m_count):
        table = arc[m]
        for k in range(k_count):
            t = targets[m, k]
            j = np.searchsorted(table, t, side="right") - 1
            j = min(max(j, 0), n_count - 2)
            a0, a1 = table[j], table[j + 1]
            frac = (t - a0) / max(a1 - a0, 1e-300)
            frac = min(max(frac, 0.0), 1.0)
            for c in range(c_count):
                p0 = curve[m, j, c]
                out[m, k, c] = p0 + frac * (curve[m, j + 1, c] - p0)
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def slab_values(coefficients, factors):
    """Slab volumes (M, S - 1) of :func:`slab_polynomials` at radial factors (M, S)."""
    m_count, slabs = coefficients.shape[0], coefficients.shape[1]
    out = np.empty((m_count, slabs))
    for m in range(m_count):
        for s in range(slabs):
            out[m, s] = _slab_cubic(coefficients[m, s], factors[m, s], factors[m, s + 1]) / 6.0
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def turned_onto(base, rest_tangents, tangents):
    """``R base`` (M, S, 3, 3) with ``R`` the smallest rotation taking each
    slice's carried tangent ``base @ rest_tangent`` onto ``tangents`` (M, S,
    3), by :func:`pipeline.model.rotations.rotation_between`'s entrywise
    form; and (M, S) where the two are more than 120 degrees apart, which
    that form does not serve (the caller redoes those)."""
    m_count, s_count = tangents.shape[0], tangents.shape[1]
    out = np.empty((m_count, s_count, 3, 3))
    far = np.zeros((m_count, s_count), np.bool_)
    r = np.empty((3, 3))
    for m in range(m_count):
        for s in range(s_count):
            a0 = base[m, s, 0, 0] * rest_tangents[m, s, 0] + base[m, s, 0, 1] * rest_tangents[m, s, 1]
            a0 += base[m, s, 0, 2] * rest_tangents[m, s, 2]
            a1 = base[m, s, 1, 0] * rest_tangents[m, s, 0] + base[m, s, 1, 1] * rest_tangents[m, s, 1]
            a1 += base[m, s, 1, 2] * rest_tangents[m, s, 2]
            a2 = base[m, s, 2, 0] * rest_tangents[m, s, 0] + base[m, s, 2, 1] * rest_tangents[m, s, 1]
            a2 += base[m, s, 2, 2] * rest_tangents[m, s, 2]
            b0, b1, b2 = tangents[m, s, 0], tangents[m, s, 1], tangents[m, s, 2]
            v0 = a1 * b2 - a2 * b1
            v1 = a2 * b0 - a0 * b2
            v2 = a0 * b1 - a1 * b0
            c = a0 * b0 + a1 * b1 + a2 * b2
            if c < -0.5:
                far[m, s] = True
                continue
            w0, w1, w2 = v0 / (1.0 + c), v1 / (1.0 + c), v2 / (1.0 + c)
            r[0, 0], r[0, 1], r[0, 2] = w0 * v0 + c, w0 * v1 - v2, w0 * v2 + v1
            r[1, 0], r[1, 1], r[1, 2] = w1 * v0 + v2, w1 * v1 + c, w1 * v2 - v0
            r[2, 0], r[2, 1], r[2, 2] = w2 * v0 - v1, w2 * v1 + v0, w2 * v2 + c
            for i in range(3):
                for j in range(3):
                    value = r[i, 0] * base[m, s, 0, j] + r[i, 1] * base[m, s, 1, j]
                    out[m, s, i, j] = value + r[i, 2] * base[m, s, 2, j]
    return out, far


@njit(cache=True, nogil=True, error_model="numpy")
def frames_and_normals(rotations, rest_frames, rest_normals):
    """Posed slice frames ``R F0`` (M, S, 3, 3) and normals ``R n0`` (M, S, 3)."""
    m_count, s_count = rotations.shape[0], rotations.shape[1]
    frames = np.empty((m_count, s_count, 3, 3))
    normals = np.empty((m_count, s_count, 3))
    for m in range(m_count):
        for s in range(s_count):
            for i in range(3):
                r0, r1, r2 = rotations[m, s, i, 0], rotations[m, s, i, 1], rotations[m, s, i, 2]
                for j in range(3):
                    frames[m, s, i, j] = (
                        r0 * rest_frames[m, s, 0, j] + r1 * rest_frames[m, s, 1, j] + r2 * rest_frames[m, s, 2, j]
                    )
                normals[m, s, i] = r0 * rest_normals[m, s, 0] + r1 * rest_normals[m, s, 1] + r2 * rest_normals[m, s, 2]
    return frames, normals


@njit(cache=True, nogil=True, error_model="numpy")
def centre_tangents(centres):
    """Unit tangents (M, S, 3) of polylines (M, S, 3): central differences
    inside, one-sided at the ends."""
    m_count, s_count = centres.shape[0], centres.shape[1]
    out = np.empty((m_count, s_count, 3))
    for m in range(m_count):
        for s in range(s_count):
            lo = max(s - 1, 0)
            hi = min(s + 1, s_count - 1)
            dx = centres[m, hi, 0] - centres[m, lo, 0]
            dy = centres[m, hi, 1] - centres[m, lo, 1]
            dz = centres[m, hi, 2] - centres[m, lo, 2]
            length = np.sqrt(dx * dx + dy * dy + dz * dz)
            out[m, s, 0], out[m, s, 1], out[m, s, 2] = dx / length, dy / length, dz / length
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def _axis_angle(fraction, rotvec):
    """Angle and unit axis of ``fraction`` times the rotation vector
    ``rotvec`` (3,); a zero axis for no turn."""
    r0, r1, r2 = fraction * rotvec[0], fraction * rotvec[1], fraction * rotvec[2]
    angle = np.sqrt(r0 * r0 + r1 * r1 + r2 * r2)
    if angle > 1e-15:
        return angle, r0 / angle, r1 / angle, r2 / angle
    return angle, 0.0, 0.0, 0.0


@njit(cache=True, nogil=True, error_model="numpy")
def rotate_shared(fractions, rotvecs, vectors):
    """Vectors (M, N, 3) each turned by ``fractions`` (M, N) of its muscle's
    rotation vector (M, 3), by Rodrigues' formula (as
    :func:`pipeline.model.rotations._rotate` of ``fractions * rotvecs``)."""
    m_count, n_count = fractions.shape
    out = np.empty((m_count, n_count, 3))
    for m in range(m_count):
        for n in range(n_count):
            angle, k0, k1, k2 = _axis_angle(fractions[m, n], rotvecs[m])
            c, s = np.cos(angle), np.sin(angle)
            v0, v1, v2 = vectors[m, n, 0], vectors[m, n, 1], vectors[m, n, 2]
            along = (k0 * v0 + k1 * v1 + k2 * v2) * (1.0 - c)
            out[m, n, 0] = v0 * c + (k1 * v2 - k2 * v1) * s + k0 * along
            out[m, n, 1] = v1 * c + (k2 * v0 - k0 * v2) * s + k1 * along
            out[m, n, 2] = v2 * c + (k0 * v1 - k1 * v0) * s + k2 * along
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def shared_rotations(fractions, rotvecs, after):
    """``R(f w) A`` (M, S, 3, 3): the rotation of ``fractions`` (M, S) of each
    muscle's rotation vector ``w`` (M, 3) (Rodrigues, as
    :func:`pipeline.model.rotations._rodrigues`) times its matrix ``after``
    (M, 3, 3)."""
    m_count, s_count = fractions.shape
    out = np.empty((m_count, s_count, 3, 3))
    kx = np.zeros((3, 3))
    r = np.empty((3, 3))
    for m in range(m_count):
        for s in range(s_count):
            angle, k0, k1, k2 = _axis_angle(fractions[m, s], rotvecs[m])
            kx[0, 1], kx[0, 2] = -k2, k1
            kx[1, 0], kx[1, 2] = k2, -k0
            kx[2, 0], kx[2, 1] = -k1, k0
            sn, cs = np.sin(angle), 1.0 - np.cos(angle)
            for i in range(3):
                for j in range(3):
                    square = kx[i, 0] * kx[0, j] + kx[i, 1] * kx[1, j] + kx[i, 2] * kx[2, j]
                    r[i, j] = (1.0 if i == j else 0.0) + sn * kx[i, j] + cs * square
            for i in range(3):
                for j in range(3):
                    value = r[i, 0] * after[m, 0, j] + r[i, 1] * after[m, 1, j]
                    out[m, s, i, j] = value + r[i, 2] * after[m, 2, j]
    return out


@njit(cache=True, nogil=True, error_model="numpy")
def rotation_vectors(matrices):
    """Rotation vectors (N, 3) of rotation matrices (N, 3, 3), through the
    unit quaternion taken from the largest of the trace and the diagonal (as
    :meth:`scipy.spatial.transform.Rotation.from_matrix` and ``as_rotvec``)."""
    n_count = matrices.shape[0]
    out = np.empty((n_count, 3))
    q = np.empty(4)
    for n in range(n_count):
        a = matrices[n]
        trace = a[0, 0] + a[1, 1] + a[2, 2]
        choice = 3
        best = trace
        for i in range(3):
            if a[i, i] > best:
                best, choice = a[i, i], i
        if choice == 3:
            q[0] = a[2, 1] - a[1, 2]
            q[1] = a[0, 2] - a[2, 0]
            q[2] = a[1, 0] - a[0, 1]
            q[3] = 1.0 + trace
        else:
            i = choice
            j = (i + 1) % 3
            k = (j + 1) % 3
            q[i] = 1.0 - trace + 2.0 * a[i, i]
            q[j] = a[j, i] + a[i, j]
            q[k] = a[k, i] + a[i, k]
            q[3] = a[k, j] - a[j, k]
        norm = np.sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3])
        sign = -1.0 if q[3] < 0.0 else 1.0
        x, y, z, w = sign * q[0] / norm, sign * q[1] / norm, sign * q[2] / norm, sign * q[3] / norm
        angle = 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), w)
        if angle <= 1e-3:
            angle2 = angle * angle
            scale = 2.0 + angle2 / 12.0 + 7.0 * angle2 * angle2 / 2880.0
        else:
            scale = angle / np.sin(angle / 2.0)
        out[n, 0], out[n, 1], out[n, 2] = scale * x, scale * y, scale * z
    return out
