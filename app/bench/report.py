"""The benchmark figures as a Markdown page (``docs/benchmarks.md``).

``make bench`` runs every benchmark and hands its JSON here, so the page is
always the figures of one run on one machine, never typed by hand. The
layout follows the JSON: a table of the scalar figures of each object, one
table for an object whose members are objects of the same figures (one row
each, such as per-muscle results), one table for a list of objects (an
object inside a row spreads over columns ``part: figure``, so every cell is
one figure), and a section for anything nested deeper.
"""

from __future__ import annotations

import os
import platform
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from pipeline.io.atomic import atomic_write_text

_SCALARS = (int, float, str, bool, type(None))


def _cell(value: Any) -> str:
    if isinstance(value, bool) or value is None:
        return str(value).lower()
    if isinstance(value, float):
        return f"{value:.4g}" if abs(value) < 1e5 else f"{value:.0f}"
    if isinstance(value, list) and all(isinstance(v, _SCALARS) for v in value):
        return ", ".join(_cell(v) for v in value) if value else "none"
    return str(value).replace("|", "\\|").replace("\n", " ")


def _is_flat(value: Any) -> bool:
    return isinstance(value, _SCALARS) or (isinstance(value, list) and all(isinstance(v, _SCALARS) for v in value))


def _columns(rows) -> list[str]:
    """Every key of the rows, each new one after the key it follows in its row."""
    columns: list[str] = []
    for row in rows:
        after = -1
        for key in row:
            if key not in columns:
                columns.insert(after + 1, key)
            after = columns.index(key)
    return columns


def _table(header: list[str], rows: list[list[Any]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in rows]
    return out + [""]


#: A list of strings with a string longer than this is a text block, whatever its length.
_LONG_LINE = 80


def _is_text_block(value: Any) -> bool:
    return (
        isinstance(value, list)
        and bool(value)
        and all(isinstance(v, str) for v in value)
        and (len(value) > 3 or any(len(v) > _LONG_LINE for v in value))
    )


def _flat_row(row: dict, prefix: str = "") -> dict:
    """A row whose objects are spread over ``part: figure`` columns."""
    out: dict = {}
    for key, value in row.items():
        if isinstance(value, dict):
            out.update(_flat_row(value, f"{prefix}{key}: "))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _members_tables(name: str, members: dict[str, dict], level: int) -> list[str]:
    """Tables for ``{member: {figure: value, part: {...}}}``: one row per member.

    The members' flat figures make one table; each part that every member has
    as an object makes its own, recursively (per-muscle results by chain and
    stage read as one table each).
    """
    out: list[str] = []
    columns = _columns({k: v for k, v in m.items() if _is_flat(v) and not _is_text_block(v)} for m in members.values())
    if columns:
        out += _table(["", *columns], [[n, *(m.get(c, "") for c in columns)] for n, m in members.items()])
    parts: list[str] = []
    for m in members.values():
        parts += [k for k, v in m.items() if isinstance(v, dict) and k not in parts]
    for part in parts:
        sub = {n: m[part] for n, m in members.items() if isinstance(m.get(part), dict)}
        out += ["#" * min(level + 1, 6) + f" {name}: {part}", "", *_members_tables(f"{name}: {part}", sub, level + 1)]
    return out


def _section(name: str, obj: Any, level: int) -> list[str]:
    heading = "#" * min(level, 6) + " " + name
    if _is_text_block(obj):
        return [heading, "", "```", *obj, "```", ""]
    if isinstance(obj, list):
        if obj and all(isinstance(v, dict) for v in obj):
            rows = [_flat_row(v) for v in obj]
            columns = _columns(rows)
            return [heading, "", *_table(columns, [[v.get(c, "") for c in columns] for v in rows])]
        return [heading, "", _cell(obj), ""]
    if not isinstance(obj, dict):
        return [heading, "", _cell(obj), ""]
    out = [heading, ""]
    flat = {k: v for k, v in obj.items() if _is_flat(v) and not _is_text_block(v)}
    if flat:
        out += _table(["figure", "value"], [[k, v] for k, v in flat.items()])
    for key, value in obj.items():
        if key in flat:
            continue
        members = isinstance(value, dict) and len(value) > 1 and all(isinstance(v, dict) for v in value.values())
        if members:
            out += [
                "#" * min(level + 1, 6) + f" {name}: {key}",
                "",
                *_members_tables(f"{name}: {key}", value, level + 1),
            ]
        else:
            out += _section(f"{name}: {key}", value, level + 1)
    return out


def benchmarks_markdown(results: dict[str, Any], *, command: str = "make bench") -> str:
    """The page for ``results`` (benchmark name to its JSON object)."""
    when = datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        "# Benchmark figures",
        "",
        f"Written by `{command}` on {when}: {os.cpu_count()} cores, {platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}, {platform.system()}. Every ratio compares against a baseline "
        "measured in the same run. Do not edit by hand: run `make bench` again.",
        "",
    ]
    for name, obj in results.items():
        lines += _section(name, obj, 2)
    return "\n".join(lines).rstrip() + "\n"


def write_benchmarks_markdown(results: dict[str, Any], path: str | Path, *, command: str = "make bench") -> Path:
    """Write :func:`benchmarks_markdown` of ``results`` to ``path`` atomically."""
    return atomic_write_text(Path(path), benchmarks_markdown(results, command=command))
