"""The ``--osim MODEL.osim [--map LIB=OSIM,...]`` options of ``model`` and
``render``: the library rides an OpenSim model's muscle paths and the
trajectory drives the model's coordinates (``joint:COORD:FROM:TO`` or a
coordinate CSV)."""

from __future__ import annotations

import argparse
import time

from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_library
from pipeline.io.series import write_series
from pipeline.model.measures import pose_mesh
from pipeline.model.trajectory import parse_trajectory
from pipeline.skeleton.attach import parse_muscle_map
from pipeline.skeleton.model import load_model
from pipeline.skeleton.posing import SkeletonRig, build_rig, play_skeleton


def add_skeleton_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--osim", metavar="MODEL.osim", help="ride an OpenSim model's muscle paths (the SPEC drives its joints)"
    )
    p.add_argument(
        "--map",
        metavar="LIB=OSIM,...",
        help="library muscle = OpenSim muscle pairs (default: muscles of the same name)",
    )


def _library(path: str):
    muscles, errors = read_library(path)
    if errors:
        raise MuscleBenchError("; ".join(str(e) for e in errors))
    if not muscles:
        raise MuscleBenchError(f"{path}: expected .points files, got none")
    return muscles


def rig_from_args(args: argparse.Namespace) -> SkeletonRig:
    """Load the model, attach the library by ``--map`` and rig it."""
    if args.map and not args.osim:
        raise MuscleBenchError("--map: needs --osim MODEL.osim")
    trajectory = parse_trajectory(args.trajectory, drives="coordinates")
    model = load_model(args.osim)
    rig = build_rig(
        _library(args.library), model, parse_muscle_map(args.map), lat=args.lat, long=args.long, mode=args.mode
    )
    for name in trajectory.at(0.0):
        model.coordinate(name)
    return rig


def attachments_json(rig: SkeletonRig) -> list[dict]:
    return [
        {"library": a.library, "muscle": a.muscle, "scale": a.scale, "rest_volume_mm3": float(v)}
        for a, v in zip(rig.attachments, rig.rest_volume_mm3)
    ]


def run_model(args: argparse.Namespace) -> dict:
    """``model --osim``: play the trajectory on the rig and measure every frame."""
    rig = rig_from_args(args)
    start = time.perf_counter()
    played = play_skeleton(rig, args.trajectory, args.frames)
    elapsed = time.perf_counter() - start
    out = {
        "osim": str(rig.model.path),
        "attachments": attachments_json(rig),
        "frames": [{"t": t, **f.as_dict()} for t, f in played],
        "ms_per_frame": 1e3 * elapsed / len(played),
    }
    if args.out:
        times = [t for t, _ in played]
        meshes = [[(p.name, pose_mesh(p)) for p in f.poses.poses] for _, f in played]
        out["pvd"] = str(write_series(args.out, "model", times, meshes))
    return out


def model_text(out: dict) -> str:
    lines = [
        f"{a['library']} on {a['muscle']}: scale {a['scale']:.3f} model mm per library mm" for a in out["attachments"]
    ]
    for f in out["frames"]:
        coords = ", ".join(f"{k} {v:g}" for k, v in f["coordinates"].items())
        worst = max(f["muscles"].values(), key=lambda m: abs(m["length_mm"] / m["opensim_length_mm"] - 1))
        depth = max(m["wrap_depth_mm"] for m in f["muscles"].values())
        lines.append(
            f"t {f['t']:.3f} ({coords}): length off OpenSim's by at most "
            f"{100 * abs(worst['length_mm'] / worst['opensim_length_mm'] - 1):.3f}%, wrap depth {depth:.2f} mm"
        )
        lines.extend(f"warning: {w}" for w in f["warnings"])
    lines.append(f"{out['ms_per_frame']:.1f} ms per frame")
    return "\n".join(lines)


def run_render(args: argparse.Namespace, size: tuple[int, int]) -> dict:
    """``render --osim``: play on the rig, then draw the bones and muscles of every frame."""
    from app.skeleton_render import render_skeleton_frames
    from pipeline.skeleton.bones import BoneMeshes

    rig = rig_from_args(args)
    played = play_skeleton(rig, args.trajectory, args.frames)
    bones = BoneMeshes(rig.model)
    result = render_skeleton_frames(played, bones, args.out, size=size, fps=args.fps)
    result["warnings"] = [w for _, f in played for w in f.warnings]
    result["missing_bones"] = bones.missing
    return result
