"""``musclebench phantom OUT [--seed N] [--slices N] [--size PX]``: make the synthetic phantom study."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.cli import add_command, add_json_flag, emit
from pipeline.io.staging import staged_folder
from pipeline.io.study import Study
from pipeline.phantom.generate import make_phantom_study, phantom_summary
from pipeline.phantom.truth import load_truth


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "phantom",
        help="generate the synthetic upper-arm phantom study with its ground truth",
        description=(
            "Write a synthetic transverse stack through an upper arm into the new study folder OUT, with its "
            "ground truth (labels, tendon, each muscle's exact surface) in OUT/truth, reproducibly from --seed."
        ),
        examples=["musclebench phantom /tmp/ph", "musclebench phantom /tmp/small --slices 16 --size 200 --json"],
    )
    p.add_argument("out", metavar="OUT", help="folder of the new study")
    p.add_argument("--seed", type=int, default=0, help="seed of the anatomy, textures and noise (default 0)")
    p.add_argument("--slices", type=int, default=40, help="number of slices over 156 mm (default 40: 4 mm apart)")
    p.add_argument("--size", type=int, default=400, help="slice width and height in pixels (default 400: 0.66 mm)")
    add_json_flag(p)
    p.set_defaults(func=run)


def _text(summary: dict) -> str:
    lines = [f"Synthetic phantom study in {summary['study']}: {summary['slices']} slices"]
    for m in summary["muscles"]:
        seed = m["seed"]
        touches = f", touches {', '.join(m['touches'])}" if m["touches"] else ""
        lines.append(
            f"  {m['name']}: slices {m['first_slice']}..{m['last_slice']}, "
            f"seed slice {seed['slice']} at ({seed['x']}, {seed['y']}){touches}"
        )
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.is_dir() and any(out.iterdir()):
        study = make_phantom_study(out, seed=args.seed, slices=args.slices, size=args.size)
    else:
        with staged_folder(out) as staging:
            make_phantom_study(staging, seed=args.seed, slices=args.slices, size=args.size)
        study = Study.load(out)
    summary = phantom_summary(study, load_truth(study))
    emit(args, summary, lambda: _text(summary))
    return 0
