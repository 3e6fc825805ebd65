"""Benchmark of skeleton-driven poses: OpenSim's arm26 across 0 to 130
degrees of elbow flexion, with six synthetic library muscles attached to
its six muscles.

Per angle: the line of action's length against OpenSim's path length, the
true volume (pyvista's volume of each posed closed mesh) against the
muscle's rest volume (the same measure of the straight muscle at rest
length), the depth the surface cuts into the wrap objects of its path and
(every 10 degrees) the triangles of each posed mesh that cross another.
The baselines, measured in the same run: the chord between the ends (what a
straight line of action would be) for the length, and the model's pose
along the path without the fit (no push out of the wrap objects, no volume
restore after it) for volume, depth and time per frame. Without
``--quick``, the same measures every 10 degrees with the six real muscle
meshes of the shared data (sliced into ``.points``) as the library. Then
the playback of the posed frames with the bones, fitted and not: frames
drawn per second offscreen (needs a display: run under xvfb-run).
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from pipeline.model.measures import pose_mesh, self_intersecting_faces
from pipeline.model.pose import pose_stack
from pipeline.model.synthetic_library import make_synthetic_library
from pipeline.skeleton.model import load_model
from pipeline.skeleton.posing import build_rig

#: Where the shared real data is looked for: ``shared/data`` beside or above the checkout.
MODEL = Path("opensim") / "arm26" / "arm26.osim"


def find_arm26() -> Path | None:
    for parent in Path(__file__).resolve().parents:
        candidate = parent / "shared" / "data" / MODEL
        if candidate.is_file():
            return candidate
    return None


def arm26_rig(path: Path, *, lat: int = 20, long: int = 20, fit: bool = True, library=None):
    """arm26 with library muscles 1 to 6 (default: synthetic) on TRIlong,
    TRIlat, TRImed, BIClong, BICshort and BRA."""
    model = load_model(path)
    library = make_synthetic_library(len(model.muscles)) if library is None else library
    return build_rig(library, model, {m.name: o for m, o in zip(library, model.muscles)}, lat=lat, long=long, fit=fit)


def real_library(shared: Path) -> list:
    """The six real muscle meshes of the shared data sliced into ``.points``
    muscles (20 planes along z), as ``musclebench slice`` makes them."""
    import pyvista as pv

    from pipeline.slicing.auto import auto_slice

    meshes = sorted((shared / "real-meshes").glob("*.stl"))
    return [auto_slice(pv.read(m), 20, axis=(0, 0, 1)).to_muscle(m.stem.split("_")[3]) for m in meshes]


def _real_part(path: Path, angles: np.ndarray) -> dict:
    """The same measures with the real meshes' muscles riding arm26 (leg muscles on an arm: the scale says how far)."""
    library = real_library(path.parents[2])
    rig = arm26_rig(path, library=library)
    rest = rest_volumes(rig)
    length, volume, depth, folds = [], [], [], []
    for angle in angles:
        frame = rig.frame({"r_elbow_flex": float(angle)})
        meshes = [pose_mesh(p) for p in frame.poses.poses]
        length.append(100 * np.abs(frame.length_mm / frame.opensim_length_mm - 1))
        volume.append(100 * np.abs(np.array([m.volume for m in meshes]) / rest - 1))
        depth.append(frame.wrap_depth_mm)
        folds.append([self_intersecting_faces(m) for m in meshes])
    names = [f"{a.library} on {a.muscle}" for a in rig.attachments]
    return {
        "scales": {n: a.scale for n, a in zip(names, rig.attachments)},
        "max_length_error_pct": dict(zip(names, np.max(length, axis=0).tolist())),
        "max_volume_error_pct": dict(zip(names, np.max(volume, axis=0).tolist())),
        "max_wrap_depth_mm": dict(zip(names, np.max(depth, axis=0).tolist())),
        "max_self_intersecting_faces": dict(zip(names, np.max(folds, axis=0).tolist())),
    }


def rest_volumes(rig) -> np.ndarray:
    """pyvista's volume of each muscle straight at its rest length."""
    n = len(rig.wireframes)
    rest = pose_stack(rig.stack, np.zeros((n, 3)), rig.stack.rest_length[:, None] * rig.stack.direction, mode=rig.mode)
    return np.array([pose_mesh(p).volume for p in rest.poses])


def _playback_fps(played, bones, seconds: float) -> dict:
    """Frames drawn per second, bones and muscles updated in place each frame."""
    from app.skeleton_render import frame_view, skeleton_plotter

    plotter, mesh = skeleton_plotter(played[0], bones, size=(800, 600))
    try:
        frame_view(plotter, played)
        plotter.render()
        count, start = 0, time.perf_counter()
        while time.perf_counter() - start < seconds:
            frame = played[count % len(played)]
            mesh.update(frame.poses)
            bones.update(frame.skeleton)
            plotter.ren_win.Render()
            count += 1
        elapsed = time.perf_counter() - start
        muscles_only, start = 0, time.perf_counter()
        bones_actor = plotter.actors["bones"]
        bones_actor.SetVisibility(False)
        while time.perf_counter() - start < seconds:
            mesh.update(played[muscles_only % len(played)].poses)
            plotter.ren_win.Render()
            muscles_only += 1
        elapsed_muscles = time.perf_counter() - start
    finally:
        plotter.close()
    return {
        "fps_with_bones": count / elapsed,
        "baseline_fps_muscles_only": muscles_only / elapsed_muscles,
        "fps_ratio_with_bones_to_muscles_only": (count / elapsed) / (muscles_only / elapsed_muscles),
        "bone_triangles": int(bones.surface.n_cells),
    }


def run(quick: bool = False) -> dict:
    path = find_arm26()
    if path is None:
        return {"skipped": "arm26.osim is not in shared/data beside this checkout"}
    angles = np.linspace(0.0, 130.0, 14 if quick else 131)
    rig = arm26_rig(path)
    baseline = arm26_rig(path, fit=False)
    rest = rest_volumes(rig)
    rows, played, played_unfitted = [], [], []
    folds, unfitted_folds = [], []
    pose_seconds = unfitted_seconds = 0.0
    for angle in angles:
        start = time.perf_counter()
        frame = rig.frame({"r_elbow_flex": float(angle)})
        pose_seconds += time.perf_counter() - start
        played.append(frame)
        start = time.perf_counter()
        unfitted = baseline.frame({"r_elbow_flex": float(angle)})
        unfitted_seconds += time.perf_counter() - start
        played_unfitted.append(unfitted)
        volume = np.array([pose_mesh(p).volume for p in frame.poses.poses])
        unfitted_volume = np.array([pose_mesh(p).volume for p in unfitted.poses.poses])
        chord = np.linalg.norm(frame.poses.insertions - frame.poses.origins, axis=1)
        rows.append(
            {
                "angle_deg": float(angle),
                "length_error_pct": 100 * np.abs(frame.length_mm / frame.opensim_length_mm - 1),
                "unfitted_length_error_pct": 100 * np.abs(unfitted.length_mm / unfitted.opensim_length_mm - 1),
                "chord_error_pct": 100 * np.abs(chord / frame.opensim_length_mm - 1),
                "volume_error_pct": 100 * np.abs(volume / rest - 1),
                "unfitted_volume_error_pct": 100 * np.abs(unfitted_volume / rest - 1),
                "wrap_depth_mm": frame.wrap_depth_mm,
                "unfitted_wrap_depth_mm": unfitted.wrap_depth_mm,
            }
        )
        if round(float(angle)) % 10 == 0:
            folds.append([self_intersecting_faces(pose_mesh(p)) for p in frame.poses.poses])
            unfitted_folds.append([self_intersecting_faces(pose_mesh(p)) for p in unfitted.poses.poses])
    names = [f"{a.library} on {a.muscle}" for a in rig.attachments]

    def worst(key: str) -> dict:
        values = np.array([r[key] for r in rows])
        return {n: float(v) for n, v in zip(names, values.max(axis=0))}

    out = {
        "model": str(path),
        "angles": len(angles),
        "scales": {n: a.scale for n, a in zip(names, rig.attachments)},
        "max_length_error_pct": worst("length_error_pct"),
        "baseline_unfitted_length_error_pct": worst("unfitted_length_error_pct"),
        "baseline_chord_length_error_pct": worst("chord_error_pct"),
        "max_volume_error_pct": worst("volume_error_pct"),
        "baseline_unfitted_volume_error_pct": worst("unfitted_volume_error_pct"),
        "max_wrap_depth_mm": worst("wrap_depth_mm"),
        "baseline_unfitted_wrap_depth_mm": worst("unfitted_wrap_depth_mm"),
        "max_self_intersecting_faces": dict(zip(names, np.max(folds, axis=0).tolist())),
        "baseline_unfitted_max_self_intersecting_faces": dict(zip(names, np.max(unfitted_folds, axis=0).tolist())),
        "pose_ms_per_frame": 1e3 * pose_seconds / len(angles),
        "baseline_unfitted_pose_ms_per_frame": 1e3 * unfitted_seconds / len(angles),
    }
    out["targets_met"] = {
        "length_within_0.5pct": max(out["max_length_error_pct"].values()) <= 0.5,
        "volume_within_0.1pct": max(out["max_volume_error_pct"].values()) <= 0.1,
        "wrap_depth_at_most_1mm": max(out["max_wrap_depth_mm"].values()) <= 1.0,
        "no_self_intersecting_faces": max(out["max_self_intersecting_faces"].values()) == 0,
    }
    if not quick and (path.parents[2] / "real-meshes").is_dir():
        out["real_meshes"] = _real_part(path, np.linspace(0.0, 130.0, 14))
    try:
        from pipeline.skeleton.bones import BoneMeshes

        bones = BoneMeshes(rig.model)
        playback = _playback_fps(played, bones, 1.0 if quick else 3.0)
        out.update(playback)
        unfitted_playback = _playback_fps(played_unfitted, bones, 1.0 if quick else 3.0)
        out["baseline_unfitted_fps_with_bones"] = unfitted_playback["fps_with_bones"]
        out["targets_met"]["playback_30fps_with_bones"] = playback["fps_with_bones"] >= 30.0
    except RuntimeError as exc:  # no display: VTK cannot open a window
        out["playback"] = f"not measured: {exc}"
    return out
