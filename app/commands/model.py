"""``musclebench model LIBRARY --trajectory SPEC --frames N``: play a
trajectory through the muscle model and print each frame's measures.

A stretch or flex SPEC applies to each muscle relative to its own rest line;
a keyframe CSV gives absolute positions used for every muscle. With
``--out DIR`` each muscle's posed surface is written per frame as ``.vtp``
with one ``model.pvd`` index (one part per muscle).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from app.cli import UsageError, add_json_flag, emit
from app.commands.skeleton_options import add_skeleton_options
from app.commands.skeleton_options import model_text as skeleton_model_text
from app.commands.skeleton_options import run_model as run_skeleton_model
from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_library
from pipeline.io.series import write_series
from pipeline.model.measures import measure_stack, pose_mesh
from pipeline.model.pose import MODES, pose_stack, stack_wireframes
from pipeline.model.trajectory import parse_trajectory, spec_help
from pipeline.model.wireframe import build_wireframe


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("model", help="pose a .points library over a trajectory and measure it")
    p.add_argument("library", metavar="LIBRARY", help="a .points file or a folder of them")
    p.add_argument("--trajectory", required=True, metavar="SPEC", help=spec_help())
    p.add_argument("--frames", type=int, required=True, metavar="N", help="frames from t=0 to t=1")
    p.add_argument("--lat", type=int, default=20, metavar="N", help="points per slice (default 20)")
    p.add_argument("--long", type=int, default=20, metavar="N", help="slices per muscle (default 20)")
    p.add_argument("--mode", choices=MODES, default="default", help="default or thesis dynamics")
    p.add_argument("--out", metavar="DIR", help="write a .vtp per muscle per frame and model.pvd")
    add_skeleton_options(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def _load(library: str):
    muscles, errors = read_library(library)
    if errors:
        raise MuscleBenchError("; ".join(str(e) for e in errors))
    if not muscles:
        raise UsageError(f"{library}: expected .points files, got none")
    return muscles


def run(args: argparse.Namespace) -> int:
    if args.frames < 1:
        raise UsageError(f"--frames: expected at least 1, got {args.frames}")
    if args.osim or args.map:
        out = run_skeleton_model(args)
        emit(args, out, lambda: skeleton_model_text(out))
        return 0
    muscles = _load(args.library)
    wireframes = [build_wireframe(m, lat=args.lat, long=args.long) for m in muscles]
    trajectories = [
        parse_trajectory(args.trajectory, rest_origin=w.origin, rest_insertion=w.insertion) for w in wireframes
    ]
    stack = stack_wireframes(wireframes)
    frames = [tr.frames(args.frames) for tr in trajectories]
    times = [t for t, _ in frames[0]]
    results = [{"name": w.name, "rest_length_mm": w.rest_length_mm, "frames": []} for w in wireframes]
    meshes = []
    elapsed = 0.0
    for k, t in enumerate(times):
        states = [f[k][1] for f in frames]
        start = time.perf_counter()
        poses = pose_stack(
            stack,
            np.array([s[0] for s in states]),
            np.array([s[1] for s in states]),
            origin_rotations=[s[2] for s in states],
            insertion_rotations=[s[3] for s in states],
            mode=args.mode,
        )
        measures = measure_stack(poses)
        elapsed += time.perf_counter() - start
        for result, m, warnings in zip(results, measures, poses.warnings):
            result["frames"].append({"t": t, **m.as_dict(), "warnings": list(warnings)})
        if args.out:
            meshes.append([(p.name, pose_mesh(p)) for p in poses.poses])
    out = {"muscles": results, "ms_per_frame": 1e3 * elapsed / len(times)}
    if args.out:
        out["pvd"] = str(write_series(args.out, "model", times, meshes))

    def text() -> str:
        lines = []
        for r in results:
            vols = [f["volume_mm3"] for f in r["frames"]]
            lines.append(
                f"{r['name']}: rest {r['rest_length_mm']:.1f} mm, volume {min(vols):.1f} to {max(vols):.1f} "
                f"mm^3 over {len(vols)} frames"
            )
        lines.append(f"{out['ms_per_frame']:.3f} ms per frame for {len(results)} muscles")
        if args.out:
            lines.append(f"wrote {out['pvd']}")
        return "\n".join(lines)

    emit(args, out, text)
    return 0
