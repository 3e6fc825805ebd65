"""Keeping consecutive slices of a bent muscle from crossing: the limit on
how fast slice planes may turn where the line of action bends tightly, the
shares of the turn towards the line's tangent that slices try, and the
check of posed slices against their neighbours' planes.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.model.rotations import _angles_between, _rodrigues
from pipeline.model.stack import WireframeStack

#: How much further than the slices reach two consecutive slice planes must
#: meet (see :func:`fan_limited`).
FAN_MARGIN = 1.5
#: Shares of the turn from the ends' shared-out rotations to the line's
#: tangent that slices take, tried in order while consecutive slices cross.
TURN_SHARES = (1.0, 0.8, 0.6, 0.4, 0.2, 0.0)
#: How many times :func:`fan_limited` shares a bend's turn out on its own result.
FAN_PASSES = 3


def fan_limited(
    rotations: np.ndarray,
    centres: np.ndarray,
    rest_normals: np.ndarray,
    rest_fan: np.ndarray,
    radial: np.ndarray,
    scales: np.ndarray,
    reach_bound: np.ndarray | None = None,
    axial: np.ndarray | None = None,
) -> np.ndarray:
    """Slice rotations (M, S, 3, 3) whose consecutive planes do not meet
    inside the muscle where the line of action bends tightly.

    When a slice plane turns by ``phi`` towards direction ``b`` from one
    slice to the next, the two planes meet ``g / sin(phi)`` from the centres
    on the ``b`` side, ``g`` the gap between the planes (the step between the
    centres along either normal, the smaller); the slices reach ``w`` that
    way (the furthest of their posed vertices, from ``radial`` (M, 3, S, L),
    offsets from the centres across the line before turning, times
    ``scales`` (M, S), plus ``axial``, the offsets along it), so they stay
    apart while ``sin(phi)`` is under ``g / (m w)``, ``m`` being
    :data:`FAN_MARGIN` (or while ``phi`` is under their rest angle, if
    larger). Where the perpendicular slices of a bend turn faster than that,
    the slices take the orientations the perpendicular ones have a little
    earlier or later along the sequence: the turn is shared out, in
    proportion to the room left, over the gaps that have some (in proportion
    to the room itself when there is not enough), and the end slices keep
    theirs. Slices so turned tilt against the line, which narrows the gaps
    between their planes, so the sharing is repeated on its own result, up
    to :data:`FAN_PASSES` times, until every turn fits. Muscles whose bends
    need none of this are returned unchanged; ``reach_bound`` (M, S), a
    bound on each slice's reach when known, lets a frame whose every turn is
    within the room that radius leaves skip the directional reach.
    """
    step = np.diff(centres, axis=1)
    offsets = radial * scales[:, None, :, None]
    if axial is not None:
        offsets = offsets + axial
    for _ in range(FAN_PASSES):
        normals = np.einsum("msij,msj->msi", rotations, rest_normals)
        n0, n1 = normals[:, :-1], normals[:, 1:]
        phi = _angles_between(n0, n1)
        gap = np.maximum(np.minimum(np.sum(step * n0, axis=2), np.sum(step * n1, axis=2)), 0.0)
        if reach_bound is not None:
            widest = np.maximum(reach_bound[:, :-1], reach_bound[:, 1:])
            if np.all(phi <= np.maximum(rest_fan + 1e-9, _room(gap, widest))):
                return rotations
            reach_bound = None
        towards = n1 - np.sum(n1 * n0, axis=2, keepdims=True) * n0
        towards /= np.maximum(np.linalg.norm(towards, axis=2, keepdims=True), 1e-15)
        posed = np.einsum("msij,mjsl->msil", rotations, offsets)
        reach = np.maximum(
            np.einsum("msil,msi->msl", posed[:, :-1], towards).max(axis=2),
            np.einsum("msil,msi->msl", posed[:, 1:], towards).max(axis=2),
        )
        room = np.maximum(rest_fan + 1e-9, _room(gap, reach))
        tight = np.any(phi > room, axis=1)
        if not np.any(tight):
            return rotations
        rotations = _shared_out(rotations, phi, room, tight)
    return rotations


def _room(gap: np.ndarray, reach: np.ndarray) -> np.ndarray:
    """The largest turn between consecutive slice planes ``gap`` apart whose
    meeting line stays :data:`FAN_MARGIN` times ``reach`` away."""
    return np.arcsin(np.minimum(1.0, gap / (FAN_MARGIN * np.maximum(reach, 1e-9))))


def _shared_out(rotations: np.ndarray, phi: np.ndarray, room: np.ndarray, tight: np.ndarray) -> np.ndarray:
    """The turns ``phi`` (M, S - 1) of the ``tight`` muscles' slices shared
    out in proportion to ``room`` (see :func:`fan_limited`)."""
    out = rotations.copy()
    for k in np.flatnonzero(tight):
        total = phi[k].sum()
        if room[k].sum() <= total:
            turn = room[k] * (total / room[k].sum())
        else:
            turn = np.minimum(phi[k], room[k])
            slack = room[k] - turn
            turn = turn + slack * ((total - turn.sum()) / slack.sum())
        wanted = np.concatenate([[0.0], np.cumsum(turn)])
        have = np.concatenate([[0.0], np.cumsum(phi[k])])
        j = np.clip(np.searchsorted(have, wanted, side="right") - 1, 0, len(phi[k]) - 1)
        f = np.clip((wanted - have[j]) / np.maximum(phi[k][j], 1e-15), 0.0, 1.0)
        step = Rotation.from_matrix(np.swapaxes(rotations[k, :-1], 1, 2) @ rotations[k, 1:]).as_rotvec()
        out[k] = rotations[k, j] @ _rodrigues(f[:, None] * step[j])
        out[k, 0], out[k, -1] = rotations[k, 0], rotations[k, -1]
    return out


def _crossing(
    frames: np.ndarray, centres: np.ndarray, normals: np.ndarray, factors: np.ndarray, stack: "WireframeStack"
) -> np.ndarray:
    """:func:`~pipeline.model.slabs.crossing_slices` for slices posed as ``c + F diag(1, f, f) p``,
    read from the rest coordinates ``p`` with each plane's normal taken into
    the other slice's frame: (M, S - 1) how far (mm) each pair's slices reach
    past each other's planes (crossing where >= 0; ``-inf`` for pairs kept
    apart by the bound). Each coordinate's largest size per slice bounds how
    far a slice reaches towards its neighbour's plane; only muscles whose
    bound comes within a slice's plane are checked vertex by vertex."""
    from pipeline.model import kernels

    return kernels.crossing_depth(
        np.ascontiguousarray(frames, dtype=float),
        np.ascontiguousarray(centres, dtype=float),
        np.ascontiguousarray(normals, dtype=float),
        np.ascontiguousarray(factors, dtype=float),
        stack.local_extent,
        stack.local,
    )
