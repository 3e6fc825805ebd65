"""``musclebench interpolate STUDY MUSCLE``: fill the slices between outlined ones."""

from __future__ import annotations

import argparse

from app.cli import add_command, add_json_flag, emit
from pipeline.io.outlines import load_outlines, save_outlines
from pipeline.io.study import Study
from pipeline.outline.interpolate import interpolate_outlines


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "interpolate",
        help="interpolate a muscle's outline between its outlined slices",
        description=(
            "Fill the slices between MUSCLE's edited or propagated outlines from their signed distance fields, "
            "as the slice editor's I does; slices a user edited are kept."
        ),
        examples=["musclebench interpolate /tmp/ph biceps --json"],
    )
    p.add_argument("study")
    p.add_argument("muscle")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    study = Study.load(args.study)
    base = load_outlines(study, args.muscle)
    outlines, reports = interpolate_outlines(base, study.shape, pixel_mm=study.pixel_mm)
    save_outlines(study, outlines, base=base)
    emit(
        args,
        {"muscle": args.muscle, "slices": reports},
        lambda: "\n".join(r["message"] for r in reports) or "nothing to fill",
    )
    return 0
