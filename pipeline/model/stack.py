"""Wireframes of one resolution stacked on a leading muscle axis, with the
rest quantities that posing reads, computed once per stack so that a frame
loop poses every muscle with array operations only.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.model.line_of_action import (
    DENSE,
    _arc_table,
    _dense,
    centre_tangents,
    fitted_end_tangents,
    hermite_basis,
    hermite_curve,
    hermite_tangents,
)
from pipeline.model.rotations import _angles_between
from pipeline.model.slabs import crossing_slices, ring_moments, slab_volumes
from pipeline.model.wireframe import Wireframe, placement_coefficients, slice_depths


@dataclass(frozen=True, eq=False)
class WireframeStack:
    """Wireframes of one resolution stacked on a leading muscle axis (M),
    holding only what posing reads. Grids are component-first, (M, 3, S, L),
    so every coordinate of a muscle is one contiguous block.

    Default mode reads: each vertex's offset from its slice centre split
    along the rest line's tangent (``axial``) and across it (``radial``,
    what the fan check reaches with), each slice's rest frame (``rest_frames``,
    columns: its plane's normal, then its two in-plane axes) with every
    vertex's coordinates in it (``local``, (M, S, 3, L);
    ``local_extent``, each coordinate's largest size), the ring sums its
    slabs' volumes are made of (``ring_g``, ``ring_m1``, ``ring_m2``,
    ``ring_n``, :func:`~pipeline.model.slabs.ring_moments`; ``ring_area``, twice a slice's area as
    ``f^2`` and ``f`` coefficients of its in-plane factor), the rest tangents (``rest_tangents``, of the slice
    centres' polyline; ``line_tangents``, of the smooth rest Hermite curve
    whose end tangents best fit the centres,
    :func:`~pipeline.model.line_of_action.fitted_end_tangents`, along which
    slices are carried), the slices' parameters on the
    rest line (``sigma``) and the line's bow off that curve at
    :data:`~pipeline.model.line_of_action.DENSE` samples per gap (``dense_offsets``), the slices' arc
    positions, the depths they own (``arc_depths``) and the line's arc length, the contraction solved in arc
    length (``arc_placement``), the end caps' heights, every slab's rest
    volume and tendon share, which slice pairs already cross at rest, the
    rest angles between consecutive slices and each slice's largest radius.
    """

    wireframes: tuple[Wireframe, ...]
    in_plane: np.ndarray
    off_plane: np.ndarray
    placement: np.ndarray
    rest_positions: np.ndarray
    rest_depths: np.ndarray
    tendon: np.ndarray
    offsets: np.ndarray
    rest_normals: np.ndarray
    origin: np.ndarray
    direction: np.ndarray
    rest_length: np.ndarray
    tendon_length: np.ndarray
    axial: np.ndarray
    radial: np.ndarray
    rest_tangents: np.ndarray
    line_tangents: np.ndarray
    sigma: np.ndarray
    dense_sigma: np.ndarray
    dense_basis: np.ndarray
    dense_offsets: np.ndarray
    arc_positions: np.ndarray
    arc_depths: np.ndarray
    arc_length: np.ndarray
    arc_placement: np.ndarray
    cap_heights: np.ndarray
    rest_slab_volumes: np.ndarray
    slab_tendon: np.ndarray
    rest_crossing: np.ndarray
    rest_fan: np.ndarray
    rest_radius: np.ndarray
    rest_frames: np.ndarray
    local: np.ndarray
    local_extent: np.ndarray
    ring_g: np.ndarray
    ring_m1: np.ndarray
    ring_m2: np.ndarray
    ring_n: np.ndarray
    ring_area: np.ndarray

    @property
    def names(self) -> list[str]:
        return [w.name for w in self.wireframes]


def stack_wireframes(wireframes: Sequence[Wireframe]) -> WireframeStack:
    """Stack wireframes of one resolution for :func:`~pipeline.model.pose.pose_stack`.

    Raises
    ------
    MuscleBenchError
        For no wireframes or mixed resolutions.
    """
    wfs = tuple(wireframes)
    if not wfs:
        raise MuscleBenchError("pose: expected at least one wireframe, got none")
    shapes = {(w.long, w.lat) for w in wfs}
    if len(shapes) != 1:
        raise MuscleBenchError(f"pose: expected wireframes of one resolution to stack, got {sorted(shapes)}")

    def stack(attr):
        return np.stack([np.asarray(getattr(w, attr)) for w in wfs])

    tendon_length = np.array(
        [
            w.rest_positions[w.tendon_runs[0]] + w.rest_length_mm - w.rest_positions[w.long - 1 - w.tendon_runs[1]]
            for w in wfs
        ]
    )
    centres = stack("centres")
    origin = stack("origin")
    tangents = centre_tangents(centres)
    rel = stack("vertices") - centres[:, :, None, :]
    axial = np.sum(rel * tangents[:, :, None, :], axis=-1, keepdims=True) * tangents[:, :, None, :]
    chords = np.linalg.norm(np.diff(centres, axis=1), axis=2)
    sigma = np.concatenate([np.zeros((len(wfs), 1)), np.cumsum(chords, axis=1)], axis=1)
    sigma /= sigma[:, -1:]
    sigma[:, -1] = 1.0
    dense_sigma = _dense(sigma)
    ends = fitted_end_tangents(centres, sigma)
    line_tangents = hermite_tangents(origin, stack("insertion"), ends[:, 0], ends[:, 1], sigma)
    rest_curve = hermite_curve(origin, stack("insertion"), ends[:, 0], ends[:, 1], dense_sigma)
    residual = centres - rest_curve[:, ::DENSE]
    dense_offsets = _dense(residual)
    dense_rest = rest_curve + dense_offsets
    arc = _arc_table(dense_rest)
    arc_positions = arc[:, ::DENSE].copy()
    tendon = stack("tendon")
    arc_placement = np.stack([placement_coefficients(a, t)[0] for a, t in zip(arc_positions, tendon)])
    normals = np.stack([w.frames[:, 2] for w in wfs])
    cap_heights = stack("cap_heights")
    rest_rel = np.ascontiguousarray(np.moveaxis(stack("vertices") - origin[:, None, None, :], -1, 1))
    centres_rel = centres - origin[:, None, :]
    slabs = slab_volumes(rest_rel, centres_rel, normals, cap_heights)
    # bulging scales each slice in its own plane, so tilted slices stay planar
    plane_frames = stack("frames")
    rest_frames = np.stack([plane_frames[..., 2, :], plane_frames[..., 0, :], plane_frames[..., 1, :]], axis=-1)
    local = np.ascontiguousarray(np.einsum("msji,mslj->msil", rest_frames, rel))
    moments = ring_moments(local)
    normals_local = np.einsum("msji,msj->msi", rest_frames, normals)
    along = normals_local * moments["g"]
    return WireframeStack(
        wireframes=wfs,
        in_plane=np.ascontiguousarray(np.moveaxis(stack("in_plane"), -1, 1)),
        off_plane=np.ascontiguousarray(np.moveaxis(stack("off_plane"), -1, 1)),
        placement=stack("placement"),
        rest_positions=stack("rest_positions"),
        rest_depths=stack("rest_depths"),
        tendon=stack("tendon"),
        offsets=stack("offsets"),
        rest_normals=np.stack([w.frames[:, 2] for w in wfs]),
        origin=stack("origin"),
        direction=np.stack([w.rest_direction for w in wfs]),
        rest_length=np.array([w.rest_length_mm for w in wfs]),
        tendon_length=tendon_length,
        axial=np.ascontiguousarray(np.moveaxis(axial, -1, 1)),
        radial=np.ascontiguousarray(np.moveaxis(rel - axial, -1, 1)),
        rest_tangents=tangents,
        line_tangents=line_tangents,
        sigma=sigma,
        dense_sigma=dense_sigma,
        dense_basis=hermite_basis(dense_sigma),
        dense_offsets=dense_offsets,
        arc_positions=arc_positions,
        arc_depths=slice_depths(arc_positions),
        arc_length=arc[:, -1].copy(),
        arc_placement=arc_placement,
        cap_heights=cap_heights,
        rest_slab_volumes=slabs,
        slab_tendon=0.5 * (tendon[:, 1:] + tendon[:, :-1]),
        rest_crossing=crossing_slices(rest_rel, centres_rel, normals),
        rest_fan=_angles_between(normals[:, :-1], normals[:, 1:]),
        rest_radius=np.linalg.norm(rel, axis=-1).max(axis=-1),
        rest_frames=rest_frames,
        local=local,
        local_extent=np.abs(local).max(axis=-1),
        ring_g=moments["g"],
        ring_m1=moments["m1"],
        ring_m2=moments["m2"],
        ring_n=moments["n"],
        ring_area=np.stack([along[..., 0], along[..., 1] + along[..., 2]], axis=-1),
    )
