"""``musclebench [gui] [STUDY]``: open the workbench."""

from __future__ import annotations

import argparse

from app.cli import add_command


def register(sub: argparse._SubParsersAction) -> None:
    p = add_command(
        sub,
        "gui",
        help="open the workbench (default command)",
        description=(
            "Open the workbench on STUDY; without one, on the last study opened, else on the built-in "
            "synthetic phantom (generated on first use)."
        ),
        examples=["musclebench", "musclebench gui /tmp/ph"],
    )
    p.add_argument("study", nargs="?", help="study folder; default: the last one, else the phantom")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.main_window import run_gui

    return run_gui(args.study)
