"""``musclebench bench [NAME|all]``: the benchmarks (model, outline, reconstruct, slice, timeline, ...).

Each benchmark is a module of :mod:`app.bench` with ``run(quick=False) -> dict``;
it measures its baseline in the same run and returns figures and ratios.
``--markdown PATH`` also writes the figures as a page (``make bench`` writes
``docs/benchmarks.md``, see :mod:`app.bench.report`).
"""

from __future__ import annotations

import argparse
import importlib
import json

from app.cli import add_command, add_json_flag, emit

#: Benchmark name -> module of :mod:`app.bench`.
BENCHMARKS = {
    "model": "app.bench.model",
    "outline": "app.bench.outline",
    "reconstruct": "app.bench.reconstruct",
    "slice": "app.bench.slice",
    "timeline": "app.bench.timeline",
    "memory": "app.bench.memory",
    "batch": "app.bench.batch",
    "startup": "app.bench.startup",
    "points": "app.bench.points",
    "fuzz": "app.bench.fuzz",
}


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "bench",
        help="run benchmarks and print their figures",
        description=(
            "Run one benchmark (or all) and print its figures; each measures its baseline in the same run and "
            "reports the ratios."
        ),
        examples=["musclebench bench startup --json", "musclebench bench all --quick"],
    )
    p.add_argument("name", nargs="?", default="all", choices=[*BENCHMARKS, "all"])
    p.add_argument("--quick", action="store_true", help="fewer repetitions (a smoke run)")
    p.add_argument("--markdown", metavar="PATH", help="also write the figures as a Markdown page to PATH")
    add_json_flag(p)
    p.set_defaults(func=run)


def _module(name: str):
    return importlib.import_module(BENCHMARKS[name])


def run(args: argparse.Namespace) -> int:
    names = list(BENCHMARKS) if args.name == "all" else [args.name]
    results = {name: _module(name).run(quick=args.quick) for name in names}
    if args.markdown:
        from app.bench.report import write_benchmarks_markdown

        write_benchmarks_markdown(results, args.markdown, command=f"musclebench bench {args.name}")
    if args.name == "all":
        emit(args, results, lambda: "\n".join(f"{k}: {json.dumps(v, indent=2)}" for k, v in results.items()))
    else:
        emit(args, results[args.name])
    return 0
