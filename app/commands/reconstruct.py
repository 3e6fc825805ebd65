"""``musclebench reconstruct STUDY MUSCLE``: outlines to the raw, smoothed, high and low meshes.

The mask stack comes from the muscle's outlines, or with ``--from-truth``
from a phantom study's truth labels. The meshes, the label volume
(``.nrrd`` and ``.seg.nrrd``) and any ``--export`` files go to the study's
``meshes/`` folder, all or nothing.
"""

from __future__ import annotations

import argparse
import sys

from app.cli import UsageError, add_command, add_json_flag, emit
from pipeline.io.meshes import export_format_names
from pipeline.surface.decimation import DECIMATION_METHODS
from pipeline.surface.extract import SURFACE_METHODS
from pipeline.surface.smoothing import SMOOTHING_METHODS


def register(sub: argparse._SubParsersAction) -> None:
    from pipeline.surface.reconstruct import ReconstructParams

    default = ReconstructParams()
    p = add_command(
        sub,
        "reconstruct",
        help="build a muscle's surface meshes from its outlines",
        description=(
            "Build MUSCLE's raw, smoothed, high and low resolution surfaces from its outlines (or the phantom's "
            "truth) and write them, with the label volume as .nrrd and .seg.nrrd, to the study's meshes/ folder, "
            f"all or nothing. The default chain: the {default.surface.method} surface, {default.smoothing.method} "
            f"smoothing and {default.low.method} decimation to {default.high.tolerance_mm:g} mm (high) and "
            f"{default.low.tolerance_mm:g} mm (low); --thesis runs the thesis' chain instead."
        ),
        examples=[
            "musclebench reconstruct /tmp/ph biceps --json",
            "musclebench reconstruct /tmp/ph biceps --thesis --export stl",
        ],
    )
    p.add_argument("study")
    p.add_argument("muscle")
    p.add_argument("--surface", choices=SURFACE_METHODS, help=f"surface method (default: {default.surface.method})")
    p.add_argument("--smooth", choices=SMOOTHING_METHODS, help=f"smoothing (default: {default.smoothing.method})")
    p.add_argument(
        "--tolerance",
        type=float,
        metavar="MM",
        help=f"low-resolution decimation tolerance (default {default.low.tolerance_mm:g})",
    )
    p.add_argument("--decimate", choices=DECIMATION_METHODS, help=f"decimation (default: {default.low.method})")
    p.add_argument(
        "--interpolate", type=int, metavar="N", help="odd slices per slice spacing by shape-based interpolation"
    )
    p.add_argument(
        "--thesis", action="store_true", help="every stage exactly as the thesis (mc, exact patch fit, Schroeder)"
    )
    p.add_argument(
        "--export",
        default="",
        metavar="FMTS",
        help=f"also export the low mesh: comma list of {','.join(export_format_names())}",
    )
    p.add_argument("--from-truth", action="store_true", help="use the phantom's truth labels instead of the outlines")
    add_json_flag(p)
    p.set_defaults(func=run)


def _mask_stack(args: argparse.Namespace, study):
    from pipeline.outline.masks import MaskSource

    kind = MaskSource.truth if args.from_truth else MaskSource.outlines
    return kind(study, args.muscle).muscle_box()


def run(args: argparse.Namespace) -> int:
    from pipeline.io.study import Study
    from pipeline.surface.reconstruct import (
        ReconstructParams,
        reconstruct,
        write_reconstruction,
    )

    study = Study.load(args.study)
    if args.thesis:
        if any(v is not None for v in (args.surface, args.smooth, args.decimate, args.tolerance, args.interpolate)):
            raise UsageError(
                "--thesis fixes every stage: leave out --surface, --smooth, --decimate, --tolerance, --interpolate"
            )
        params = ReconstructParams.thesis()
    else:
        params = ReconstructParams.from_options(
            surface=args.surface,
            smooth=args.smooth,
            decimate=args.decimate,
            tolerance_mm=args.tolerance,
            interpolation=args.interpolate,
        )
    export = tuple(f for f in (s.strip() for s in args.export.split(",")) if f)
    mask, origin = _mask_stack(args, study)
    try:
        rec = reconstruct(mask, study.affine, params, origin=origin, full_shape=(study.n_slices, *study.shape))
    except ValueError as exc:
        raise UsageError(f"{args.muscle}: {exc}") from exc
    paths = write_reconstruction(study, args.muscle, rec, export=export)
    for warning in rec.warnings:
        print(f"musclebench reconstruct: warning: {args.muscle}: {warning}", file=sys.stderr)
    obj = {
        "muscle": args.muscle,
        "stages": [
            {k: s.to_dict()[k] for k in ("name", "seconds", "vertices", "triangles", "volume_mm3", "report")}
            for s in rec.stages
        ],
        "meshes": {name: str(paths[name]) for name in ("raw", "smoothed", "high", "low")},
        "files": {name: str(path) for name, path in paths.items()},
        "warnings": rec.warnings,
    }

    def text() -> str:
        lines = [f"{args.muscle}:"]
        for s in rec.stages:
            lines.append(
                f"  {s.name:<10} {s.seconds:7.3f} s  {s.vertices:>7} vertices  {s.triangles:>7} triangles"
                f"  {s.volume_mm3:12.1f} mm^3"
            )
        lines += [f"  {name}: {path}" for name, path in paths.items()]
        return "\n".join(lines)

    emit(args, obj, text)
    return 0
