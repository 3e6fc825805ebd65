"""What a user attaches to a muscle beside its outlines: notes, reference
images and the tendon colour sample, and the muscle's lightness that a
tendon sample is compared with.

Notes live in ``notes/<muscle>.json``, reference images are copied into
``references/<muscle>/`` (atlases are copyrighted, so MuscleBench ships none;
users bring their own), and the tendon colour is kept in ``study.json``
under ``thresholds["tendon"][muscle]``. Every write is atomic.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from pipeline.errors import MuscleBenchError
from pipeline.io.atomic import atomic_write_json
from pipeline.io.outlines import SliceOutline, check_muscle_name, now_stamp
from pipeline.outline.colour import rgb_to_lab
from pipeline.outline.raster import rasterize, rasterize_tendon
from pipeline.outline.threshold import TendonColour


def notes_path(study, muscle: str) -> Path:
    """Where the notes on ``muscle`` are kept."""
    return study.root / "notes" / f"{check_muscle_name(muscle)}.json"


def load_notes(study, muscle: str) -> str:
    """The user's notes on ``muscle`` in ``study`` ("" when none)."""
    path = notes_path(study, muscle)
    if not path.is_file():
        return ""
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MuscleBenchError(f"{path}: expected a JSON notes file, got {exc}") from None
    if not isinstance(obj, dict) or not isinstance(obj.get("notes", ""), str):
        raise MuscleBenchError(f'{path}: expected {{"notes": text}}, got {str(obj)[:60]}')
    return obj.get("notes", "")


def save_notes(study, muscle: str, text: str) -> Path:
    """Write the notes on ``muscle`` atomically to ``notes/<muscle>.json``."""
    return atomic_write_json(notes_path(study, muscle), {"muscle": muscle, "notes": text, "time": now_stamp()})


def references_dir(study, muscle: str) -> Path:
    """The folder of ``muscle``'s reference images."""
    return study.root / "references" / check_muscle_name(muscle)


def reference_images(study, muscle: str) -> list[Path]:
    """The reference images attached to ``muscle``, by name."""
    folder = references_dir(study, muscle)
    if not folder.is_dir():
        return []
    return sorted(p for p in folder.iterdir() if p.is_file() and not p.name.startswith("."))


def add_reference_images(study, muscle: str, paths) -> list[Path]:
    """Copy image files into ``references/<muscle>/`` (never overwriting) and return the copies."""
    folder = references_dir(study, muscle)
    folder.mkdir(parents=True, exist_ok=True)
    copies = []
    for src in map(Path, paths):
        if not src.is_file():
            raise MuscleBenchError(f"reference image {src} does not exist")
        dest = folder / src.name
        n = 1
        while dest.exists():
            dest = folder / f"{src.stem}-{n}{src.suffix}"
            n += 1
        tmp = folder / f".{dest.name}.tmp"
        shutil.copyfile(src, tmp)
        tmp.replace(dest)
        copies.append(dest)
    return copies


def load_tendon_colour(study, muscle: str) -> tuple[TendonColour | None, dict]:
    """The tendon colour sampled for ``muscle`` and where (``{"slice", "x", "y"}``, 0-based), or ``(None, {})``.

    Kept in ``study.json`` under ``thresholds["tendon"][muscle]`` beside the
    outline threshold, so the study carries it and every tool reads it.
    """
    table = (study.thresholds or {}).get("tendon") or {}
    obj = table.get(muscle) if isinstance(table, dict) else None
    if obj is None:
        return None, {}
    where = f"{study.root / 'study.json'}: thresholds.tendon.{muscle}"
    if not isinstance(obj, dict) or "mean_lab" not in obj:
        raise MuscleBenchError(f'{where}: expected {{"mean_lab": [L, a, b], "distance": ...}}, got {str(obj)[:60]}')
    try:
        tendon = TendonColour(tuple(obj["mean_lab"]), float(obj.get("distance", 10.0)))
        place = {key: int(obj[key]) for key in ("slice", "x", "y") if key in obj}
    except (TypeError, ValueError) as exc:
        raise MuscleBenchError(f"{where}: {exc}") from None
    return tendon, place


def save_tendon_colour(study, muscle: str, tendon: TendonColour | None, place: dict | None = None) -> None:
    """Keep (or with ``None`` forget) the tendon colour of ``muscle`` in ``study.json``, atomically."""
    check_muscle_name(muscle)
    thresholds = dict(study.thresholds or {})
    table = dict(thresholds.get("tendon") or {})
    if tendon is None:
        table.pop(muscle, None)
    else:
        table[muscle] = {
            "mean_lab": [round(v, 3) for v in tendon.mean_lab],
            "distance": tendon.distance,
            **{key: int(v) for key, v in (place or {}).items()},
            "time": now_stamp(),
        }
    if table:
        thresholds["tendon"] = table
    else:
        thresholds.pop("tendon", None)
    study.thresholds = thresholds
    study.save()


def muscle_lightness(image: np.ndarray, outline: SliceOutline | None, seed=None, *, radius: int = 5) -> float | None:
    """Mean CIE L* of the muscle on ``image``: inside ``outline`` less its tendon part, else around ``seed``.

    What a tendon colour sample is compared with ("lighter than the muscle");
    ``None`` when neither gives at least 10 pixels.
    """
    h, w = image.shape[:2]
    mask = np.zeros((h, w), bool)
    if outline is not None and outline.regions:
        mask = rasterize(outline, (h, w))
        if outline.tendon:
            mask &= ~rasterize_tendon(outline, (h, w))
    if mask.sum() < 10 and seed is not None:
        r, c = int(round(seed[1])), int(round(seed[0]))
        mask = np.zeros((h, w), bool)
        mask[max(r - radius, 0) : r + radius + 1, max(c - radius, 0) : c + radius + 1] = True
    if mask.sum() < 10:
        return None
    return float(rgb_to_lab(image[mask])[:, 0].mean())
