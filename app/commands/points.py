"""``musclebench points info FILE...``: what a ``.points`` file holds."""

from __future__ import annotations

import argparse

from app.cli import add_command, add_json_flag, emit
from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.points import PointsMuscle, crossing_planes, polygon_area_mm2, read_points


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "points",
        help="inspect .points files",
        description="Read .points files (the muscle library) and report what they hold.",
        examples=["musclebench points info /tmp/ph/points/biceps.points"],
    )
    actions = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    info = actions.add_parser("info", help="planes, points, areas and length of each file")
    info.add_argument("files", nargs="+", metavar="FILE", help=".points files")
    add_json_flag(info)
    info.set_defaults(func=run)


def describe_muscle(muscle: PointsMuscle) -> dict:
    """The JSON summary of one muscle: per plane its tendon value, point
    count, offset, centroid and polygon area; the length along the centroids."""
    return {
        "name": muscle.name,
        "numplanes": len(muscle.planes),
        "planes": [
            {
                "tendon": plane.tendon,
                "points": len(plane.points),
                "offset": plane.offset.tolist(),
                "centroid": plane.centroid.tolist(),
                "area_mm2": polygon_area_mm2(plane.points),
            }
            for plane in muscle.planes
        ],
        "length_mm": muscle.length_mm,
        "crossing_planes": [list(pair) for pair in crossing_planes(muscle)],
    }


def _table(files: list[dict]) -> str:
    out = []
    for f in files:
        out.append(f"{f['name']}: {f['numplanes']} planes, length {f['length_mm']:.2f} mm")
        out.append(f"  {'plane':>5} {'tendon':>7} {'points':>6} {'area mm2':>10}   centroid (mm)")
        for i, p in enumerate(f["planes"]):
            c = " ".join(f"{v:9.3f}" for v in p["centroid"])
            out.append(f"  {i:>5} {p['tendon']:>7.3f} {p['points']:>6} {p['area_mm2']:>10.2f}   {c}")
        for i, j in f["crossing_planes"]:
            out.append(f"  warning: planes {i} and {j} cross inside the muscle (the solid between them folds)")
    return "\n".join(out)


def run(args: argparse.Namespace) -> int:
    files, errors = [], []
    for path in args.files:
        try:
            files.append(describe_muscle(read_points(path)))
        except FormatError as exc:
            errors.append(exc)
    if len(errors) == 1:
        raise errors[0]
    if errors:
        raise MuscleBenchError("\n".join(str(e) for e in errors))
    emit(args, {"files": files}, lambda: _table(files))
    return 0
