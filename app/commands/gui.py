"""``musclebench [gui] [STUDY]``: open the workbench."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("gui", help="open the workbench (default command)")
    p.add_argument("study", nargs="?", help="study folder; default: the last one, else the phantom")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from app.main_window import run_gui

    return run_gui(args.study)
