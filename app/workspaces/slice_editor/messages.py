"""Texts the slice editor shows: pipeline messages counted from 1, the muscle catalogue, the study's muscles."""

from __future__ import annotations

import json
import re
from importlib import resources

from pipeline.errors import MuscleBenchError
from pipeline.io.outlines import list_outlined_muscles

_SLICE_NUMBER = re.compile(r"\b(slices?|between|from) (\d+)(?:( and | to | or )(\d+))?\b")


def one_based_message(message: str) -> str:
    """A pipeline message with its 0-based slice numbers counted from 1, as the editor shows them.

    Rewrites "slice N", "slices N and M", "between N and M", "from N to M"
    ("slice 3: interpolated between 2 and 5" -> "slice 4: interpolated
    between 3 and 6").
    """

    def shift(m: re.Match) -> str:
        second = f"{m.group(3)}{int(m.group(4)) + 1}" if m.group(4) else ""
        return f"{m.group(1)} {int(m.group(2)) + 1}{second}"

    return _SLICE_NUMBER.sub(shift, message)


def load_catalogue() -> list[dict]:
    """The thesis' Tables 1.1 and 1.2 from ``resources/muscles.json`` ([] when absent)."""
    try:
        text = resources.files("resources").joinpath("muscles.json").read_text(encoding="utf-8")
    except (FileNotFoundError, OSError):
        return []
    obj = json.loads(text)
    entries = obj.get("muscles", []) if isinstance(obj, dict) else obj
    out = []
    for e in entries:
        if isinstance(e, dict) and e.get("name"):
            table = str(e.get("table", ""))
            modelled = e.get("modelled", table == "1.1")
            out.append(
                {
                    "name": e["name"],
                    "origin": _text(e.get("origin", "")),
                    "insertion": _text(e.get("insertion", "")),
                    "modelled": bool(modelled),
                    "table": table,
                }
            )
    return out


def _text(value) -> str:
    return ", ".join(map(str, value)) if isinstance(value, (list, tuple)) else str(value)


def study_muscles(study) -> list[str]:
    """Muscles the study knows: its outline files and, for a phantom, its truth."""
    names = set(list_outlined_muscles(study))
    if study.synthetic and (study.root / "truth").is_dir():
        from pipeline.phantom.truth import load_truth

        try:
            names |= {m.name for m in load_truth(study).muscles}
        except (MuscleBenchError, OSError, ValueError):
            pass
    return sorted(names)
