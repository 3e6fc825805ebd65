"""``musclebench propagate STUDY MUSCLE --from K --to K2``: carry an outline along the stack.

It takes the muscle's tendon colour kept in ``study.json`` (by ``outline
--tendon`` or the slice editor's Tendon colour click), as the slice editor's
propagation does. Slices are counted from 0, as in the outline files.
"""

from __future__ import annotations

import argparse

from app.cli import UsageError, add_command, add_json_flag, emit
from pipeline.io.outlines import list_outlined_muscles, load_outlines, save_outlines
from pipeline.io.study import Study
from pipeline.outline.annotations import load_tendon_colour
from pipeline.outline.propagate import propagate_muscle
from pipeline.outline.threshold import study_threshold


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "propagate",
        help="propagate a muscle's outline from slice K towards slice K2",
        description=(
            "Carry MUSCLE's outline on slice K slice by slice towards K2, as the slice editor's ] and [ do: each "
            "slice is re-thresholded near the previous outline, taking in the muscle's tendon colour when one is "
            "kept (outline --tendon), with the other muscles' outlines as barriers. It stops where the muscle "
            "ends or splits, and before a slice a user edited. Slices are counted from 0."
        ),
        examples=[
            "musclebench propagate /tmp/ph biceps --from 19 --to 39",
            "musclebench propagate /tmp/ph biceps --from 19 --to 0 --json",
        ],
    )
    p.add_argument("study")
    p.add_argument("muscle")
    p.add_argument("--from", dest="start", type=int, required=True, help="the outlined slice to start from (from 0)")
    p.add_argument("--to", dest="stop", type=int, required=True, help="the last slice to reach (from 0)")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    study = Study.load(args.study)
    base = outlines = load_outlines(study, args.muscle)
    if args.start not in outlines.slices:
        raise UsageError(f"{args.muscle} has no outline on slice {args.start}; outline it first")
    others = [load_outlines(study, m) for m in list_outlined_muscles(study) if m != args.muscle]
    tendon = load_tendon_colour(study, args.muscle)[0]
    outlines, reports = propagate_muscle(
        study,
        outlines,
        start=args.start,
        stop=args.stop,
        threshold=study_threshold(study),
        others=others,
        tendon=tendon,
    )
    save_outlines(study, outlines, base=base)
    result = {"muscle": args.muscle, "slices": reports}
    emit(args, result, lambda: "\n".join(r["message"] for r in reports))
    return 0
