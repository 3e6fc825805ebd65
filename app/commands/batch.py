"""``musclebench batch STUDY``: every muscle through reconstruct, slice and evaluate, in parallel on Dask.

A local cluster of processes by default (``--workers N``), or an existing
Dask cluster by ``--scheduler tcp://HOST:8786`` whose workers see the study
folder. A progress bar shows on stderr; the JSON holds each muscle's results
or its error. One failing muscle never stops the others: the command exits 0
when all succeeded, 2 when a muscle's input was bad, 1 when one hit a bug.
"""

from __future__ import annotations

import argparse
import sys

from app.cli import add_command, add_json_flag, emit


def register(sub: argparse._SubParsersAction) -> None:
    from pipeline.batch.run import DEFAULT_PLANES, STEPS

    p = add_command(
        sub,
        "batch",
        help="reconstruct, slice and evaluate every muscle of a study in parallel (Dask)",
        description=(
            "Run the chosen steps (reconstruct, slice, evaluate) for every outlined muscle of STUDY as Dask tasks, "
            "on a local cluster or an existing scheduler; a muscle that fails is reported and the others go on."
        ),
        examples=[
            "musclebench batch /tmp/ph --steps reconstruct,slice --json",
            "musclebench batch /tmp/ph --muscles biceps deltoid --scheduler tcp://10.0.0.5:8786",
        ],
    )
    p.add_argument("study")
    p.add_argument("--muscles", nargs="+", metavar="NAME", help="only these muscles (default: every outlined one)")
    p.add_argument(
        "--steps", default="reconstruct", metavar="STEPS", help=f"comma list of {','.join(STEPS)} (default reconstruct)"
    )
    p.add_argument("--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--workers", type=int, metavar="N", help="processes of the local cluster (default: the cores)")
    p.add_argument(
        "--planes", type=int, default=DEFAULT_PLANES, metavar="N", help="planes per muscle of the slice step"
    )
    add_json_flag(p)
    p.set_defaults(func=run)


class ProgressBar:
    """A one-line progress bar on a terminal; one line per finished muscle elsewhere."""

    def __init__(self, stream=None, width: int = 30):
        self.stream = sys.stderr if stream is None else stream
        self.width = width
        self.tty = bool(getattr(stream, "isatty", lambda: False)())

    def __call__(self, done: int, total: int, result: dict | None, running: list) -> None:
        if result is not None:
            status = "ok" if result["ok"] else f"FAILED ({result['error']})"
            line = f"{result['muscle']}: {status} in {result['seconds']:.1f} s"
            if self.tty:
                self.stream.write("\r\033[K" + line + "\n")
            else:
                self.stream.write(f"[{done}/{total}] {line}\n")
        if self.tty:
            filled = int(self.width * done / max(total, 1))
            now = f" running {', '.join(running)}" if running else ""
            self.stream.write(f"\r\033[K[{'#' * filled}{'.' * (self.width - filled)}] {done}/{total}{now}"[:160])
            if done == total:
                self.stream.write("\n")
        self.stream.flush()


def run(args: argparse.Namespace) -> int:
    from pipeline.batch.run import check_steps, run_batch

    steps = check_steps(args.steps.split(","))
    result = run_batch(
        args.study,
        args.muscles,
        steps=steps,
        scheduler=args.scheduler,
        workers=args.workers,
        planes=args.planes,
        progress=ProgressBar(),
    )
    obj = {"study": args.study, "steps": list(steps), **result.to_dict()}

    def text() -> str:
        lines = [
            f"{obj['ok']} of {len(obj['muscles'])} muscles ran on {obj['workers']} workers in {obj['seconds']:.1f} s"
        ]
        for r in obj["muscles"]:
            if not r["ok"]:
                lines.append(f"  {r['muscle']}: {r['failed_step']} failed: {r['error']}")
                continue
            parts = []
            if "reconstruct" in r["steps"]:
                parts.append(f"low mesh {r['steps']['reconstruct']['volume_mm3']:.1f} mm^3")
            if "slice" in r["steps"]:
                parts.append(f"{r['steps']['slice']['planes']} planes, {r['steps']['slice']['length_mm']:.1f} mm")
            if "evaluate" in r["steps"]:
                e = r["steps"]["evaluate"]
                mesh = e.get("mesh")
                parts.append(
                    f"mean distance {mesh['mean_distance_mm']:.3f} mm, volume {mesh['volume_error_pct']:+.2f}%"
                    if mesh
                    else f"volume {e['volume_error_pct']:+.2f}% against the outlined voxels"
                )
            lines.append(f"  {r['muscle']}: " + "; ".join(parts))
        return "\n".join(lines)

    emit(args, obj, text)
    if any(r.get("kind") == "bug" for r in result.failed):
        return 1
    return 2 if result.failed else 0
