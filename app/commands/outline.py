"""``musclebench outline STUDY MUSCLE``: a rough outline from a seed, or the phantom's truth.

``--slice K --seed X,Y`` outlines one slice from one click (thesis 2.2.5)
with the study's threshold (default: Lab distance from the seed's
neighbourhood), the thesis' RGB box with ``--lo/--hi``, or a Lab distance
with ``--lab``; ``--mask FILE.png`` also writes the filled outline as an 8-bit
mask. ``--from-truth`` fills every slice from a phantom's labels.
"""

from __future__ import annotations

import argparse

import numpy as np

from app.cli import UsageError, add_json_flag, emit
from pipeline.io.images import save_png
from pipeline.io.outlines import (
    MuscleOutlines,
    OutlineEdit,
    commit_edit,
    load_outlines,
    save_outlines,
)
from pipeline.io.study import Study
from pipeline.outline.raster import outline_from_mask, rasterize
from pipeline.outline.threshold import LabThreshold, RGBBoxThreshold, study_threshold


def _triple(text: str, flag: str) -> tuple[int, int, int]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"{flag}: expected R,G,B integers, got {text!r}") from None
    if len(values) != 3:
        raise UsageError(f"{flag}: expected three values R,G,B, got {text!r}")
    return values


def parse_seed(text: str) -> tuple[float, float]:
    try:
        x, y = (float(v) for v in text.split(","))
    except ValueError:
        raise UsageError(f"--seed: expected X,Y pixel coordinates, got {text!r}") from None
    return x, y


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("outline", help="outline a muscle on a slice from a seed click (or from the phantom's truth)")
    p.add_argument("study")
    p.add_argument("muscle")
    p.add_argument("--slice", type=int, help="slice index K")
    p.add_argument("--seed", help="X,Y pixel inside the muscle")
    p.add_argument("--lo", help="RGB box low R,G,B (the thesis box is 0,0,0 to 50,50,50)")
    p.add_argument("--hi", help="RGB box high R,G,B")
    p.add_argument("--lab", type=float, help="Lab distance from the seed's neighbourhood colour")
    p.add_argument("--mask", help="write the filled outline of the slice as an 8-bit PNG mask")
    p.add_argument("--from-truth", action="store_true", help="fill every slice from the phantom's truth labels")
    add_json_flag(p)
    p.set_defaults(func=run)


def _report(study: Study, outlines: MuscleOutlines, slices) -> dict:
    return {
        "muscle": outlines.muscle,
        "slices": [
            {
                "slice": k,
                "area_mm2": round(outlines.slices[k].area_px * study.pixel_mm**2, 3),
                "points": outlines.slices[k].n_points,
                "status": outlines.slices[k].status,
            }
            for k in slices
        ],
    }


def _from_truth(args, study: Study) -> dict:
    from pipeline.phantom.generate import load_truth

    if not study.synthetic:
        raise UsageError(f"{study.root}: --from-truth needs a phantom study (this one is not synthetic)")
    truth = load_truth(study)
    by_name = {m.name: m for m in truth.muscles}
    if args.muscle not in by_name:
        raise UsageError(f"the phantom has no muscle {args.muscle!r}; it has {', '.join(by_name)}")
    m = by_name[args.muscle]
    slices = {}
    for k in range(study.n_slices):
        mask = truth.labels[k] == m.label
        if mask.any():
            slices[k] = outline_from_mask(mask, tendon_mask=truth.tendon[k] & mask, status="truth")
    outlines = MuscleOutlines(args.muscle, slices)
    save_outlines(study, outlines)
    return _report(study, outlines, sorted(slices))


def run(args: argparse.Namespace) -> int:
    from pipeline.outline.rough import RoughOutlineParams, rough_outline

    study = Study.load(args.study)
    if args.from_truth:
        result = _from_truth(args, study)
        emit(args, result, f"{args.muscle}: {len(result['slices'])} slices filled from the truth")
        return 0
    if args.slice is None or args.seed is None:
        raise UsageError("outline needs --slice K and --seed X,Y (or --from-truth)")
    if (args.lo is None) != (args.hi is None):
        raise UsageError("--lo and --hi go together")
    if args.lo is not None and args.lab is not None:
        raise UsageError("give either --lo/--hi or --lab, not both")
    if args.lo is not None:
        threshold = RGBBoxThreshold(_triple(args.lo, "--lo"), _triple(args.hi, "--hi"))
    elif args.lab is not None:
        threshold = LabThreshold(distance=args.lab)
    else:
        threshold = study_threshold(study)
    image = study.image(args.slice)
    found = rough_outline(image, parse_seed(args.seed), params=RoughOutlineParams(threshold=threshold))
    outlines = load_outlines(study, args.muscle)
    edit = OutlineEdit(args.muscle, args.slice, outlines.slices.get(args.slice), found.outline, "rough outline")
    outlines = commit_edit(study, outlines, edit)
    if args.mask:
        save_png(args.mask, rasterize(found.outline, study.shape).astype(np.uint8) * 255)
    result = _report(study, outlines, [args.slice])
    result["start"] = list(found.start)
    s = result["slices"][0]
    emit(args, result, f"{args.muscle} slice {args.slice}: {s['area_mm2']:.1f} mm2, {s['points']} points")
    return 0
