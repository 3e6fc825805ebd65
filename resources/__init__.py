"""Data shipped with MuscleBench, read with :mod:`importlib.resources`."""

from __future__ import annotations

import json
from importlib import resources
from typing import Any


def read_text(name: str) -> str:
    """Return the text of the resource file ``name``."""
    return resources.files(__package__).joinpath(name).read_text(encoding="utf-8")


def read_json(name: str) -> Any:
    """Return the parsed JSON resource ``name``."""
    return json.loads(read_text(name))
