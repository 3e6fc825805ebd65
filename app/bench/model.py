"""Benchmark of the muscle model: all 31 synthetic muscles posed and
measured per frame over a stretch, at 15x15, 40x40 and 100x100, against
thesis mode and a plain per-vertex Python implementation of thesis mode's
posing (kept here, not in the pipeline) measured in the same run; with the
model's fidelity (:mod:`app.bench.fidelity`) and its poses on a skeleton
(:mod:`app.bench.skeleton`).
"""

from __future__ import annotations

import math
import time
import tracemalloc

import numpy as np

from app.bench.fidelity import REAL_MESHES as REAL_MESHES
from app.bench.fidelity import fidelity
from app.bench.fidelity import find_real_meshes as find_real_meshes
from pipeline.model.measures import measure_stack
from pipeline.model.pose import pose_stack, stack_wireframes
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.model.trajectory import stretch_trajectory
from pipeline.model.wireframe import TENDON_TOL, build_wireframe

RESOLUTIONS = (15, 40, 100)


def _reference_positions(rest: list[float], tendon: list[float], length: float) -> list[float]:
    """The contraction slice by slice (rest-gap weights, see
    :func:`pipeline.model.wireframe.placement_coefficients`)."""
    n = len(rest)
    total = rest[-1]
    pos = [0.0] * n
    pos[-1] = length
    s = 1
    while s < n - 1 and tendon[s] > TENDON_TOL and tendon[s] <= tendon[s - 1]:
        w = (rest[s] - rest[s - 1]) / (rest[n - 1] - rest[s - 1])
        pos[s] = tendon[s] * rest[s] + (1 - tendon[s]) * (pos[s - 1] + (pos[n - 1] - pos[s - 1]) * w)
        s += 1
    a = s - 1
    back = [0.0] * n
    back_rest = [total - r for r in rest]
    back[a] = length - pos[a]
    s = n - 2
    while s > a and tendon[s] > TENDON_TOL and tendon[s] <= tendon[s + 1]:
        w = (back_rest[s] - back_rest[s + 1]) / (back_rest[a] - back_rest[s + 1])
        back[s] = tendon[s] * back_rest[s] + (1 - tendon[s]) * (back[s + 1] + (back[a] - back[s + 1]) * w)
        pos[s] = length - back[s]
        s -= 1
    b = s + 1
    for k in range(a + 1, b):
        pos[k] = pos[a] + (rest[k] - rest[a]) / (rest[b] - rest[a]) * (pos[b] - pos[a])
    if any(pos[k + 1] <= pos[k] for k in range(n - 1)):
        pos = [r * length / total for r in rest]
    return pos


def _reference_pose(wf, origin, insertion, mode: str = "default") -> list:
    """Pose one muscle vertex by vertex in plain Python (no patch rotations;
    the straight line of action of thesis mode)."""
    o, i = [float(v) for v in origin], [float(v) for v in insertion]
    line = [i[c] - o[c] for c in range(3)]
    length = math.sqrt(sum(v * v for v in line))
    d1 = [v / length for v in line]
    d0 = [float(v) for v in wf.rest_direction]
    axis = [d0[1] * d1[2] - d0[2] * d1[1], d0[2] * d1[0] - d0[0] * d1[2], d0[0] * d1[1] - d0[1] * d1[0]]
    s_ = math.sqrt(sum(v * v for v in axis))
    c_ = sum(d0[k] * d1[k] for k in range(3))
    if s_ < 1e-12:
        rot = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    else:
        k = [v / s_ for v in axis]
        kx = [[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]]
        kx2 = [[sum(kx[r][m] * kx[m][q] for m in range(3)) for q in range(3)] for r in range(3)]
        rot = [[(1.0 if r == q else 0.0) + s_ * kx[r][q] + (1 - c_) * kx2[r][q] for q in range(3)] for r in range(3)]
    rest = [float(v) for v in wf.rest_positions]
    tendon = [float(v) for v in wf.tendon]
    pos = _reference_positions(rest, tendon, length)
    n = len(pos)
    depth = [0.0] * n
    for s in range(n):
        lo = pos[s] if s == 0 else 0.5 * (pos[s] + pos[s - 1])
        hi = pos[s] if s == n - 1 else 0.5 * (pos[s] + pos[s + 1])
        depth[s] = hi - lo
    rest_depth = [float(v) for v in wf.rest_depths]
    in_plane, off_plane, offsets = wf.in_plane.tolist(), wf.off_plane.tolist(), wf.offsets.tolist()
    out = []
    for s in range(n):
        ratio = rest_depth[s] / depth[s]
        scale = math.sqrt(ratio) if mode == "thesis" else math.sqrt(tendon[s] + (1 - tendon[s]) * ratio)
        centre = [o[c] + pos[s] * d1[c] + sum(rot[c][m] * offsets[s][m] for m in range(3)) for c in range(3)]
        ring = []
        for j in range(len(in_plane[s])):
            local = [scale * in_plane[s][j][m] + off_plane[s][j][m] for m in range(3)]
            ring.append([centre[c] + sum(rot[c][m] * local[m] for m in range(3)) for c in range(3)])
        out.append(ring)
    return out


def _frame_states(wireframes, frames: int):
    trajectories = [stretch_trajectory(0.7, 1.3, rest_origin=w.origin, rest_insertion=w.insertion) for w in wireframes]
    per_muscle = [tr.frames(frames) for tr in trajectories]
    return [
        (np.array([f[k][1][0] for f in per_muscle]), np.array([f[k][1][1] for f in per_muscle])) for k in range(frames)
    ]


def _time_fast(stack, states, repeats: int, mode: str = "default") -> float:
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        poses = None
        for origins, insertions in states:
            # a frame loop reuses the last frame's grids
            poses = pose_stack(stack, origins, insertions, mode=mode, out=poses)
            measure_stack(poses)
        best = min(best, (time.perf_counter() - start) / len(states))
    return 1e3 * best


def run(quick: bool = False) -> dict:
    """Time posing + measuring all 31 synthetic muscles per frame, and the
    model's fidelity on real and oblique muscles.

    Returns
    -------
    dict
        ``ms_per_frame`` per resolution (default mode, over a stretch),
        ``thesis_ms_per_frame`` per resolution and ``thesis_ms_per_frame_40``
        (a straight line and no volume solve: the baseline of the same run), the per-vertex reference's time at 40x40
        in thesis mode and the speed-up, the largest difference between the
        thesis pose and that reference (mm), the posed library's memory at
        100x100, ``fidelity`` (:func:`app.bench.fidelity.fidelity`), and ``skeleton``: library
        muscles riding an OpenSim model's paths (:mod:`app.bench.skeleton`).

    Raises
    ------
    RuntimeError
        When the fast and reference poses differ by more than 1e-9 mm.
    """
    library = make_synthetic_library(31, seed=0)
    frames = 8 if quick else 30
    repeats = 2 if quick else 5
    result: dict = {"muscles": len(library), "frames": frames, "ms_per_frame": {}, "thesis_ms_per_frame": {}}
    stacks = {}
    for res in RESOLUTIONS:
        wireframes = [build_wireframe(m, lat=res, long=res) for m in library]
        stacks[res] = stack_wireframes(wireframes)
        states = _frame_states(wireframes, frames)
        result["ms_per_frame"][str(res)] = _time_fast(stacks[res], states, repeats)
        result["thesis_ms_per_frame"][str(res)] = _time_fast(stacks[res], states, repeats, mode="thesis")
    stack40 = stacks[40]
    result["thesis_ms_per_frame_40"] = result["thesis_ms_per_frame"]["40"]
    result["default_over_thesis_40"] = result["ms_per_frame"]["40"] / result["thesis_ms_per_frame_40"]

    ref_states = _frame_states(stack40.wireframes, 3 if quick else 5)
    start = time.perf_counter()
    reference = [
        [_reference_pose(w, o, i, mode="thesis") for w, o, i in zip(stack40.wireframes, origins, insertions)]
        for origins, insertions in ref_states
    ]
    reference_ms = 1e3 * (time.perf_counter() - start) / len(ref_states)
    diff = 0.0
    for (origins, insertions), ref in zip(ref_states, reference):
        fast = pose_stack(stack40, origins, insertions, mode="thesis").vertices
        diff = max(diff, float(np.abs(fast - np.array(ref)).max()))
    if diff > 1e-9:
        raise RuntimeError(f"model benchmark: fast and reference poses differ by {diff:.3g} mm (> 1e-9 mm)")
    result["reference_ms_per_frame_40"] = reference_ms
    result["speedup_vs_reference_40"] = reference_ms / result["thesis_ms_per_frame_40"]
    result["max_abs_diff_mm"] = diff

    stack100 = stacks[100]
    held = sum(a.nbytes for a in vars(stack100).values() if isinstance(a, np.ndarray))
    origins, insertions = _frame_states(stack100.wireframes, 1)[0]
    tracemalloc.start()
    poses = pose_stack(stack100, origins, insertions)
    measures = measure_stack(poses)
    current, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    del poses, measures
    result["memory_mb_100"] = (held + peak) / 2**20
    result["memory_note"] = (
        "stacked wireframe arrays + peak traced allocation of one pose+measure frame, 31 muscles at 100x100"
    )
    result["fidelity"] = fidelity(quick)
    from app.bench import skeleton

    result["skeleton"] = skeleton.run(quick=quick)
    return result
