"""``musclebench import SRC OUT``: make a study from slice photographs."""

from __future__ import annotations

import argparse

from app.cli import add_command, add_json_flag, emit
from pipeline.io.images import RawLayout
from pipeline.io.importing import ImportParams, import_study


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "import",
        help="import a folder of images (or raw RGB frames) as a study",
        description=(
            "Make the new study OUT from the images of SRC (PNG, TIFF or JPEG in name order, or raw 24-bit RGB "
            "frames with --raw). --shrink and --every reduce the stack the thesis' way and update the pixel size "
            "and slice spacing. A damaged image fails the import, naming it, and leaves nothing behind."
        ),
        examples=[
            "musclebench import ~/vhf/arm /tmp/arm --pixel 0.33 --spacing 1",
            "musclebench import ~/vhm/raw /tmp/vhm --raw 2048x1216:planar --shrink --every 4",
        ],
    )
    p.add_argument("src", help="a folder of images in name order, a single image, or raw files")
    p.add_argument("out", help="the new study folder")
    p.add_argument("--shrink", action="store_true", help="keep every 2nd pixel in x and y (as the thesis)")
    p.add_argument("--every", type=int, default=1, metavar="N", help="keep every Nth slice")
    p.add_argument("--pixel", type=float, default=0.33, metavar="MM", help="source pixel size (default 0.33)")
    p.add_argument("--spacing", type=float, default=1.0, metavar="MM", help="source slice spacing (default 1)")
    p.add_argument("--raw", metavar="WxH[:planar|:interleaved]", help="raw 24-bit RGB sources of this size")
    p.add_argument("--name", help="study name (default: the source's name)")
    add_json_flag(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    raw = RawLayout.parse(args.raw) if args.raw else None
    params = ImportParams(pixel_mm=args.pixel, spacing_mm=args.spacing, shrink=args.shrink, every=args.every, raw=raw)
    study = import_study(args.src, args.out, params, name=args.name)
    result = {
        "study": str(study.root),
        "slices": study.n_slices,
        "width": study.shape[1],
        "height": study.shape[0],
        "pixel_mm": study.pixel_mm,
        "slice_spacing_mm": study.slice_spacing_mm,
        "raw": study.raw.to_json() if study.raw else None,
    }
    emit(
        args,
        result,
        f"imported {study.n_slices} slices of {study.shape[1]}x{study.shape[0]} px "
        f"({study.pixel_mm} mm pixels, {study.slice_spacing_mm} mm apart) into {study.root}",
    )
    return 0
