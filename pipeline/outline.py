"""Muscle outlines: polygons per slice, their storage, rasterising and tracing.

An outline of one muscle on one slice is a set of polygons in pixel
coordinates (``x`` = column, ``y`` = row, pixel ``(c, r)`` centred on
``(c, r)``), each an outer ring with holes, plus an optional tendon part
(SPEC section 3). Outlines live apart from the images, as in the thesis
(section 2.2.5), in ``outlines/<muscle>.json`` of the study, one small
diffable file per muscle, written atomically after every edit with who made
it and when.

Polygons traced from a mask run through the midpoints of the pixel edges
between accepted and rejected pixels (marching squares at level 0.5). A pixel
belongs to an outline when its centre lies inside an outer ring and outside
its holes, so :func:`rasterize` of :func:`outline_from_mask` gives back the
mask exactly, and the polygon's area is within half a pixel per border pixel
of the pixel count.

Outer rings run clockwise on screen (positive shoelace area with ``y``
down), holes anticlockwise.

Undo is a pure difference model: an :class:`OutlineEdit` holds one slice's
outline before and after an edit, and :func:`apply_edit` applies or reverts
it; the GUI's undo command wraps the two.
"""

from __future__ import annotations

import getpass
import json
import re
from dataclasses import dataclass, field, replace
from datetime import datetime, timezone
from pathlib import Path
from typing import Iterable, Sequence

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.fileio import atomic_write_json

FORMAT_NAME = "musclebench-outlines"
FORMAT_VERSION = 1

#: How an outline came to be.
STATUSES = ("edited", "propagated", "interpolated", "truth")

#: Decimals of pixel coordinates on disk (a thousandth of a pixel).
COORD_DECIMALS = 3


# -- polygons ---------------------------------------------------------------
def ring_signed_area(ring: np.ndarray) -> float:
    """Shoelace area of a closed ring ``(N, 2)``; positive when clockwise on screen."""
    x, y = ring[:, 0], ring[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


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
        ``"edited"`` (by a user), ``"propagated"``, ``"interpolated"`` or
        ``"truth"`` (filled from a phantom's labels).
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
            self.status == other.status and self.author == other.author and self.time == other.time
            and len(self.regions) == len(other.regions) and len(self.tendon) == len(other.tendon)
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


# -- storage ----------------------------------------------------------------
_BAD_NAME = re.compile(r"[/\\\x00-\x1f]")


def check_muscle_name(name: str) -> str:
    """Return ``name`` if it can name an outline file, else raise."""
    if not isinstance(name, str) or not name.strip() or _BAD_NAME.search(name) or name.strip().startswith("."):
        raise MuscleBenchError(f"muscle name must be a non-empty file name without slashes, got {name!r}")
    return name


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


def _region_from_json(obj, where: str) -> Region:
    if not isinstance(obj, dict) or "outer" not in obj:
        raise ValueError(f"{where}: expected an object with 'outer' and 'holes', got {str(obj)[:60]}")
    return Region(np.asarray(obj["outer"], float), [np.asarray(h, float) for h in obj.get("holes", [])])


def outlines_from_json(obj, *, source: str | Path = "outlines") -> MuscleOutlines:
    """Parse the JSON object written by :func:`outlines_to_json`."""
    if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
        got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
        raise FormatError(source, None, f"expected a {FORMAT_NAME} file, got format {got!r}")
    if int(obj.get("version", 0)) > FORMAT_VERSION:
        raise FormatError(source, None, f"expected version <= {FORMAT_VERSION}, got {obj.get('version')}")
    slices = {}
    try:
        for key, s in dict(obj.get("slices") or {}).items():
            if not re.fullmatch(r"\d+", str(key)):
                raise ValueError(f"slice key: expected a slice number, got {key!r}")
            where = f"slice {key}"
            slices[int(key)] = SliceOutline(
                regions=[_region_from_json(r, f"{where} region {i}") for i, r in enumerate(s["regions"])],
                tendon=[_region_from_json(r, f"{where} tendon {i}") for i, r in enumerate(s.get("tendon", []))],
                status=str(s.get("status", "edited")),
                author=str(s.get("author", "")),
                time=str(s.get("time", "")),
            )
        return MuscleOutlines(str(obj["muscle"]), slices)
    except (KeyError, TypeError, ValueError) as exc:
        raise FormatError(source, None, f"expected complete outlines, got a problem with {exc}") from None


def load_outlines(study, muscle: str) -> MuscleOutlines:
    """Read ``outlines/<muscle>.json``; no file yet gives empty outlines."""
    path = outlines_path(study, muscle)
    if not path.is_file():
        return MuscleOutlines(muscle, {})
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise FormatError(path, None, f"expected UTF-8 JSON, got {exc}") from None
    except json.JSONDecodeError as exc:
        raise FormatError(path, exc.lineno, f"expected JSON, got {exc.msg}") from None
    outlines = outlines_from_json(obj, source=path)
    if outlines.muscle != muscle:
        raise FormatError(path, None, f"expected outlines of {muscle!r}, got {outlines.muscle!r}")
    return outlines


def save_outlines(study, outlines: MuscleOutlines) -> Path:
    """Write ``outlines/<muscle>.json`` atomically (temporary file, then rename)."""
    return atomic_write_json(outlines_path(study, outlines.muscle), outlines_to_json(outlines), indent=None)


def commit_edit(study, outlines: MuscleOutlines, edit: OutlineEdit, *, undo: bool = False) -> MuscleOutlines:
    """Apply (or undo) ``edit`` and save at once: nothing the user did is lost."""
    result = apply_edit(outlines, edit, undo=undo)
    save_outlines(study, result)
    return result


def list_outlined_muscles(study) -> list[str]:
    """Names of the muscles that have an outlines file in ``study``."""
    return sorted(p.stem for p in study.outlines_dir.glob("*.json") if not p.name.startswith("."))


# -- rasterising ------------------------------------------------------------
def rasterize_rings(rings: Sequence[np.ndarray], shape: tuple[int, int]) -> np.ndarray:
    """Fill ``rings`` (even-odd) onto an ``(H, W)`` bool grid by pixel centre.

    A pixel is set when its centre is inside an odd number of rings. Scan
    lines are vectorised: every edge crossing of a pixel row toggles the
    pixels to its right, and a cumulative sum along the row resolves them.
    """
    h, w = int(shape[0]), int(shape[1])
    out = np.zeros((h, w), bool)
    rings = [np.asarray(r, float) for r in rings if len(r) >= 3]
    if not rings or h <= 0 or w <= 0:
        return out
    p0 = np.concatenate(rings)
    p1 = np.concatenate([np.roll(r, -1, axis=0) for r in rings])
    y0, y1 = p0[:, 1], p1[:, 1]
    lo = np.ceil(np.minimum(y0, y1))
    hi = np.ceil(np.maximum(y0, y1))
    lo = np.clip(lo, 0, h).astype(np.int64)
    hi = np.clip(hi, 0, h).astype(np.int64)
    counts = hi - lo
    keep = counts > 0
    if not keep.any():
        return out
    p0, p1, lo, counts = p0[keep], p1[keep], lo[keep], counts[keep]
    edge = np.repeat(np.arange(len(counts)), counts)
    starts = np.repeat(np.cumsum(counts) - counts, counts)
    rows = lo[edge] + (np.arange(edge.size) - starts)
    x0, ya, x1, yb = p0[edge, 0], p0[edge, 1], p1[edge, 0], p1[edge, 1]
    xs = x0 + (rows - ya) * (x1 - x0) / (yb - ya)
    cols = np.clip(np.floor(xs).astype(np.int64) + 1, 0, w)
    r0, r1 = int(rows.min()), int(rows.max()) + 1
    toggles = np.bincount((rows - r0) * (w + 1) + cols, minlength=(r1 - r0) * (w + 1))
    band = (np.cumsum(toggles.reshape(r1 - r0, w + 1), axis=1) & 1).astype(bool)
    out[r0:r1] = band[:, :w]
    return out


def rasterize_regions(regions: Iterable[Region], shape: tuple[int, int]) -> np.ndarray:
    """Union of ``regions`` (holes kept) on an ``(H, W)`` bool grid."""
    out = np.zeros((int(shape[0]), int(shape[1])), bool)
    for region in regions:
        out |= rasterize_rings(region.rings, shape)
    return out


def rasterize(slice_outline: SliceOutline, shape: tuple[int, int]) -> np.ndarray:
    """The filled outline (holes kept) as an ``(H, W)`` bool mask."""
    return rasterize_regions(slice_outline.regions, shape)


def rasterize_tendon(slice_outline: SliceOutline, shape: tuple[int, int]) -> np.ndarray:
    """The tendon part of the outline (inside the outline) as an ``(H, W)`` bool mask."""
    if not slice_outline.tendon:
        return np.zeros((int(shape[0]), int(shape[1])), bool)
    return rasterize_regions(slice_outline.tendon, shape) & rasterize(slice_outline, shape)


# -- tracing ----------------------------------------------------------------
def regions_from_mask(mask: np.ndarray) -> list[Region]:
    """Trace every 4-connected part of ``mask`` into :class:`Region` objects.

    Rings run through the midpoints of the pixel edges between set and unset
    pixels, so ``rasterize_regions(regions_from_mask(m), m.shape) == m``.
    """
    from skimage.measure import find_contours

    mask = np.asarray(mask, bool)
    if mask.ndim != 2:
        raise MuscleBenchError(f"a mask must be 2-D, got shape {mask.shape}")
    rows = np.flatnonzero(mask.any(axis=1))
    if rows.size == 0:
        return []
    cols = np.flatnonzero(mask.any(axis=0))
    r0, c0 = rows[0], cols[0]
    crop = mask[r0:rows[-1] + 1, c0:cols[-1] + 1]
    padded = np.pad(crop, 1).astype(np.float32)
    outers: list[np.ndarray] = []
    holes: list[np.ndarray] = []
    for contour in find_contours(padded, 0.5, fully_connected="low"):
        ring = drop_collinear(np.column_stack([contour[:, 1] + c0 - 1, contour[:, 0] + r0 - 1]))
        if len(ring) < 3:
            continue
        # find_contours keeps high values on the left of its (row, col) path;
        # swapped to (x, y), set pixels lie on the right: outer rings are
        # clockwise on screen (positive), holes anticlockwise (negative).
        (outers if ring_signed_area(ring) > 0 else holes).append(ring)
    if not holes:
        return [Region(o, []) for o in outers]
    areas = np.array([ring_signed_area(o) for o in outers])
    owned: list[list[np.ndarray]] = [[] for _ in outers]
    for hole in holes:
        probe = hole[0]
        containing = [i for i, o in enumerate(outers) if _point_in_ring(probe, o)]
        if containing:
            owned[min(containing, key=lambda i: areas[i])].append(hole)
    return [Region(o, hs) for o, hs in zip(outers, owned)]


def _point_in_ring(point: np.ndarray, ring: np.ndarray) -> bool:
    """Even-odd test of one point against a ring (points on edges count as inside for holes' vertices)."""
    x, y = float(point[0]), float(point[1])
    xa, ya = ring[:, 0], ring[:, 1]
    xb, yb = np.roll(xa, -1), np.roll(ya, -1)
    on_edge = (
        (np.abs((xb - xa) * (y - ya) - (yb - ya) * (x - xa)) < 1e-9)
        & (np.minimum(xa, xb) - 1e-9 <= x) & (x <= np.maximum(xa, xb) + 1e-9)
        & (np.minimum(ya, yb) - 1e-9 <= y) & (y <= np.maximum(ya, yb) + 1e-9)
    )
    if on_edge.any():
        return True
    crosses = (ya > y) != (yb > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xs = xa + (y - ya) * (xb - xa) / (yb - ya)
    return bool(np.count_nonzero(crosses & (x < xs)) % 2)


def outline_from_mask(
    mask: np.ndarray,
    *,
    tendon_mask: np.ndarray | None = None,
    status: str = "edited",
    author: str | None = None,
    time: str | None = None,
) -> SliceOutline:
    """Trace ``mask`` (and optionally its tendon part) into a :class:`SliceOutline`.

    ``author`` and ``time`` default to the current user and now.
    """
    mask = np.asarray(mask, bool)
    tendon = []
    if tendon_mask is not None:
        tendon_mask = np.asarray(tendon_mask, bool)
        if tendon_mask.shape != mask.shape:
            raise MuscleBenchError(f"tendon mask is {tendon_mask.shape}, the outline mask {mask.shape}")
        tendon = regions_from_mask(tendon_mask & mask)
    return SliceOutline(
        regions=regions_from_mask(mask),
        tendon=tendon,
        status=status,
        author=default_author() if author is None else author,
        time=now_stamp() if time is None else time,
    )


# -- stacks -----------------------------------------------------------------
def outline_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the muscle's filled outline on every slice of ``study``."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize(s, study.shape)
    return stack


def tendon_mask_stack(study, muscle: str) -> np.ndarray:
    """``(K, H, W)`` bool: the tendon part of the muscle's outline on every slice."""
    outlines = load_outlines(study, muscle)
    stack = np.zeros((study.n_slices, *study.shape), bool)
    for k, s in outlines.slices.items():
        if 0 <= k < study.n_slices:
            stack[k] = rasterize_tendon(s, study.shape)
    return stack
