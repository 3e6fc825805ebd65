"""The ``musclebench`` command line.

Every sub-command lives in its own module of :mod:`app.commands` with a
``register(subparsers)`` function that adds its parser and sets ``func``.
With ``--json`` a command prints exactly one JSON object on stdout. Bad input
(a :class:`pipeline.errors.MuscleBenchError`) prints the message on stderr and
exits 2; anything else is a bug and leaves its traceback (exit 1). A
cancelled run (Ctrl+C) exits 130.
"""

from __future__ import annotations

import argparse
import importlib
import json
import sys
from typing import Any, Callable, Sequence

from pipeline.errors import CancelledError, MuscleBenchError

#: The modules of :mod:`app.commands`, in the order ``--help`` lists them.
COMMAND_MODULES = [
    "gui",
    "phantom",
    "import_",
    "points",
    "slice",
    "model",
    "outline",
    "propagate",
    "interpolate",
    "evaluate",
    "reconstruct",
    "labels",
    "study",
    "batch",
    "render",
    "bench",
]


class UsageError(MuscleBenchError):
    """A command line that cannot be carried out."""


def emit(args: argparse.Namespace, obj: dict[str, Any], text: str | Callable[[], str] | None = None) -> None:
    """Print ``obj`` as one JSON object with ``--json``, else ``text``.

    The JSON is always valid: a NaN or infinity becomes ``null`` and is named
    in a warning on stderr (:func:`finite_json`).
    """
    if getattr(args, "json", False) or text is None:
        clean, bad = finite_json(obj)
        for where in bad:
            print(
                f"musclebench {args.command}: warning: {where} is not a finite number; written as null", file=sys.stderr
            )
        print(json.dumps(clean, default=_json_default, allow_nan=False, indent=None if args.json else 2))
    else:
        print(text() if callable(text) else text)


def finite_json(obj: Any, where: str = "") -> tuple[Any, list[str]]:
    """``obj`` with every non-finite number replaced by ``None``, and the
    paths (``files[0].planes[2].area_mm2``) of those replaced."""
    import math

    bad: list[str] = []
    value = _json_default(obj) if type(obj).__module__ == "numpy" else obj
    if isinstance(value, float) and not math.isfinite(value):
        return None, [where or "the result"]
    if isinstance(value, dict):
        out = {}
        for k, v in value.items():
            out[k], more = finite_json(v, f"{where}.{k}" if where else str(k))
            bad += more
        return out, bad
    if isinstance(value, (list, tuple)):
        out = []
        for i, v in enumerate(value):
            item, more = finite_json(v, f"{where}[{i}]")
            out.append(item)
            bad += more
        return out, bad
    return value, bad


def _json_default(value: Any) -> Any:
    try:
        import numpy as np

        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
    except ImportError:  # pragma: no cover
        pass
    return str(value)


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit 2 with the message."""

    def error(self, message: str) -> None:  # noqa: D401 - argparse API
        self.print_usage(sys.stderr)
        print(f"musclebench: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """Build the parser of every sub-command."""
    parser = _Parser(
        prog="musclebench",
        description=(
            "Turn colour cryosection photographs into measured, dynamic muscle models. "
            "'musclebench COMMAND --help' describes each command with an example. Slices are "
            "counted from 0 on the command line, as in the study's files (the workbench shows them from 1)."
        ),
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    for name in COMMAND_MODULES:
        importlib.import_module(f"app.commands.{name}").register(sub)
    return parser


def add_command(
    sub: argparse._SubParsersAction, name: str, *, help: str, description: str, examples: Sequence[str]
) -> argparse.ArgumentParser:
    """Add sub-command ``name``: ``help`` in the list of commands, ``description``
    and ``examples`` (whole command lines) in its own ``--help``."""
    lines = "\n".join(f"  {e}" for e in examples)
    return sub.add_parser(
        name,
        help=help,
        description=description,
        epilog=f"example{'s' if len(examples) > 1 else ''}:\n{lines}",
        formatter_class=_Formatter,
    )


class _Formatter(argparse.RawDescriptionHelpFormatter):
    """Wraps the description as prose and keeps the examples' lines as written."""

    def _fill_text(self, text: str, width: int, indent: str) -> str:
        if text.startswith("example"):
            return super()._fill_text(text, width, indent)
        return argparse.HelpFormatter._fill_text(self, text, width, indent)


def add_json_flag(parser: argparse.ArgumentParser) -> None:
    """Add the ``--json`` flag every sub-command takes."""
    parser.add_argument("--json", action="store_true", help="print exactly one JSON object on stdout")


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``musclebench`` with ``argv`` (default: ``sys.argv[1:]``)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    if not argv or (argv[0] not in parser._subparsers._group_actions[0].choices and not argv[0].startswith("-")):
        argv = ["gui", *argv]
    args = parser.parse_args(argv)
    if args.command is None:
        argv = ["gui"]
        args = parser.parse_args(argv)
    try:
        result = args.func(args)
    except MuscleBenchError as exc:
        print(f"musclebench {args.command}: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, CancelledError):
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
