"""Muscle outlines and their files: polygons per slice, the undo model, and
``outlines/<muscle>.json`` of a study.

An outline of one muscle on one slice is a set of polygons in pixel
coordinates (``x`` = column, ``y`` = row, pixel ``(c, r)`` centred on
``(c, r)``), each an outer ring with holes, plus an optional tendon part.
Outer rings run clockwise on screen (positive shoelace area with ``y``
down), holes anticlockwise.

Outlines live apart from the images, as in the thesis (section 2.2.5), one
small diffable file per muscle, written atomically after every edit with who
made it and when.

Undo is a pure difference model: an :class:`OutlineEdit` holds one slice's
outline before and after an edit, and :func:`apply_edit` applies or reverts
it; the GUI's undo command wraps the two.

The outline data and its file stay in one module (a little over 500 lines):
the undo model, the merge of concurrent saves and the file format change
together.
"""

from __future__ import annotations

import getpass
import re
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.geometry import ring_signed_area
from pipeline.io.atomic import atomic_write_json
from pipeline.io.validate import check_version, checked, finite_array, inside, load_json, show

#: How an outline came to be.
STATUSES = ("edited", "propagated", "interpolated", "truth", "imported")


def drop_collinear(ring: np.ndarray) -> np.ndarray:
    """Remove repeated and collinear vertices of a closed ring ``(N, 2)``.

    Traced rings have a vertex per pixel edge; straight runs need only their
    ends, which keeps the files small without changing the polygon.
    """
    ring = np.asarray(ring, float)
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    for _ in range(2):
        if len(ring) < 3:
            return ring
        prev = np.roll(ring, 1, axis=0)
        nxt = np.roll(ring, -1, axis=0)
        d1 = ring - prev
        d2 = nxt - ring
        cross = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        dot = (d1 * d2).sum(axis=1)
        keep = (np.abs(cross) > 1e-9) | (dot < 0)
        keep &= np.any(np.abs(d1) > 1e-12, axis=1)
        if keep.all():
            return ring
        ring = ring[keep]
    return ring


def _as_ring(points, what: str) -> np.ndarray:
    ring = np.array(points, dtype=float, copy=True)
    if ring.ndim != 2 or ring.shape[1] != 2:
        raise MuscleBenchError(f"{what}: expected an (N, 2) array of (x, y) pixel coordinates, got shape {ring.shape}")
    if len(ring) > 1 and np.array_equal(ring[0], ring[-1]):
        ring = ring[:-1]
    if len(ring) < 3:
        raise MuscleBenchError(f"{what}: a polygon needs at least 3 vertices, got {len(ring)}")
    if not np.all(np.isfinite(ring)):
        raise MuscleBenchError(f"{what}: expected finite coordinates, got NaN or infinity")
    ring.setflags(write=False)
    return ring


@dataclass(frozen=True, eq=False)
class Region:
    """One connected part of an outline: an outer ring and its holes.

    Attributes
    ----------
    outer : (N, 2) ndarray
        Vertices ``(x = col, y = row)`` in pixels, clockwise on screen.
    holes : list of (M, 2) ndarray
        Rings of excluded areas inside ``outer`` (a vessel, a septum, a bone).
    """

    outer: np.ndarray
    holes: list = field(default_factory=list)

    def __post_init__(self) -> None:
        outer = _as_ring(self.outer, "outline")
        if ring_signed_area(outer) < 0:
            outer = _readonly(outer[::-1])
        holes = []
        for i, h in enumerate(self.holes):
            ring = _as_ring(h, f"hole {i} of an outline")
            if ring_signed_area(ring) > 0:
                ring = _readonly(ring[::-1])
            holes.append(ring)
        object.__setattr__(self, "outer", outer)
        object.__setattr__(self, "holes", holes)

    @property
    def area_px(self) -> float:
        """Enclosed area in square pixels (outer minus holes)."""
        return ring_signed_area(self.outer) + sum(ring_signed_area(h) for h in self.holes)

    @property
    def n_points(self) -> int:
        return len(self.outer) + sum(len(h) for h in self.holes)

    @property
    def rings(self) -> list[np.ndarray]:
        return [self.outer, *self.holes]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Region):
            return NotImplemented
        return len(self.holes) == len(other.holes) and all(
            a.shape == b.shape and np.array_equal(a, b) for a, b in zip(self.rings, other.rings)
        )

    __hash__ = None  # type: ignore[assignment]


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class SliceOutline:
    """A muscle's outline on one slice.

    Attributes
    ----------
    regions : list of Region
        The muscle's cross-section (one or more parts).
    tendon : list of Region
        The tendon part, a sub-region of ``regions`` (may be empty).
    status : str
        ``"edited"`` (by a user), ``"propagated"``, ``"interpolated"``,
        ``"truth"`` (filled from a phantom's labels) or ``"imported"`` (traced
        from a label map made elsewhere).
    author, time : str
        Who made the last edit and when (ISO 8601, UTC).
    """

    regions: list
    tendon: list = field(default_factory=list)
    status: str = "edited"
    author: str = ""
    time: str = ""

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise MuscleBenchError(f"outline status must be one of {', '.join(STATUSES)}, got {self.status!r}")
        for name in ("regions", "tendon"):
            parts = list(getattr(self, name))
            for p in parts:
                if not isinstance(p, Region):
                    raise MuscleBenchError(f"outline {name} must be Region objects, got {type(p).__name__}")
            object.__setattr__(self, name, parts)

    @property
    def area_px(self) -> float:
        return sum(r.area_px for r in self.regions)

    @property
    def tendon_area_px(self) -> float:
        return sum(r.area_px for r in self.tendon)

    @property
    def n_points(self) -> int:
        return sum(r.n_points for r in self.regions)

    def stamped(self, status: str | None = None, author: str | None = None, time: str | None = None) -> "SliceOutline":
        """This outline with a new status, author and time (now by default)."""
        return replace(
            self,
            status=self.status if status is None else status,
            author=default_author() if author is None else author,
            time=now_stamp() if time is None else time,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SliceOutline):
            return NotImplemented
        return (
            self.status == other.status
            and self.author == other.author
            and self.time == other.time
            and len(self.regions) == len(other.regions)
            and len(self.tendon) == len(other.tendon)
            and all(a == b for a, b in zip(self.regions, other.regions))
            and all(a == b for a, b in zip(self.tendon, other.tendon))
        )

    __hash__ = None  # type: ignore[assignment]


@dataclass
class MuscleOutlines:
    """All outlines of one muscle, by slice index."""

    muscle: str
    slices: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_muscle_name(self.muscle)
        self.slices = {int(k): v for k, v in sorted(self.slices.items())}

    def with_slice(self, k: int, outline: SliceOutline | None) -> "MuscleOutlines":
        """A copy with slice ``k`` replaced (``None`` removes it)."""
        slices = dict(self.slices)
        if outline is None:
            slices.pop(int(k), None)
        else:
            slices[int(k)] = outline
        return MuscleOutlines(self.muscle, slices)

    @property
    def edited_slices(self) -> list[int]:
        return [k for k, s in self.slices.items() if s.status == "edited"]


def now_stamp() -> str:
    """The current time, ISO 8601 in UTC to the second."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


def default_author() -> str:
    """The login name of the user, or ``"unknown"``."""
    try:
        return getpass.getuser()
    except (KeyError, OSError):
        return "unknown"


# -- undo model -------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class OutlineEdit:
    """One undoable change of one slice's outline.

    ``before`` is ``None`` when the slice had no outline, ``after`` is
    ``None`` when the edit deleted it. ``label`` names the edit in the undo
    history ("rough outline", "cut", ...).
    """

    muscle: str
    slice: int
    before: SliceOutline | None
    after: SliceOutline | None
    label: str


def apply_edit(outlines: MuscleOutlines, edit: OutlineEdit, *, undo: bool = False) -> MuscleOutlines:
    """Apply ``edit`` to ``outlines`` (or revert it with ``undo=True``).

    Returns a new :class:`MuscleOutlines`; ``outlines`` is unchanged. Raises
    :class:`MuscleBenchError` when the edit belongs to another muscle or the
    slice no longer holds the state the edit starts from (a stale undo).
    """
    if edit.muscle != outlines.muscle:
        raise MuscleBenchError(f"edit {edit.label!r} is for muscle {edit.muscle!r}, not {outlines.muscle!r}")
    start, end = (edit.after, edit.before) if undo else (edit.before, edit.after)
    current = outlines.slices.get(int(edit.slice))
    if not ((current is None and start is None) or (current is not None and start is not None and current == start)):
        verb = "undo" if undo else "apply"
        raise MuscleBenchError(
            f"cannot {verb} {edit.label!r} on slice {edit.slice} of {edit.muscle}: the slice has changed since"
        )
    return outlines.with_slice(edit.slice, end)


# -- names ------------------------------------------------------------------
_BAD_NAME = re.compile(r"[/\\\x00-\x1f]")


def check_muscle_name(name: str) -> str:
    """Return ``name`` if it can name an outline file, else raise."""
    if not isinstance(name, str) or not name.strip() or _BAD_NAME.search(name) or name.strip().startswith("."):
        raise MuscleBenchError(f"muscle name must be a non-empty file name without slashes, got {name!r}")
    return name


# -- files --------------------------------------------------------------------
FORMAT_NAME = "musclebench-outlines"


FORMAT_VERSION = 1


#: Decimals of pixel coordinates on disk (a thousandth of a pixel).
COORD_DECIMALS = 3


def outlines_path(study, muscle: str) -> Path:
    """``outlines/<muscle>.json`` of ``study``."""
    return study.outlines_dir / f"{check_muscle_name(muscle)}.json"


def _ring_json(ring: np.ndarray) -> list:
    return np.round(ring, COORD_DECIMALS).tolist()


def _region_json(region: Region) -> dict:
    return {"outer": _ring_json(region.outer), "holes": [_ring_json(h) for h in region.holes]}


def outlines_to_json(outlines: MuscleOutlines) -> dict:
    """The JSON object of ``outlines`` (what :func:`save_outlines` writes)."""
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "muscle": outlines.muscle,
        "coordinates": "pixels, x = column, y = row, pixel centres on integers",
        "slices": {
            str(k): {
                "status": s.status,
                "author": s.author,
                "time": s.time,
                "regions": [_region_json(r) for r in s.regions],
                "tendon": [_region_json(r) for r in s.tendon],
            }
            for k, s in sorted(outlines.slices.items())
        },
    }


#: Most slices, regions per slice and vertices per ring an outlines file may hold.
MAX_OUTLINE_SLICES = 20_000
MAX_REGIONS = 1_000
MAX_RING_VERTICES = 1_000_000


def _ring_from_json(value, where: str, source) -> np.ndarray:
    if not isinstance(value, list) or len(value) > MAX_RING_VERTICES:
        raise FormatError(
            source, None, f"{where}: expected a list of at most {MAX_RING_VERTICES} [x, y] vertices, got {show(value)}"
        )
    return finite_array(source, value, shape=(None, 2), what=where)


def _region_from_json(obj, where: str, source) -> Region:
    if not isinstance(obj, dict) or "outer" not in obj:
        raise FormatError(source, None, f"{where}: expected an object with 'outer' and 'holes', got {show(obj)}")
    holes = checked(source, obj, "holes", list, default=[], where=f"{where} ")
    if len(holes) > MAX_REGIONS:
        raise FormatError(source, None, f"{where}: expected at most {MAX_REGIONS} holes, got {len(holes)}")
    try:
        return Region(
            _ring_from_json(obj["outer"], f"{where} outer", source),
            [_ring_from_json(h, f"{where} hole {i}", source) for i, h in enumerate(holes)],
        )
    except FormatError:
        raise
    except MuscleBenchError as exc:
        raise FormatError(source, None, f"{where}: {exc}") from None


def _regions(source, s: dict, key: str, where: str) -> list:
    if key == "tendon":
        parts = checked(source, s, key, list, default=[], where=f"{where} ")
    else:
        parts = checked(source, s, key, list, where=f"{where} ")
    if len(parts) > MAX_REGIONS:
        raise FormatError(source, None, f"{where} {key}: expected at most {MAX_REGIONS} regions, got {len(parts)}")
    label = "region" if key == "regions" else "tendon"
    return [_region_from_json(r, f"{where} {label} {i}", source) for i, r in enumerate(parts)]


def outlines_from_json(obj, *, source: str | Path = "outlines") -> MuscleOutlines:
    """Parse the JSON object written by :func:`outlines_to_json`.

    Every field is checked (:mod:`pipeline.io.validate`): the version, slice
    numbers, statuses, and each vertex finite and within
    :data:`~pipeline.io.validate.MAX_COORDINATE` pixels.
    """
    if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
        got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise FormatError(source, None, f"expected a {FORMAT_NAME} file, got format {show(got)}")
    check_version(source, obj, FORMAT_VERSION)
    muscle = checked(source, obj, "muscle", str)
    raw_slices = checked(source, obj, "slices", dict, default={})
    if len(raw_slices) > MAX_OUTLINE_SLICES:
        raise FormatError(source, None, f"expected at most {MAX_OUTLINE_SLICES} slices, got {len(raw_slices)}")
    slices = {}
    for key, s in raw_slices.items():
        if not re.fullmatch(r"\d{1,6}", str(key)):
            raise FormatError(source, None, f"slice key: expected a slice number, got {show(key)}")
        where = f"slice {key}"
        if not isinstance(s, dict):
            raise FormatError(source, None, f"{where}: expected an object, got {show(s)}")
        status = checked(source, s, "status", str, default="edited", where=f"{where} ")
        if status not in STATUSES:
            raise FormatError(
                source, None, f"{where} 'status': expected one of {', '.join(STATUSES)}, got {show(status)}"
            )
        slices[int(key)] = SliceOutline(
            regions=_regions(source, s, "regions", where),
            tendon=_regions(source, s, "tendon", where),
            status=status,
            author=checked(source, s, "author", str, default="", where=f"{where} "),
            time=checked(source, s, "time", str, default="", where=f"{where} "),
        )
    try:
        return MuscleOutlines(muscle, slices)
    except MuscleBenchError as exc:
        raise FormatError(source, None, str(exc)) from None


def load_outlines(study, muscle: str) -> MuscleOutlines:
    """Read ``outlines/<muscle>.json``; no file yet gives empty outlines."""
    path = outlines_path(study, muscle)
    if not path.exists() and not path.is_symlink():
        return MuscleOutlines(muscle, {})
    inside(study.root, path.relative_to(study.root).as_posix(), source=path, what="outlines file")
    outlines = outlines_from_json(load_json(path, what="outlines file"), source=path)
    if outlines.muscle != muscle:
        raise FormatError(path, None, f"expected outlines of {muscle!r}, got {outlines.muscle!r}")
    return outlines


def _write_outlines(study, outlines: MuscleOutlines) -> Path:
    return atomic_write_json(outlines_path(study, outlines.muscle), outlines_to_json(outlines), indent=None)


def changed_slices(base: MuscleOutlines, outlines: MuscleOutlines) -> dict[int, SliceOutline | None]:
    """The slices ``outlines`` changed from ``base``: new outline, or ``None`` for a removed one."""
    changes: dict[int, SliceOutline | None] = {}
    for k, s in outlines.slices.items():
        if base.slices.get(k) != s:
            changes[k] = s
    for k in base.slices:
        if k not in outlines.slices:
            changes[k] = None
    return changes


def update_outlines(study, muscle: str, change) -> MuscleOutlines:
    """Read-modify-write of ``outlines/<muscle>.json`` under the study's lock.

    ``change(current)`` gets the outlines on disk as they are now (another
    process may have saved since this one read them) and returns the new
    outlines, which are written atomically before the lock is released, so
    two edits never overwrite each other.
    """
    from pipeline.io.lock import check_writable, study_lock

    check_writable(study)
    with study_lock(study.root):
        current = load_outlines(study, muscle)
        result = change(current)
        if result.muscle != muscle:
            raise MuscleBenchError(f"outlines of {result.muscle!r} cannot be saved as {muscle!r}")
        _write_outlines(study, result)
    return result


def merge_outlines(study, outlines: MuscleOutlines, *, base: MuscleOutlines) -> MuscleOutlines:
    """Save the slices ``outlines`` changed from ``base`` onto the file as it
    is now, under the study's lock, and return the merged outlines.

    ``base`` is the state the work that made ``outlines`` started from (as
    read, or as held in memory); slices another process saved meanwhile are
    kept unless this work changed the same slice.
    """
    changes = changed_slices(base, outlines)

    def merge(current: MuscleOutlines) -> MuscleOutlines:
        slices = dict(current.slices)
        for k, s in changes.items():
            if s is None:
                slices.pop(k, None)
            else:
                slices[k] = s
        return MuscleOutlines(outlines.muscle, slices)

    return update_outlines(study, outlines.muscle, merge)


def save_outlines(study, outlines: MuscleOutlines, *, base: MuscleOutlines | None = None) -> Path:
    """Write ``outlines/<muscle>.json`` atomically under the study's lock.

    With ``base`` (the outlines as read before the work that made
    ``outlines``), only the slices changed since ``base`` are applied, to the
    file as it is now (:func:`merge_outlines`): work saved meanwhile by
    another process on other slices is kept. Without ``base`` the file is
    replaced whole.
    """
    if base is None:
        update_outlines(study, outlines.muscle, lambda current: outlines)
    else:
        merge_outlines(study, outlines, base=base)
    return outlines_path(study, outlines.muscle)


def commit_edit(study, outlines: MuscleOutlines, edit: OutlineEdit, *, undo: bool = False) -> MuscleOutlines:
    """Apply (or undo) ``edit`` to ``outlines`` and save at once.

    The edited slice is merged into the file as it is now under the study's
    lock (:func:`merge_outlines`), so another process's saves of other slices
    are kept, and returned with the edit.
    """
    return merge_outlines(study, apply_edit(outlines, edit, undo=undo), base=outlines)


def list_outlined_muscles(study) -> list[str]:
    """Names of the muscles that have an outlines file in ``study``."""
    return sorted(p.stem for p in study.outlines_dir.glob("*.json") if not p.name.startswith(".") and p.stem.strip())
