"""``musclebench slice MESH OUT.points --planes N``: automatic slicing of a
muscle surface into a ``.points`` file (SPEC section 5)."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from app.cli import add_json_flag, emit
from pipeline.errors import MuscleBenchError
from pipeline.points_format import write_points
from pipeline.slicing import auto_slice


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("slice", help="slice a closed muscle surface into a .points file")
    p.add_argument("mesh", help="a closed surface pyvista reads (.vtp, .stl, .ply, .obj, ...)")
    p.add_argument("out", help="the .points file to write; its name is the muscle's")
    p.add_argument("--planes", type=int, required=True, metavar="N", help="number of planes (>= 2)")
    p.add_argument("--origin", choices=["superior", "inferior"], default="superior", help="which end is the origin")
    p.add_argument("--size", type=float, default=1.0, help="scale of the plane matrices (default 1)")
    p.add_argument("--tol", type=float, default=0.1, metavar="MM", help="refinement tolerance (default 0.1 mm)")
    add_json_flag(p)
    p.set_defaults(func=run)


def read_mesh(path: str | Path):
    """Read a surface with pyvista, with a clear message when it cannot."""
    import pyvista as pv

    path = Path(path)
    if not path.is_file():
        raise MuscleBenchError(f"{path}: expected a mesh file, got no such file")
    try:
        return pv.read(path)
    except Exception as exc:  # pyvista/VTK raise many kinds for unreadable files
        raise MuscleBenchError(f"{path}: expected a mesh pyvista reads (.vtp, .stl, .ply, .obj), got {exc}") from exc


def run(args: argparse.Namespace) -> int:
    out = Path(args.out)
    if out.suffix.lower() != ".points":
        raise MuscleBenchError(f"{out}: expected an output file ending in .points")
    mesh = read_mesh(args.mesh)
    result = auto_slice(mesh, args.planes, origin=args.origin, tol_mm=args.tol, size=args.size)
    muscle = result.to_muscle(out.stem)
    write_points(out, muscle)
    offsets = [float(np.linalg.norm(s.centroid - s.offset)) for s in result.slices]
    obj = {
        "out": str(out),
        "planes": len(result.slices),
        "length_mm": muscle.length_mm,
        "areas_mm2": [s.area_mm2 for s in result.slices],
        "max_centroid_offset_mm": max(offsets),
        "iterations": result.iterations,
        "converged": result.converged,
        "warnings": list(result.warnings),
    }
    text = (
        f"wrote {out}: {obj['planes']} planes, line of action {obj['length_mm']:.2f} mm, "
        f"areas {min(obj['areas_mm2']):.1f} to {max(obj['areas_mm2']):.1f} mm^2, "
        f"{result.iterations} refinements" + "".join(f"\nwarning: {w}" for w in result.warnings)
    )
    emit(args, obj, text)
    return 0
