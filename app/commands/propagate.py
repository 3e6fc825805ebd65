"""``musclebench propagate STUDY MUSCLE --from K --to K2``: carry an outline along the stack."""

from __future__ import annotations

import argparse

from app.cli import UsageError, add_json_flag, emit
from pipeline.io.outlines import list_outlined_muscles, load_outlines, save_outlines
from pipeline.io.study import Study
from pipeline.outline.propagate import propagate_muscle
from pipeline.outline.threshold import study_threshold


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("propagate", help="propagate a muscle's outline from slice K towards slice K2")
    p.add_argument("study")
    p.add_argument("muscle")
    p.add_argument("--from", dest="start", type=int, required=True, help="the outlined slice to start from")
    p.add_argument("--to", dest="stop", type=int, required=True, help="the last slice to reach")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    study = Study.load(args.study)
    outlines = load_outlines(study, args.muscle)
    if args.start not in outlines.slices:
        raise UsageError(f"{args.muscle} has no outline on slice {args.start}; outline it first")
    others = [load_outlines(study, m) for m in list_outlined_muscles(study) if m != args.muscle]
    outlines, reports = propagate_muscle(
        study, outlines, start=args.start, stop=args.stop, threshold=study_threshold(study), others=others
    )
    save_outlines(study, outlines)
    result = {"muscle": args.muscle, "slices": reports}
    emit(args, result, lambda: "\n".join(r["message"] for r in reports))
    return 0
