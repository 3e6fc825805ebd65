"""``musclebench slice MESH OUT.points --planes N [--study STUDY --muscle NAME]``:
automatic slicing of a muscle surface into a ``.points`` file.

With a study and a muscle, each plane's tendon value is the fraction of its
cross-section that is tendon (:func:`pipeline.slicing.tendon.tendon_fractions`), from
the muscle's tendon outlines in the study, or, when it has no outlines, from
the phantom's ground truth.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from app.cli import UsageError, add_command, add_json_flag, emit
from pipeline.errors import MuscleBenchError
from pipeline.io.points import write_points
from pipeline.slicing.auto import auto_slice
from pipeline.slicing.tendon import tendon_fractions


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "slice",
        help="slice a closed muscle surface into a .points file",
        description=(
            "Cut the closed surface MESH with --planes planes perpendicular to a refined centreline, from the "
            "origin end to the insertion, and write them as the .points file OUT. With --study, each slice's "
            "tendon value comes from the muscle's outlines (or the phantom's truth)."
        ),
        examples=[
            "musclebench slice /tmp/ph/meshes/biceps_low.vtp /tmp/ph/points/biceps.points --planes 12 "
            "--study /tmp/ph --json"
        ],
    )
    p.add_argument("mesh", help="a closed surface pyvista reads (.vtp, .stl, .ply, .obj, ...)")
    p.add_argument("out", help="the .points file to write; its name is the muscle's")
    p.add_argument("--planes", type=int, required=True, metavar="N", help="number of planes (>= 2)")
    p.add_argument("--origin", choices=["superior", "inferior"], default="superior", help="which end is the origin")
    p.add_argument("--size", type=float, default=1.0, help="scale of the plane matrices (default 1)")
    p.add_argument("--tol", type=float, default=0.1, metavar="MM", help="refinement tolerance (default 0.1 mm)")
    p.add_argument(
        "--axis",
        metavar="AXIS",
        type=parse_axis,
        help="direction the muscle runs in: x, y, z or X,Y,Z (default: its longest direction); "
        "z for a muscle along a limb, which keeps wide muscles' planes near transverse",
    )
    p.add_argument(
        "--study", metavar="STUDY", help="study folder whose outlines (or phantom truth) give the tendon values"
    )
    p.add_argument("--muscle", metavar="NAME", help="the muscle in --study (default: the output file's name)")
    add_json_flag(p)
    p.set_defaults(func=run)


def parse_axis(text: str) -> tuple[float, float, float]:
    """``x``, ``y``, ``z`` or three comma-separated numbers, not all zero."""
    named = {"x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0), "z": (0.0, 0.0, 1.0)}
    if text.strip().lower() in named:
        return named[text.strip().lower()]
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(np.isfinite(values)) or not any(values):
        raise argparse.ArgumentTypeError(f"expected x, y, z or X,Y,Z (not all zero), got {text!r}")
    return values


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".points":
        raise MuscleBenchError(f"{out}: expected an output file ending in .points")
    if args.muscle and not args.study:
        raise UsageError("slice: --muscle needs --study (the study whose outlines give the tendon values)")
    from pipeline.io.meshes import read_mesh

    mesh = read_mesh(args.mesh)
    result = auto_slice(mesh, args.planes, origin=args.origin, tol_mm=args.tol, size=args.size, axis=args.axis)
    tendon, source = None, None
    if args.study:
        from pipeline.io.study import Study
        from pipeline.outline.masks import MaskSource

        study = Study.load(args.study)
        masks = MaskSource.best(study, args.muscle or out.stem)
        source, muscle_mask = masks.kind, masks.muscle_masks()
        if not muscle_mask.any():
            raise MuscleBenchError(
                f"{args.study}: expected pixels of {args.muscle or out.stem!r} in its {source}, got none"
            )
        tendon = tendon_fractions(result.slices, masks.tendon_masks(), muscle_mask, study.affine)
    muscle = result.to_muscle(out.stem, tendon)
    write_points(out, muscle)
    offsets = [float(np.linalg.norm(s.centroid - s.offset)) for s in result.slices]
    obj = {
        "out": str(out),
        "planes": len(result.slices),
        "length_mm": muscle.length_mm,
        "areas_mm2": [s.area_mm2 for s in result.slices],
        "tendon": [p.tendon for p in muscle.planes],
        "tendon_source": source,
        "max_centroid_offset_mm": max(offsets),
        "iterations": result.iterations,
        "converged": result.converged,
        "warnings": list(result.warnings),
    }
    text = (
        f"wrote {out}: {obj['planes']} planes, line of action {obj['length_mm']:.2f} mm, "
        f"areas {min(obj['areas_mm2']):.1f} to {max(obj['areas_mm2']):.1f} mm^2, "
        f"{result.iterations} refinements"
        + (f", tendon from the {source} {min(obj['tendon']):.2f} to {max(obj['tendon']):.2f}" if source else "")
        + "".join(f"\nwarning: {w}" for w in result.warnings)
    )
    emit(args, obj, text)
    return 0
