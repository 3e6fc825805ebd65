"""``musclebench evaluate STUDY [MUSCLE]``: outlines (and low meshes) against the phantom's truth."""

from __future__ import annotations

import argparse

from app.cli import UsageError, add_command, add_json_flag, emit
from pipeline.io.outlines import list_outlined_muscles
from pipeline.io.study import Study
from pipeline.phantom.evaluate import evaluate_muscle


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "evaluate",
        help="Dice and contour distance of outlines against a phantom's truth",
        description=(
            "Measure the outlines of MUSCLE (default: every outlined muscle) of a phantom study against its "
            "truth labels: Dice per slice and in 3D, and the mean contour distance in mm."
        ),
        examples=["musclebench evaluate /tmp/ph biceps --json"],
    )
    p.add_argument("study")
    p.add_argument("muscle", nargs="?")
    add_json_flag(p)
    p.set_defaults(func=run)


def _mesh_entry(study: Study, muscle) -> dict | None:
    path = study.meshes_dir / f"{muscle.name}_low.vtp"
    if not path.is_file():
        return None
    try:
        from pipeline.surface.reconstruct import evaluate_mesh
    except ImportError:
        return None
    import pyvista as pv

    return evaluate_mesh(pv.read(str(path)), muscle.surface())


def run(args: argparse.Namespace) -> int:
    from pipeline.phantom.truth import load_truth

    study = Study.load(args.study)
    if not study.synthetic:
        raise UsageError(f"{study.root}: evaluate needs a phantom study with its truth (this one is not synthetic)")
    truth = load_truth(study)
    by_name = {m.name: m for m in truth.muscles}
    names = [args.muscle] if args.muscle else [m for m in list_outlined_muscles(study) if m in by_name]
    entries = []
    for name in names:
        entry = evaluate_muscle(study, name, truth)
        entry.pop("slices")
        mesh = _mesh_entry(study, by_name[name])
        if mesh is not None:
            entry["mesh"] = mesh
        entries.append(entry)
    emit(
        args,
        {"muscles": entries},
        lambda: (
            "\n".join(
                f"{e['name']}: Dice mean {e['dice_mean']:.3f} min {e['dice_min']:.3f}, contour "
                f"{e['mean_contour_distance_mm']:.2f} mm, "
                f"{e['slices_outlined']}/{e['slices_in_truth']} slices"
                for e in entries
            )
            or "no outlined muscles"
        ),
    )
    return 0
