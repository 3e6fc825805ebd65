"""``musclebench outline STUDY MUSCLE``: a rough outline from a seed, or the phantom's truth.

``--slice K --seed X,Y`` outlines one slice from one click (thesis 2.2.5)
with the study's threshold (default: Lab distance from the seed's
neighbourhood), any registered method with ``--threshold KIND`` and its
``--param NAME=VALUE`` settings, the thesis' RGB box with ``--lo/--hi``, or a
Lab distance with ``--lab``; ``--mask FILE.png`` also writes the filled outline as an 8-bit
mask. ``--tendon K:X,Y`` samples the muscle's tendon colour as the slice
editor's Tendon colour click (K) does and keeps it with the muscle in
``study.json``, so this outline and every later ``propagate`` take the
tendon in. ``--from-truth`` fills every slice from a phantom's labels.
Slices are counted from 0, as in the outline files.
"""

from __future__ import annotations

import argparse

import numpy as np

from app.cli import UsageError, add_command, add_json_flag, emit
from pipeline.io.images import save_png
from pipeline.io.outlines import (
    MuscleOutlines,
    OutlineEdit,
    commit_edit,
    load_outlines,
    save_outlines,
)
from pipeline.io.study import Study
from pipeline.outline.annotations import load_tendon_colour
from pipeline.outline.raster import outline_from_mask, rasterize
from pipeline.outline.threshold import (
    THRESHOLD_METHODS,
    LabThreshold,
    RGBBoxThreshold,
    Threshold,
    sample_tendon_colour,
    study_threshold,
)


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


def threshold_help() -> str:
    """The threshold methods and their parameters, from the registry, for ``outline --help``."""
    lines = []
    for m in THRESHOLD_METHODS.values():
        params = ", ".join(f"{p.name} ({p.lo:g} to {p.hi:g}{' ' + p.unit if p.unit else ''})" for p in m.params)
        lines.append(f"{m.kind}: {m.summary}; --param {params}, prefilter")
    return "; ".join(lines)


def threshold_from_args(kind: str, params: list[str]) -> Threshold:
    """The threshold of method ``kind`` with ``NAME=VALUE`` settings (R,G,B for a triple)."""
    method = THRESHOLD_METHODS[kind]
    by_name = {p.name: p for p in method.params}
    values: dict = {}
    for item in params:
        name, sep, text = item.partition("=")
        if not sep:
            raise UsageError(f"--param: expected NAME=VALUE, got {item!r}")
        if name == "prefilter":
            values[name] = text
            continue
        if name not in by_name:
            raise UsageError(f"--param: the {kind} threshold has no {name!r}; it has {', '.join(by_name)}, prefilter")
        param = by_name[name]
        try:
            numbers = [param.value(float(v)) for v in text.split(",")]
        except ValueError:
            raise UsageError(f"--param {name}: expected a number, got {text!r}") from None
        if len(numbers) != param.channels:
            raise UsageError(f"--param {name}: expected {param.channels} value(s), got {text!r}")
        values[name] = tuple(numbers) if param.channels > 1 else numbers[0]
    return method.cls(**values)


def parse_tendon(text: str) -> tuple[int, tuple[float, float]]:
    """``K:X,Y`` -> (slice, (x, y))."""
    k, sep, xy = text.partition(":")
    try:
        if not sep:
            raise ValueError
        k = int(k)
        x, y = (float(v) for v in xy.split(","))
    except ValueError:
        raise UsageError(f"--tendon: expected K:X,Y (a slice and a pixel on its light tendon), got {text!r}") from None
    return k, (x, y)


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "outline",
        help="outline a muscle on a slice from a seed click (or from the phantom's truth)",
        description=(
            "Outline MUSCLE on slice K from a seed click at pixel X,Y, as the slice editor's Seed tool does: a ray "
            "runs anterior from the seed to the first pixel outside the colour threshold and the border is "
            "followed until it closes; the outline is saved in outlines/MUSCLE.json. --tendon samples the light "
            "tendon's colour as the Tendon colour click (K) does and keeps it with the muscle, so this outline "
            "and every later 'propagate' take the tendon in. Slices are counted from 0, pixels are X = column, "
            "Y = row."
        ),
        examples=[
            "musclebench outline /tmp/ph biceps --slice 19 --seed 203,131 --tendon 33:205,133",
            "musclebench outline /tmp/ph biceps --from-truth --json",
        ],
    )
    p.add_argument("study")
    p.add_argument("muscle")
    p.add_argument("--slice", type=int, help="slice index K (from 0)")
    p.add_argument("--seed", help="X,Y pixel inside the muscle")
    p.add_argument(
        "--tendon",
        metavar="K:X,Y",
        help="slice K and pixel X,Y on the muscle's light tendon: its colour is kept with the muscle",
    )
    p.add_argument("--lo", help="RGB box low R,G,B (the thesis box is 0,0,0 to 50,50,50)")
    p.add_argument("--hi", help="RGB box high R,G,B")
    p.add_argument("--lab", type=float, help="Lab distance from the seed's neighbourhood colour")
    p.add_argument(
        "--threshold",
        choices=THRESHOLD_METHODS.names(),
        help="threshold method (default: the study's): " + threshold_help(),
    )
    p.add_argument(
        "--param", action="append", default=[], metavar="NAME=VALUE", help="a setting of --threshold (repeatable)"
    )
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
    from pipeline.outline.masks import MaskSource

    source = MaskSource.truth(study, args.muscle)
    whole, tendon = source.muscle_masks(), source.tendon_masks()
    slices = {}
    for k in range(study.n_slices):
        if whole[k].any():
            slices[k] = outline_from_mask(whole[k], tendon_mask=tendon[k], status="truth")
    outlines = MuscleOutlines(args.muscle, slices)
    save_outlines(study, outlines)
    return _report(study, outlines, sorted(slices))


def _sample_tendon(study: Study, muscle: str, text: str, image, seed, threshold):
    """Sample, check and keep the tendon colour of ``--tendon K:X,Y`` (the slice editor's K click).

    The sample is compared with the muscle around the seed on ``image``
    (without a seed, with its outline on the nearest outlined slice).
    """
    from pipeline.outline.annotations import muscle_lightness, save_tendon_colour
    from pipeline.outline.tendon import TENDON_CONTRAST, TENDON_LIGHTNESS, judge_tendon_sample

    k, (x, y) = parse_tendon(text)
    if not 0 <= k < study.n_slices:
        raise UsageError(f"--tendon: slice {k} is not in the study (slices 0 to {study.n_slices - 1})")
    tendon = sample_tendon_colour(study.image(k), (x, y), prefilter=threshold.prefilter)
    if seed is not None:
        muscle_l = muscle_lightness(image, None, seed)
    else:
        slices = load_outlines(study, muscle).slices
        near = min(slices, key=lambda j: abs(j - k), default=None)
        muscle_l = muscle_lightness(study.image(near), slices[near]) if near is not None else None
    light = tendon.mean_lab[0]
    verdict = judge_tendon_sample(light, muscle_l)
    where = f"the tendon sample on slice {k} at ({x:g}, {y:g}) has L* {light:.0f}"
    if verdict == "not lighter than the muscle":
        raise UsageError(
            f"{where}, not lighter than the muscle (L* {muscle_l:.0f}) by {TENDON_CONTRAST:g}; sample the light tendon"
        )
    if verdict == "darker than tendon":
        raise UsageError(f"{where}, darker than tendon (L* {TENDON_LIGHTNESS:g} or more); sample the light tendon")
    save_tendon_colour(study, muscle, tendon, {"slice": k, "x": int(round(x)), "y": int(round(y))})
    return tendon


def run(args: argparse.Namespace) -> int:
    from pipeline.outline.rough import RoughOutlineParams, rough_outline

    study = Study.load(args.study)
    if args.from_truth:
        result = _from_truth(args, study)
        emit(args, result, f"{args.muscle}: {len(result['slices'])} slices filled from the truth")
        return 0
    if args.tendon and args.slice is None and args.seed is None:
        tendon = _sample_tendon(study, args.muscle, args.tendon, None, None, study_threshold(study))
        result = {"muscle": args.muscle, "tendon_colour": list(tendon.mean_lab), "slices": []}
        emit(args, result, f"{args.muscle}: tendon colour L* {tendon.mean_lab[0]:.0f} kept in study.json")
        return 0
    if args.slice is None or args.seed is None:
        raise UsageError("outline needs --slice K and --seed X,Y (or --tendon K:X,Y alone, or --from-truth)")
    if (args.lo is None) != (args.hi is None):
        raise UsageError("--lo and --hi go together")
    if sum(x is not None for x in (args.lo, args.lab, args.threshold)) > 1:
        raise UsageError("give one of --lo/--hi, --lab or --threshold")
    if args.param and args.threshold is None:
        raise UsageError("--param goes with --threshold KIND")
    if args.threshold is not None:
        threshold = threshold_from_args(args.threshold, args.param)
    elif args.lo is not None:
        threshold = RGBBoxThreshold(_triple(args.lo, "--lo"), _triple(args.hi, "--hi"))
    elif args.lab is not None:
        threshold = LabThreshold(distance=args.lab)
    else:
        threshold = study_threshold(study)
    image = study.image(args.slice)
    seed = parse_seed(args.seed)
    tendon = _sample_tendon(study, args.muscle, args.tendon, image, seed, threshold) if args.tendon else None
    if tendon is None:
        tendon = load_tendon_colour(study, args.muscle)[0]
    found = rough_outline(image, seed, params=RoughOutlineParams(threshold=threshold), tendon=tendon)
    outlines = load_outlines(study, args.muscle)
    edit = OutlineEdit(args.muscle, args.slice, outlines.slices.get(args.slice), found.outline, "rough outline")
    outlines = commit_edit(study, outlines, edit)
    if args.mask:
        save_png(args.mask, rasterize(found.outline, study.shape).astype(np.uint8) * 255)
    result = _report(study, outlines, [args.slice])
    result["start"] = list(found.start)
    result["tendon_colour"] = list(tendon.mean_lab) if tendon is not None else None
    s = result["slices"][0]
    emit(args, result, f"{args.muscle} slice {args.slice}: {s['area_mm2']:.1f} mm2, {s['points']} points")
    return 0
