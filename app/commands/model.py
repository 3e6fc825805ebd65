"""``musclebench model LIBRARY --trajectory SPEC --frames N``: play a
trajectory through the muscle model and print each frame's measures.

The frames are the timeline's (:class:`pipeline.playback.scene.Scene`): a
stretch or flex SPEC applies to each muscle relative to its own rest line; a
keyframe CSV gives absolute positions used for every muscle. ``length_mm``
is the arc length of the line of action, ``chord_mm`` the straight
origin-insertion distance, ``volume_mm3`` the volume of the solid. With
``--out DIR`` each muscle's posed surface is written per frame as ``.vtp``
with one ``model.pvd`` index (one part per muscle).
"""

from __future__ import annotations

import argparse
import time

from app.cli import UsageError, add_command, add_json_flag, emit
from app.commands.skeleton_options import add_skeleton_options
from app.commands.skeleton_options import model_text as skeleton_model_text
from app.commands.skeleton_options import run_model as run_skeleton_model
from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_library
from pipeline.io.series import write_series
from pipeline.model.measures import measure_stack, pose_mesh
from pipeline.model.pose import MODES
from pipeline.model.trajectory import spec_help
from pipeline.playback.scene import PlaybackParams, Scene


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "model",
        help="pose a .points library over a trajectory and measure it",
        description=(
            "Pose every muscle of LIBRARY over --frames frames of the trajectory SPEC with the thesis' dynamic "
            "model (constant volume; in the default mode the tendon keeps its shape) and report length and "
            "volume per frame; --out writes a .vtp per muscle per frame and a .pvd index for ParaView."
        ),
        examples=["musclebench model /tmp/ph/points --trajectory stretch:1:0.7 --frames 30 --out /tmp/ph/model --json"],
    )
    p.add_argument("library", metavar="LIBRARY", help="a .points file or a folder of them")
    p.add_argument("--trajectory", required=True, metavar="SPEC", help=spec_help())
    p.add_argument("--frames", type=int, required=True, metavar="N", help="frames from t=0 to t=1 (>= 2)")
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
    if args.frames < 2:
        raise UsageError(f"--frames: expected at least 2, got {args.frames}")
    if args.osim or args.map:
        out = run_skeleton_model(args)
        emit(args, out, lambda: skeleton_model_text(out))
        return 0
    muscles = _load(args.library)
    scene = Scene(
        muscles,
        params=PlaybackParams(lat=args.lat, long=args.long, mode=args.mode, frames=args.frames, fps=args.frames - 1),
        trajectory=args.trajectory,
    )
    names = scene.chosen
    results = [
        {"name": n, "rest_length_mm": float(scene.stack.arc_length[k]), "frames": []} for k, n in enumerate(names)
    ]
    meshes, times = [], []
    warnings: list[str] = []
    elapsed = 0.0
    for i in range(args.frames):
        start = time.perf_counter()
        frame = scene.frame(i)
        measures = None if frame.skipped else measure_stack(frame.poses)
        elapsed += time.perf_counter() - start
        times.append(frame.time_s)
        warnings.extend(frame.warnings)
        if measures is None:
            raise MuscleBenchError(frame.warnings[0])
        for result, m, own in zip(results, measures, frame.poses.warnings):
            result["frames"].append({"t": frame.time_s, **m.as_dict(), "warnings": list(own)})
        if args.out:
            meshes.append([(p.name, pose_mesh(p)) for p in frame.poses.poses])
    out = {"muscles": results, "ms_per_frame": 1e3 * elapsed / args.frames, "warnings": warnings}
    if args.out:
        out["pvd"] = str(write_series(args.out, "model", times, meshes))

    def text() -> str:
        lines = []
        for r in results:
            vols = [f["volume_mm3"] for f in r["frames"]]
            lengths = [f["length_mm"] for f in r["frames"]]
            lines.append(
                f"{r['name']}: rest length {r['rest_length_mm']:.1f} mm (arc), {min(lengths):.1f} to "
                f"{max(lengths):.1f} mm; volume of the solid {min(vols):.1f} to {max(vols):.1f} mm^3 over "
                f"{len(vols)} frames"
            )
        lines.append(f"{out['ms_per_frame']:.3f} ms per frame for {len(results)} muscles")
        lines.extend(f"warning: {w}" for w in warnings)
        if args.out:
            lines.append(f"wrote {out['pvd']}")
        return "\n".join(lines)

    emit(args, out, text)
    return 0
