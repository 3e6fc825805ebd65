"""``musclebench study from-labels FILE OUT``: a study made from a label map alone.

The slices show the labels in their colours and the study's affine is the
label map's, so meshes and ``.points`` come out in its physical space; each
label becomes a muscle with imported outlines, ready for ``reconstruct``,
``slice`` and ``batch``.
"""

from __future__ import annotations

import argparse

from app.cli import add_command, add_json_flag, emit


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "study",
        help="make studies from other data",
        description=(
            "Make a new study from other data: from-labels builds one whose slices and outlines both come "
            "from a label map (its grid, spacing and labels)."
        ),
        examples=["musclebench study from-labels seg.nii.gz /tmp/from-labels --names labels.csv"],
    )
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    fl = actions.add_parser("from-labels", help="a study whose slices and outlines come from a label map")
    fl.add_argument("file", help=".seg.nrrd, .nrrd, .nii or .nii.gz")
    fl.add_argument("out", help="the new study folder (must be new or empty)")
    fl.add_argument("--names", metavar="LUT", help="label names for a plain label map (as labels import)")
    fl.add_argument("--name", help="the study's name (default: the file's)")
    add_json_flag(fl)
    fl.set_defaults(func=run_from_labels)


def run_from_labels(args: argparse.Namespace) -> int:
    from app.cli import UsageError
    from pipeline.io.label_map import label_kind
    from pipeline.io.labels import read_labels, read_names
    from pipeline.outline.labels import study_from_labels

    if label_kind(args.file) == "png":
        raise UsageError(f"{args.file}: PNG masks carry no geometry; import them into a study with labels import")
    lm = read_labels(args.file, names=read_names(args.names) if args.names else None)
    study, plan = study_from_labels(lm, args.out, name=args.name)
    obj = {
        "study": str(study.root),
        "slices": study.n_slices,
        "shape": list(study.shape),
        "pixel_mm": study.pixel_mm,
        "slice_spacing_mm": study.slice_spacing_mm,
        "space_origin": study.space_origin.tolist(),
        **plan.to_dict(),
    }
    emit(
        args,
        obj,
        lambda: (
            f"made {study.root}: {study.n_slices} slices of {study.shape[1]}x{study.shape[0]} px, "
            f"{study.pixel_mm:.4g} mm pixels, {study.slice_spacing_mm:.4g} mm apart; muscles "
            + ", ".join(f"{m['name']} ({m['slices']} slices)" for m in obj["muscles"])
            + (f"\nempty labels: {', '.join(obj['empty'])}" if obj["empty"] else "")
        ),
    )
    return 0
