"""``musclebench labels import|export``: segmentations made elsewhere in, a study's outlines out.

``import STUDY FILE`` reads a 3D Slicer ``.seg.nrrd``, an NRRD or NIfTI label
map or a folder of PNG masks and turns each label into that muscle's
outlines (status ``imported``). The label map must lie on the study's grid
within half a voxel (``--resample`` resamples it). ``export STUDY OUT``
writes the outlines as a ``.seg.nrrd`` (3D Slicer) or ``.nii``/``.nii.gz``
with an ITK-SNAP label description beside it.
"""

from __future__ import annotations

import argparse

from app.cli import add_command, add_json_flag, emit


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "labels",
        help="import label maps as outlines, export outlines as label maps",
        description=(
            "Turn the labels of a segmentation (3D Slicer .seg.nrrd, NRRD, NIfTI from ITK-SNAP or "
            "TotalSegmentator, or a folder of PNG masks) into muscles' outlines of STUDY, or write the study's "
            "outlines back out as one label map."
        ),
        examples=[
            "musclebench labels import /tmp/ph seg.nii.gz --names labels.csv --json",
            "musclebench labels export /tmp/ph /tmp/ph-labels.seg.nrrd",
        ],
    )
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    imp = actions.add_parser("import", help="turn a label map's labels into muscles' outlines")
    imp.add_argument("study")
    imp.add_argument("file", help=".seg.nrrd, .nrrd, .nii, .nii.gz or a folder of PNG masks")
    imp.add_argument(
        "--names", metavar="LUT", help="label names: CSV value,name[,r,g,b], ITK-SNAP or Slicer colour table"
    )
    imp.add_argument("--resample", action="store_true", help="resample the labels onto the study's grid if they differ")
    add_json_flag(imp)
    imp.set_defaults(func=run_import)
    exp = actions.add_parser("export", help="write the study's outlines as a label map")
    exp.add_argument("study")
    exp.add_argument("out", help="OUT.seg.nrrd (3D Slicer) or OUT.nii / OUT.nii.gz (ITK-SNAP)")
    exp.add_argument("--muscles", nargs="+", metavar="NAME", help="only these muscles (default: every outlined one)")
    add_json_flag(exp)
    exp.set_defaults(func=run_export)


def run_import(args: argparse.Namespace) -> int:
    from pipeline.io.labels import read_labels, read_names
    from pipeline.io.study import Study
    from pipeline.outline.labels import plan_label_import, save_label_import

    study = Study.load(args.study)
    names = read_names(args.names) if args.names else None
    lm = read_labels(args.file, names=names, grid=(study.affine, (study.n_slices, *study.shape)))
    plan = plan_label_import(study, lm, resample=args.resample)
    save_label_import(study, plan)
    obj = {"study": str(study.root), "file": str(args.file), **plan.to_dict()}

    def text() -> str:
        lines = [
            f"{m['name']}: {m['slices']} slices ({m['first_slice']}..{m['last_slice']}) imported"
            + (f", {len(m['replaced_slices'])} earlier outlines replaced" if m["replaced_slices"] else "")
            for m in obj["muscles"]
        ]
        if obj["empty"]:
            lines.append(f"empty labels (no voxels): {', '.join(obj['empty'])}")
        if obj["unknown_values"]:
            lines.append(
                "unknown label values (no name): "
                + ", ".join(f"{u['value']} (layer {u['layer']})" for u in obj["unknown_values"])
            )
        if obj["resampled"]:
            lines.append(f"resampled onto the study's grid: {'; '.join(obj['resampled'])}")
        return "\n".join(lines)

    emit(args, obj, text)
    return 0


def run_export(args: argparse.Namespace) -> int:
    from pipeline.io.label_write import write_labels
    from pipeline.io.study import Study
    from pipeline.outline.labels import labels_from_study

    study = Study.load(args.study)
    lm = labels_from_study(study, args.muscles)
    written = write_labels(args.out, lm)
    obj = {
        **written,
        "segments": [s.to_dict() for s in lm.segments],
        "layers": int(lm.layers.shape[0]),
        "shape": list(lm.shape[::-1]),
    }
    text = f"wrote {written['path']}: {len(lm.segments)} segments, {obj['layers']} layer(s)" + (
        f"\nwarning: {written['overlapping_voxels']} voxels belong to two muscles; a NIfTI label map keeps the later"
        if written["overlapping_voxels"]
        else ""
    )
    emit(args, obj, text)
    return 0
