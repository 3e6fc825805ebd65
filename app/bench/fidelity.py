"""Fidelity of the muscle model: the solid's volume, its folds and the rest
pose, measured on the written surface as a user would.

Every muscle is played through :class:`pipeline.playback.scene.Scene`, the
timeline's frame loop, in both modes at 40 x 40, over the trajectories of
:func:`fidelity_trajectories`: a stretch 0.6..1.4, flexes of 0..120 degrees
about joints near either end, the insertion or the origin patch turned
0..60 degrees about an axis across the line with both ends fixed, both
patches twisted about the line in opposite senses up to 60 degrees each, and
a keyframe path mixing all of these. The muscles are the real meshes beside
the checkout (sliced with 20 planes along z, as ``musclebench slice MESH
OUT --planes 20 --axis z`` does), a synthetic muscle with oblique planes and
three synthetic library muscles with tendons (origin, insertion, both).

Each frame's surface (:func:`pipeline.model.measures.pose_mesh`, what the
exports write) is measured with pyvista (closed-surface volume) and
pymeshlab (self-intersecting faces). The rest surface is measured against
its input: the source mesh's volume and the input loops' points' distance
to it (``compute_implicit_distance``), also on a rest surface with
as many points around as the densest input loop (at least
:data:`FINE_LAT`), which tells a miss of the sampling around a loop from one
of the model.

Muscle-only volume. A slice's tendon value is the part of its area that is
tendon. With the tendon rigid, the tendon's volume is its rest volume
``T = sum(t_k V_k)`` over the slabs of the rest surface as written (``V_k``
each slab closed by fans at its two slices and measured with pyvista,
``t_k`` the mean of its slices' tendon values, read from the surface's
``tendon`` point data), and a frame's muscle-only volume is ``V - T``, ``V``
the frame's closed-surface volume. That the tendon stays rigid is measured,
not assumed, where the surface shows it: the vertices of the pure tendon
(tendon value 1) at each end, with that end's cap apex, against their rest
shape after the best rigid fit (``tendon_rigid_mm``). Slices that are partly
tendon share one loop between tendon and muscle, so no geometry separates
their parts. With the tendon rigid, the muscle-only change is the total's
change over the smaller muscle-only volume: the figure is independent of the
model's slab bookkeeping, not of the total. The model's own figure
(``measure_stack(...).muscle_volume_mm3``) is reported beside it.

:func:`fidelity_targets` sums up the worst figure over all muscles against
the issue's targets, and lists every (muscle, trajectory) that misses one.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

import numpy as np
from scipy.spatial.transform import Rotation

from pipeline.model.measures import measure_stack, pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose, pose_stack, stack_wireframes
from pipeline.model.slabs import slab_volumes
from pipeline.model.synthetic_library import make_oblique_muscle, make_synthetic_library
from pipeline.model.trajectory import Keyframe, Trajectory, flex_trajectory, keyframe_trajectory, stretch_trajectory
from pipeline.model.wireframe import build_wireframe

#: Where the real meshes are looked for, under the checkout's parent folders.
REAL_MESHES = Path("shared") / "data" / "real-meshes"
#: Flex trajectories: the joint's distance from the end, as a fraction of the
#: line, and the largest angle (degrees).
FLEX_PIVOT = 0.1
FLEX_DEGREES = 120.0
#: Largest patch rotation of the patch trajectories (degrees).
PATCH_DEGREES = 60.0
#: Resolution of the fidelity runs (the timeline's 40 x 40).
FIDELITY_RES = 40
#: Fewest points around each loop of the finer rest surface the loops are
#: also measured against (it has as many as the densest input loop): whether
#: a miss at 40 x 40 is the sampling around.
FINE_LAT = 200
#: Synthetic library muscles with tendons (indices in
#: ``make_synthetic_library(31, seed=0)``): at the origin, the insertion, both.
TENDON_MUSCLES = (1, 2, 3)
#: Tendon values at or above this count as pure tendon.
PURE_TENDON = 1.0 - 1e-9

#: What each trajectory does, by its key in the results.
TRAJECTORIES = {
    "stretch": "the insertion along the rest line from 0.6 to 1.4 times the rest length",
    "flex_near_origin": f"the insertion turned 0..{FLEX_DEGREES:g} deg about an axis across the line "
    f"{FLEX_PIVOT:g} of its length from the origin",
    "flex_near_insertion": f"the insertion turned 0..{FLEX_DEGREES:g} deg about an axis across the line "
    f"{FLEX_PIVOT:g} of its length from the insertion",
    "insertion_patch": f"ends fixed, the insertion patch turned 0..{PATCH_DEGREES:g} deg about an axis across the line",
    "origin_patch": f"ends fixed, the origin patch turned 0..{PATCH_DEGREES:g} deg about an axis across the line",
    "twist": f"ends fixed, the patches twisted about the line by 0..{PATCH_DEGREES:g} deg each, in opposite senses",
    "keyframes": "five keyframes: rest; 0.8 x with the insertion patch at 30 deg; a 60 deg flex near the insertion "
    "with the origin patch at 20 deg; 1.25 x with the patches twisted -30 / +30 deg; rest",
}

#: The issue's targets.
VOLUME_TARGET_PCT = 0.1
REST_TARGET_PCT = 0.5
LOOPS_MEAN_TARGET_MM = 0.05
LOOPS_MAX_TARGET_MM = 0.3
#: A tendon further than this (mm) from its rest shape after the best rigid
#: fit is not rigid (far above rounding, far below the grid's spacing).
TENDON_RIGID_TARGET_MM = 1e-3


def find_real_meshes() -> Path | None:
    """``shared/data/real-meshes`` beside the checkout or above it, if there."""
    root = Path(__file__).resolve().parents[2]
    for folder in (root, *root.parents):
        candidate = folder / REAL_MESHES
        if candidate.is_dir() and any(candidate.glob("*.stl")):
            return candidate
    return None


# ---------------------------------------------------------------------------
# Trajectories


def _across(line: np.ndarray) -> np.ndarray:
    """A unit axis perpendicular to ``line``."""
    axis = np.cross(line, np.eye(3)[int(np.argmin(np.abs(line)))])
    return axis / np.linalg.norm(axis)


def _euler(rotvec) -> tuple[float, float, float]:
    """A rotation vector (rad) as the keyframes' x-y-z Euler angles (deg)."""
    x, y, z = Rotation.from_rotvec(np.asarray(rotvec, float)).as_euler("xyz", degrees=True)
    return float(x), float(y), float(z)


def _keys(rows) -> Trajectory:
    """A keyframe trajectory, as the timeline's keyframe editor makes it,
    from ``(origin, insertion, origin rotvec, insertion rotvec)`` rows."""
    return keyframe_trajectory(
        [
            Keyframe(float(k), tuple(map(float, o)), tuple(map(float, i)), _euler(ro), _euler(ri))
            for k, (o, i, ro, ri) in enumerate(rows)
        ],
        spec="keyframes",
    )


def fidelity_trajectories(origin, insertion) -> dict[str, Trajectory]:
    """The trajectories of :data:`TRAJECTORIES` about a muscle's rest ends.

    The patch trajectories and the path are keyframe trajectories with
    rotations (:func:`pipeline.model.trajectory.keyframe_trajectory`, what the
    timeline's keyframe editor plays); stretch and flex are the timeline's own.
    """
    o, i = np.asarray(origin, float), np.asarray(insertion, float)
    line = i - o
    unit = line / np.linalg.norm(line)
    across = _across(line)
    zero = np.zeros(3)
    patch = np.radians(PATCH_DEGREES)
    pivot_i = i - FLEX_PIVOT * line
    flex60 = Rotation.from_rotvec(np.radians(60.0) * across)
    return {
        "stretch": stretch_trajectory(0.6, 1.4, rest_origin=o, rest_insertion=i),
        "flex_near_origin": flex_trajectory(
            o + FLEX_PIVOT * line, across, FLEX_DEGREES, rest_origin=o, rest_insertion=i
        ),
        "flex_near_insertion": flex_trajectory(pivot_i, across, FLEX_DEGREES, rest_origin=o, rest_insertion=i),
        "insertion_patch": _keys([(o, i, zero, zero), (o, i, zero, patch * across)]),
        "origin_patch": _keys([(o, i, zero, zero), (o, i, patch * across, zero)]),
        "twist": _keys([(o, i, zero, zero), (o, i, -patch * unit, patch * unit)]),
        "keyframes": _keys(
            [
                (o, i, zero, zero),
                (o, o + 0.8 * line, zero, np.radians(30.0) * across),
                (o, pivot_i + flex60.apply(i - pivot_i), np.radians(20.0) * across, flex60.as_rotvec()),
                (o, o + 1.25 * line, np.radians(-30.0) * unit, np.radians(30.0) * unit),
                (o, i, zero, zero),
            ]
        ),
    }


# ---------------------------------------------------------------------------
# Measures of a written surface


def loop_distances(muscle, mesh) -> tuple[float, float]:
    """Mean and largest distance (mm) of the muscle's input loop points to
    a surface (pyvista's implicit distance)."""
    import pyvista as pv

    points = pv.PolyData(np.vstack([p.points for p in muscle.planes]))
    distance = np.abs(points.compute_implicit_distance(mesh)["implicit_distance"])
    return float(distance.mean()), float(distance.max())


def mesh_slab_volumes(mesh, lat: int, long: int) -> np.ndarray:
    """(long - 1,) volumes of the slabs of a written muscle surface
    (:func:`pipeline.model.measures.pose_mesh`: ``long`` rings of ``lat``
    points, then the two cap apexes), each closed by fans from its rings'
    centroids and measured with pyvista; the end slabs hold the caps."""
    import pyvista as pv

    points = np.asarray(mesh.points, float)
    faces = np.asarray(mesh.faces).reshape(-1, 4)[:, 1:]
    grid = long * lat
    rows = np.where(faces < grid, faces // lat, np.where(faces == grid, 0, long - 1))
    slab = np.clip(rows.min(axis=1), 0, long - 2)
    volumes = np.empty(long - 1)
    for k in range(long - 1):
        tri = faces[slab == k]
        edges = np.concatenate([tri[:, [0, 1]], tri[:, [1, 2]], tri[:, [2, 0]]])
        known = {(int(a), int(b)) for a, b in edges}
        boundary = np.array([(a, b) for a, b in known if (b, a) not in known], int).reshape(-1, 2)
        extra, fans = [], []
        for row in np.unique(boundary[:, 0] // lat):
            ring = boundary[boundary[:, 0] // lat == row]
            extra.append(points[np.unique(ring)].mean(axis=0))
            apex = len(points) + len(extra) - 1
            fans.append(np.column_stack([np.full(len(ring), apex), ring[:, 1], ring[:, 0]]))
        closed = np.concatenate([tri, *fans]) if fans else tri
        poly = pv.PolyData(
            np.vstack([points, *extra]) if extra else points,
            np.hstack([np.full((len(closed), 1), 3), closed]).ravel(),
        )
        volumes[k] = abs(float(poly.volume))
    return volumes


def _tendon_ends(mesh, lat: int, long: int) -> list[np.ndarray]:
    """Point indices of the pure tendon at each end that has one: its rings
    (tendon value 1, from the end inwards) and that end's cap apex."""
    tendon = np.asarray(mesh.point_data["tendon"])[: long * lat : lat]
    ends = []
    for rows, apex in ((range(long), long * lat), (range(long - 1, -1, -1), long * lat + 1)):
        pure = []
        for r in rows:
            if tendon[r] < PURE_TENDON:
                break
            pure.append(r)
        if pure:
            ends.append(np.concatenate([np.arange(r * lat, (r + 1) * lat) for r in pure] + [[apex]]))
    return ends


def tendon_rigid_mm(rest_points: np.ndarray, points: np.ndarray, ends: list[np.ndarray]) -> float:
    """Largest distance (mm) of the pure tendon's ``points`` (a written
    surface's) from their ``rest_points`` after the best rigid fit, end by end."""
    worst = 0.0
    for index in ends:
        a, b = points[index], rest_points[index]
        a0, b0 = a - a.mean(axis=0), b - b.mean(axis=0)
        rotation, _ = Rotation.align_vectors(a0, b0)
        worst = max(worst, float(np.linalg.norm(a0 - rotation.apply(b0), axis=1).max()))
    return worst


# ---------------------------------------------------------------------------
# One muscle


def _frames_over(values: list[float], limit: float) -> list[int]:
    """1-based frames (as the timeline counts them) whose value is over ``limit``."""
    return [k + 1 for k, v in enumerate(values) if v > limit]


def muscle_fidelity(
    muscle,
    *,
    source: str,
    frames: int,
    source_volume_mm3: float | None = None,
    rest_figures: dict | None = None,
    trajectories: tuple[str, ...] | None = None,
    modes: tuple[str, ...] = ("default", "thesis"),
    resolution: int = FIDELITY_RES,
) -> dict:
    """Play one muscle over the trajectories in each mode through
    :class:`pipeline.playback.scene.Scene` and measure every frame's
    written surface (see the module docstring).

    Parameters
    ----------
    muscle : PointsMuscle
    source : str
        What the muscle is (a report's label).
    frames : int
        Frames per trajectory.
    source_volume_mm3 : float, optional
        The volume of the mesh it was sliced from.
    rest_figures : dict, optional
        Figures of the rest solid the caller measured, reported after the
        source volume.
    trajectories : tuple of str, optional
        Keys of :data:`TRAJECTORIES` played; default all.
    modes : tuple of str
    resolution : int
        LATITUDINAL = LONGITUDINAL resolution.

    Returns
    -------
    dict
        ``muscle``: one flat row of its rest figures and worst figure per
        mode; ``poses``: ``{mode: [row per trajectory]}``, each row the
        largest volume change (%) and self-intersecting face count over the
        frames, the frames of each, the muscle-only figures when it has
        tendon, warnings and ms per frame; ``warnings``: the default mode's
        warnings, each naming the trajectory.
    """
    from pipeline.playback.scene import PlaybackParams, Scene

    keys = tuple(TRAJECTORIES) if trajectories is None else trajectories
    row: dict = {"name": muscle.name, "source": source, "planes": len(muscle.planes)}
    poses: dict[str, list[dict]] = {}
    warnings: list[str] = []
    for mode in modes:
        params = PlaybackParams(lat=resolution, long=resolution, mode=mode, frames=frames)
        scene = Scene([muscle], params=params, trajectory="stretch:1:1")
        wf = scene.wireframe(muscle.name)
        rest_frame = scene.frame(0)
        rest = pose_mesh(rest_frame.poses.poses[0])
        v0 = abs(float(rest.volume))
        model0 = measure_stack(rest_frame.poses)[0].muscle_volume_mm3
        ends = _tendon_ends(rest, resolution, resolution)
        rest_points = np.asarray(rest.points, float)
        tendon = np.asarray(rest.point_data["tendon"])[: resolution * resolution : resolution]
        has_tendon = bool(np.any(tendon > 0.0))
        if has_tendon:
            slab_tendon = 0.5 * (tendon[1:] + tendon[:-1])
            tendon_mm3 = float(slab_tendon @ mesh_slab_volumes(rest, resolution, resolution))
        if mode == modes[0]:
            row["rest_volume_mm3"] = v0
            if source_volume_mm3 is not None:
                row["source_volume_mm3"] = source_volume_mm3
                row["rest_vs_source_pct"] = 100.0 * (v0 / source_volume_mm3 - 1.0)
            row.update(rest_figures or {})
            row["loops_mean_mm"], row["loops_max_mm"] = loop_distances(muscle, rest)
            row["fine_lat"] = max(FINE_LAT, max(len(p.points) for p in muscle.planes))
            fine = build_wireframe(muscle, lat=row["fine_lat"], long=resolution)
            row["loops_max_mm_fine"] = loop_distances(muscle, pose_mesh(pose(fine, fine.origin, fine.insertion)))[1]
            row["rest_self_intersecting_faces"] = self_intersecting_faces(rest)
            if has_tendon:
                row["tendon_volume_mm3"] = tendon_mm3
        rows = []
        for key, trajectory in fidelity_trajectories(wf.origin, wf.insertion).items():
            if key not in keys:
                continue
            scene.set_trajectory(trajectory)
            change, faces, muscle_only, model_only, rigid, warned = [], [], [], [], 0.0, 0
            elapsed = 0.0
            for i in range(frames):
                start = time.perf_counter()
                frame = scene.frame(i)
                measures = measure_stack(frame.poses)[0]
                elapsed += time.perf_counter() - start
                mesh = pose_mesh(frame.poses.poses[0])
                volume = abs(float(mesh.volume))
                change.append(100.0 * abs(volume / v0 - 1.0))
                faces.append(self_intersecting_faces(mesh))
                if has_tendon:
                    muscle_only.append(100.0 * abs((volume - tendon_mm3) / (v0 - tendon_mm3) - 1.0))
                    model_only.append(100.0 * abs(measures.muscle_volume_mm3 / model0 - 1.0))
                    rigid = max(rigid, tendon_rigid_mm(rest_points, np.asarray(mesh.points, float), ends))
                warned += len(frame.warnings)
                if mode == "default":
                    warnings.extend(f"{key}: {w}" for w in frame.warnings)
            entry: dict = {
                "muscle": muscle.name,
                "trajectory": key,
                "volume_change_pct": max(change),
                "at_frame": int(np.argmax(change)) + 1,
                "frames_over_0.1pct": _frames_over(change, VOLUME_TARGET_PCT),
                "self_intersecting_faces": max(faces),
                "faces_at_frame": int(np.argmax(faces)) + 1 if max(faces) else None,
                "frames_with_faces": _frames_over(faces, 0),
            }
            if has_tendon:
                entry["muscle_only_change_pct"] = max(muscle_only)
                entry["model_muscle_only_change_pct"] = max(model_only)
                entry["tendon_rigid_mm"] = rigid if ends else None
            entry["warnings"] = warned
            entry["ms_per_frame"] = 1e3 * elapsed / frames
            rows.append(entry)
        poses[mode] = rows
        row[f"{mode}_max_volume_change_pct"] = max(r["volume_change_pct"] for r in rows)
        row[f"{mode}_max_self_intersecting_faces"] = max(r["self_intersecting_faces"] for r in rows)
        row[f"{mode}_ms_per_frame"] = float(np.mean([r["ms_per_frame"] for r in rows]))
    return {"muscle": row, "poses": poses, "warnings": warnings}


# ---------------------------------------------------------------------------
# The summary


_VOLUME = f"<= {VOLUME_TARGET_PCT:g} % of rest, default mode"

#: The targets: figure -> (rows it is read from: ``poses``, ``muscles`` or
#: ``synthetic muscles``; whether a value meets it; the target as text).
TARGETS: dict[str, tuple[str, Callable[[float], bool], str]] = {
    "volume_change_pct": ("poses", lambda v: abs(v) <= VOLUME_TARGET_PCT, _VOLUME),
    "muscle_only_change_pct": ("poses", lambda v: abs(v) <= VOLUME_TARGET_PCT, _VOLUME),
    "model_muscle_only_change_pct": ("poses", lambda v: abs(v) <= VOLUME_TARGET_PCT, _VOLUME),
    "tendon_rigid_mm": (
        "poses",
        lambda v: v <= TENDON_RIGID_TARGET_MM,
        f"<= {TENDON_RIGID_TARGET_MM:g} mm, default mode",
    ),
    "self_intersecting_faces": ("poses", lambda v: v == 0, "0, default mode"),
    "rest_vs_source_pct": (
        "muscles",
        lambda v: abs(v) <= REST_TARGET_PCT,
        f"within {REST_TARGET_PCT:g} % of the source",
    ),
    # the issue sets the loops' bar on the thesis' oblique muscle at 40 x 40; real loops
    # of hundreds of points are held to it with as many points around
    "loops_mean_mm": (
        "synthetic muscles",
        lambda v: v < LOOPS_MEAN_TARGET_MM,
        f"< {LOOPS_MEAN_TARGET_MM:g} mm, synthetic muscles",
    ),
    "loops_max_mm": (
        "synthetic muscles",
        lambda v: v < LOOPS_MAX_TARGET_MM,
        f"< {LOOPS_MAX_TARGET_MM:g} mm, synthetic muscles",
    ),
    "loops_max_mm_fine": (
        "muscles",
        lambda v: v < LOOPS_MAX_TARGET_MM,
        f"< {LOOPS_MAX_TARGET_MM:g} mm with as many points around as the densest loop",
    ),
    "rest_self_intersecting_faces": ("muscles", lambda v: v == 0, "0"),
}

#: The figures whose worst frame and frames over the target a pose row holds.
_FRAMES_OF = {
    "volume_change_pct": ("at_frame", "frames_over_0.1pct"),
    "self_intersecting_faces": ("faces_at_frame", "frames_with_faces"),
}


def fidelity_targets(muscles: list[dict], poses: list[dict]) -> tuple[dict, list[dict]]:
    """The worst of each figure over all muscles against the issue's targets
    (:data:`TARGETS`), and every figure that misses one.

    Parameters
    ----------
    muscles : list of dict
        The muscles' rows (``muscle`` of :func:`muscle_fidelity`).
    poses : list of dict
        The default mode's pose rows.

    Returns
    -------
    targets : dict
        Figure -> ``worst``, where (``muscle``, ``trajectory``, ``frame``),
        ``target`` and ``met``; figures no muscle has are left out.
    misses : list of dict
        One row per (figure, muscle, trajectory) over its target: the worst
        value, its frame and every frame over the target (1-based).
    """
    targets: dict = {}
    misses: list[dict] = []
    for figure, (where, meets, text) in TARGETS.items():
        rows = [r for r in (poses if where == "poses" else muscles) if r.get(figure) is not None]
        if where == "synthetic muscles":
            rows = [r for r in rows if str(r.get("source", "")).startswith("synthetic")]
        if not rows:
            continue
        worst = max(rows, key=lambda r: abs(r[figure]))
        at, over = _FRAMES_OF.get(figure, (None, None))
        targets[figure] = {
            "worst": worst[figure],
            "muscle": worst.get("muscle", worst.get("name")),
            "trajectory": worst.get("trajectory", "rest"),
            "frame": worst.get(at) if at else None,
            "target": text,
            "met": all(meets(r[figure]) for r in rows),
        }
        for r in rows:
            if not meets(r[figure]):
                misses.append(
                    {
                        "figure": figure,
                        "muscle": r.get("muscle", r.get("name")),
                        "trajectory": r.get("trajectory", "rest"),
                        "value": r[figure],
                        "worst_frame": r.get(at) if at else None,
                        "frames": r.get(over) if over else None,
                    }
                )
    return targets, misses


# ---------------------------------------------------------------------------
# The benchmark part


def _oblique_source_volume(muscle, *, step: float = 0.25) -> float:
    """Volume of the spindle of :func:`make_oblique_muscle` between its end
    planes, by a grid of ``step`` mm (the solid the model's rest surface
    should hold, without its end caps)."""
    first, last = muscle.planes[0], muscle.planes[-1]
    points = np.vstack([p.points for p in muscle.planes])
    low, high = points.min(axis=0) - 1.0, points.max(axis=0) + 1.0
    axes = [np.arange(a + step / 2, b, step) for a, b in zip(low, high)]
    x, y, z = np.meshgrid(*axes, indexing="ij")
    grid = np.stack([x.ravel(), y.ravel(), z.ravel()], axis=1)
    length = 70.0
    u = np.clip(-grid[:, 2] / length, 0.0, 1.0)
    scale = 0.35 + 0.65 * np.sin(np.pi * u) ** 0.8
    inside = np.hypot(grid[:, 0] / (9.0 * scale), grid[:, 1] / (6.0 * scale)) <= 1.0
    direction = last.centroid - first.centroid
    n0 = first.normal * np.sign(first.normal @ direction)
    n1 = last.normal * np.sign(last.normal @ direction)
    between = ((grid - first.centroid) @ n0 >= 0) & ((grid - last.centroid) @ n1 <= 0)
    return float(np.count_nonzero(inside & between)) * step**3


def _oblique_between_end_planes(muscle) -> dict:
    """The oblique muscle's rest solid between its end planes (no caps)
    against the spindle's volume there."""
    wf = build_wireframe(muscle, lat=FIDELITY_RES, long=FIDELITY_RES)
    rest = pose_stack(stack_wireframes([wf]), wf.origin[None], wf.insertion[None])
    flat = slab_volumes(
        rest.relative[:, :, 1:-1, 1:-1], rest.centres - rest.origins[:, None, :], rest.slice_normals, np.zeros((1, 2))
    )
    source = _oblique_source_volume(muscle)
    return {
        "source_between_end_planes_mm3": source,
        "rest_between_end_planes_vs_source_pct": 100.0 * (float(flat.sum()) / source - 1.0),
    }


def fidelity(quick: bool = False) -> dict:
    """The ``fidelity`` part of the model benchmark (see the module docstring).

    Returns
    -------
    dict
        ``trajectories`` (what each does), ``targets`` and ``misses``
        (:func:`fidelity_targets`), ``muscles`` (one flat row per muscle),
        ``poses`` (per mode, one row per muscle and trajectory) and the
        default mode's ``warnings``. ``quick``: 5 frames per trajectory, the
        muscle with tendon at both ends and one real mesh; else 13 frames
        and all.
    """
    import pyvista as pv

    from pipeline.slicing.auto import auto_slice

    frames = 5 if quick else 13
    played = []
    oblique = make_oblique_muscle()
    played.append(
        muscle_fidelity(
            oblique,
            source="synthetic, planes 5-60 deg off the line",
            frames=frames,
            rest_figures=_oblique_between_end_planes(oblique),
        )
    )
    library = make_synthetic_library(31, seed=0)
    patterns = ("none", "origin", "insertion", "both")
    for k in TENDON_MUSCLES[-1:] if quick else TENDON_MUSCLES:
        played.append(
            muscle_fidelity(library[k], source=f"synthetic library, tendon at {patterns[k % 4]}", frames=frames)
        )
    folder = find_real_meshes()
    if folder is None:
        real = f"skipped: no {REAL_MESHES} beside or above the checkout"
    else:
        real = str(folder)
        for path in sorted(folder.glob("*.stl"))[: 1 if quick else None]:
            mesh = pv.read(path).triangulate().clean()
            muscle = auto_slice(mesh, 20, axis=(0.0, 0.0, 1.0)).to_muscle(path.stem)
            played.append(
                muscle_fidelity(
                    muscle,
                    source="real mesh, 20 planes along z",
                    frames=frames,
                    source_volume_mm3=abs(float(mesh.volume)),
                )
            )
    muscles = [e["muscle"] for e in played]
    poses = {mode: [r for e in played for r in e["poses"][mode]] for mode in ("default", "thesis")}
    targets, misses = fidelity_targets(muscles, poses["default"])
    return {
        "resolution": f"{FIDELITY_RES}x{FIDELITY_RES}",
        "frames_per_trajectory": frames,
        "real_meshes": real,
        "trajectories": dict(TRAJECTORIES),
        "targets": targets,
        "misses": misses,
        "muscles": muscles,
        "poses": poses,
        "warnings": [w for e in played for w in e["warnings"]],
    }
