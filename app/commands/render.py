"""``musclebench render LIBRARY --trajectory SPEC --frames N --out DIR [--size WxH]``:
render a library's playback offscreen, one PNG per frame.

The frames are the timeline's (:class:`pipeline.playback.scene.Scene`), drawn with
the same actors as the timeline workspace (:func:`widgets.scene_actors.add_scene_actors`). With
no ``DISPLAY`` the command re-runs itself under ``xvfb-run`` when it is
installed; otherwise VTK's own offscreen (EGL) window is tried, and a clear
error is given when that fails too.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app.cli import UsageError, add_command, add_json_flag, emit
from app.commands.skeleton_options import add_skeleton_options, run_render
from pipeline.errors import MuscleBenchError
from pipeline.io.points import read_library
from pipeline.model.trajectory import spec_help
from pipeline.playback.export import FrameWriter, play_frames
from pipeline.playback.scene import PlaybackParams, Scene
from widgets.scene_actors import add_scene_actors

#: Set in the environment of the re-run under xvfb-run, so it happens once.
XVFB_MARK = "MUSCLEBENCH_UNDER_XVFB"
#: Background of rendered frames (dark, so the red muscle stands out).
BACKGROUND = ((0.07, 0.07, 0.09), (0.20, 0.21, 0.24))


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "render",
        help="render a library's playback offscreen as PNG frames",
        description=(
            "Pose LIBRARY over the trajectory SPEC as 'model' does and render each frame offscreen into "
            "DIR/frame_0000.png, ..."
        ),
        examples=["musclebench render /tmp/ph/points --trajectory stretch:1:0.7 --frames 30 --out /tmp/ph/frames"],
    )
    p.add_argument("library", metavar="LIBRARY", help="a .points file or a folder of them")
    p.add_argument("--trajectory", required=True, metavar="SPEC", help=spec_help())
    p.add_argument("--frames", type=int, required=True, metavar="N", help="frames to render (>= 2)")
    p.add_argument("--out", required=True, metavar="DIR", help="folder for frame_0000.png ...")
    p.add_argument("--size", default="800x600", metavar="WxH", help="image size in pixels (default 800x600)")
    p.add_argument("--lat", type=int, default=20, help="LATITUDINAL resolution (default 20)")
    p.add_argument("--long", type=int, default=20, help="LONGITUDINAL resolution (default 20)")
    p.add_argument("--mode", default="default", choices=["default", "thesis"])
    p.add_argument("--fps", type=float, default=30.0, help="nominal frame rate: frame i is at i/fps s (default 30)")
    add_skeleton_options(p)
    add_json_flag(p)
    p.set_defaults(func=run)


def parse_size(text: str) -> tuple[int, int]:
    """``"800x600"`` -> ``(800, 600)``; 16 to 8192 pixels each way."""
    parts = text.lower().split("x")
    try:
        w, h = (int(v) for v in parts)
    except ValueError:
        raise UsageError(f"--size: expected WIDTHxHEIGHT in pixels, got {text!r}") from None
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise UsageError(f"--size: expected 16 to 8192 pixels each way, got {text!r}")
    return w, h


def use_headlight(plotter) -> None:
    """Light ``plotter`` with one headlight only.

    Each light is a loop over every drawn pixel in VTK's shader; under
    software OpenGL the five lights of a light kit cost a fifth of a
    frame of the 31-muscle library, for a look the single headlight keeps
    (the muscle faces the viewer, its silhouette darkens)."""
    import pyvista as pv

    plotter.remove_all_lights()
    plotter.add_light(pv.Light(light_type="headlight"))


def frame_camera(plotter, scene: Scene) -> None:
    """An isometric view that holds every frame's origins and insertions and the first surface."""
    ends = np.vstack([np.vstack([scene.end_paths(n).origins, scene.end_paths(n).insertions]) for n in scene.chosen])
    bounds = np.array(plotter.bounds, float).reshape(3, 2)
    low = np.minimum(bounds[:, 0], ends.min(axis=0))
    high = np.maximum(bounds[:, 1], ends.max(axis=0))
    plotter.view_isometric()
    plotter.reset_camera(bounds=np.stack([low, high], axis=1).ravel().tolist())


def render_frames(scene: Scene, out: str | Path, *, size: tuple[int, int] = (800, 600)) -> dict:
    """Render every frame of ``scene`` offscreen into ``out`` as PNGs.

    Skipped frames (a muscle of zero length) are not written; they are
    listed with their warnings.

    Returns
    -------
    dict
        ``frames`` (written), ``files``, ``skipped`` (indices), ``warnings``,
        ``seconds`` and ``fps`` (frames written per second, posing,
        rendering and writing included).
    """
    import pyvista as pv

    start = time.perf_counter()
    mesh, frames = play_frames(scene, what="render")
    plotter = pv.Plotter(off_screen=True, window_size=list(size))
    try:
        plotter.set_background(BACKGROUND[0], top=BACKGROUND[1])
        use_headlight(plotter)
        add_scene_actors(plotter, mesh)
        frame_camera(plotter, scene)
        writer = FrameWriter(out, fps=scene.params.fps)
        warnings: list[str] = []
        skipped: list[int] = []
        for frame in frames:
            warnings.extend(frame.warnings)
            if frame.skipped:
                skipped.append(frame.index)
                continue
            plotter.render()
            writer.write(np.asarray(plotter.screenshot(return_img=True))[..., :3])
        files = writer.close()
    finally:
        plotter.close()
    seconds = time.perf_counter() - start
    return {
        "frames": len(files),
        "files": [str(f) for f in files],
        "skipped": skipped,
        "warnings": warnings,
        "seconds": seconds,
        "fps": len(files) / seconds if seconds > 0 else 0.0,
    }


def _rerun_under_xvfb(size: tuple[int, int]) -> int | None:
    """Re-run this command under ``xvfb-run`` when there is no display; the
    exit code, or None to render here."""
    if os.environ.get("DISPLAY") or os.environ.get(XVFB_MARK) or shutil.which("xvfb-run") is None:
        return None
    env = dict(os.environ, **{XVFB_MARK: "1"})
    screen = f"-screen 0 {max(size[0], 1024)}x{max(size[1], 768)}x24"
    cmd = ["xvfb-run", "-a", "-s", screen, sys.executable, "-m", "app", *sys.argv[1:]]
    return subprocess.run(cmd, env=env, check=False).returncode


def run(args: argparse.Namespace) -> int:
    size = parse_size(args.size)
    if args.frames < 2:
        raise UsageError(f"--frames: expected at least 2, got {args.frames}")
    if args.osim or args.map:
        return _run_on_skeleton(args, size)
    muscles, broken = read_library(args.library)
    for error in broken:
        print(f"musclebench render: skipping {error}", file=sys.stderr)
    if not muscles:
        raise MuscleBenchError(f"{args.library}: expected at least one readable .points file, got none")
    scene = Scene(
        muscles,
        params=PlaybackParams(lat=args.lat, long=args.long, mode=args.mode, frames=args.frames, fps=args.fps),
        trajectory=args.trajectory,
    )
    scene.skipped_frames()
    if Path(sys.argv[0]).name in ("musclebench", "__main__.py") and "render" in sys.argv[1:]:
        code = _rerun_under_xvfb(size)
        if code is not None:
            return code
    try:
        result = render_frames(scene, args.out, size=size)
    except RuntimeError as exc:
        raise MuscleBenchError(f"render: cannot open an offscreen window (no DISPLAY and no xvfb-run?): {exc}") from exc
    result["broken"] = [str(e) for e in broken]
    emit(
        args,
        result,
        lambda: (
            f"{result['frames']} frames in {result['seconds']:.2f} s ({result['fps']:.1f} fps) "
            f"into {args.out}" + "".join(f"\nwarning: {w}" for w in result["warnings"])
        ),
    )
    return 0


def _run_on_skeleton(args: argparse.Namespace, size: tuple[int, int]) -> int:
    """``render --osim``: the bones and the muscles riding them (see :mod:`app.commands.skeleton_options`)."""
    if Path(sys.argv[0]).name in ("musclebench", "__main__.py") and "render" in sys.argv[1:]:
        code = _rerun_under_xvfb(size)
        if code is not None:
            return code
    try:
        result = run_render(args, size)
    except RuntimeError as exc:
        raise MuscleBenchError(f"render: cannot open an offscreen window (no DISPLAY and no xvfb-run?): {exc}") from exc
    emit(
        args,
        result,
        lambda: (
            f"{result['frames']} frames in {result['seconds']:.2f} s ({result['fps']:.1f} fps) into {args.out}"
            + "".join(f"\nwarning: {w}" for w in result["warnings"])
        ),
    )
    return 0
