"""The thesis' ``.points`` format: one muscle as planes perpendicular to its
line of action.

This module holds the data model, its reader (:func:`read_points`,
:func:`read_library`, :func:`parse_points`) and writer (:func:`write_points`,
:func:`write_library`, :func:`format_points`). The reader names the file and
line of anything it rejects; the writer writes the format's layout exactly, with
6 decimals, atomically. The data model, reader and writer stay in one module
(a little over 500 lines) because each is the other's specification: a
change to the format is made in all three at once.
"""

from __future__ import annotations

import math
import re
from array import array
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, overload

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.atomic import atomic_write_text
from pipeline.io.validate import MAX_COORDINATE, MAX_POINTS_BYTES, MAX_POINTS_PER_PLANE, decode_text, read_bytes


@dataclass
class Plane:
    """One measured cross-section of a muscle.

    Attributes
    ----------
    points : (N, 3) ndarray
        Where the slicing plane crosses the mesh, in mm, N >= 3. A closing
        point equal to the first is kept as read.
    offset : (3,) ndarray
        The mean of the points (as written; readers must not rely on it).
    matrix : (4, 4) ndarray
        The slicing plane's transform, row-vector convention of SGI GL: rows
        0 and 1 span the plane, row 2 is its normal, all scaled by the plane
        widget's size; last row and column are 0 0 0 1.
    centroid : (3,) ndarray
        Area-weighted centroid of the slice's tessellation: a point on the
        line of action. The model uses this, not the offset.
    tendon : float
        Fraction of the cross-section that is tendon, 0 (muscle) to 1.
    """

    points: np.ndarray
    offset: np.ndarray
    matrix: np.ndarray
    centroid: np.ndarray
    tendon: float = 0.0

    @property
    def normal(self) -> np.ndarray:
        """The unit normal of the plane (row 2 of ``matrix``)."""
        n = np.asarray(self.matrix, float)[2, :3]
        return n / np.linalg.norm(n)


@dataclass
class PointsMuscle:
    """A muscle as read from or written to a ``.points`` file.

    Planes run from origin (index 0) to insertion (last).
    """

    name: str
    planes: list[Plane] = field(default_factory=list)

    @property
    def centroids(self) -> np.ndarray:
        """(P, 3) centroids of the planes, origin to insertion."""
        return np.array([p.centroid for p in self.planes], float).reshape(-1, 3)

    @property
    def length_mm(self) -> float:
        """Length of the line of action: the polyline through the centroids."""
        c = self.centroids
        return float(np.linalg.norm(np.diff(c, axis=0), axis=1).sum()) if len(c) > 1 else 0.0


# ---------------------------------------------------------------------------
# Measures


def polygon_area_mm2(points: np.ndarray) -> float:
    """Area of a planar polygon given as an ordered loop of 3D points.

    Uses Newell's vector area (half the sum of the cross products of
    consecutive vertices), whose length is the polygon's area in its own
    plane whatever the plane's orientation. A closing point equal to the
    first adds nothing, so loops read from a file can be passed as they are.

    Parameters
    ----------
    points : (N, 3) array_like
        The loop's vertices in order, N >= 3, in mm.

    Returns
    -------
    float
        The area in mm^2.
    """
    p = np.asarray(points, float)
    if p.ndim != 2 or p.shape[1] != 3 or len(p) < 3:
        raise MuscleBenchError(f"polygon area: expected (N>=3, 3) points, got shape {p.shape}")
    rel = p - p.mean(axis=0)
    vector_area = 0.5 * np.cross(rel, np.roll(rel, -1, axis=0)).sum(axis=0)
    return float(np.linalg.norm(vector_area))


def crossing_planes(muscle: PointsMuscle) -> list[tuple[int, int]]:
    """Consecutive planes that cross each other inside the muscle.

    Each plane's normal is taken towards the next plane's centroid; planes
    ``i`` and ``i + 1`` cross when a point of ``i + 1`` is not ahead of plane
    ``i`` or a point of ``i`` is not behind plane ``i + 1``. The solid
    between such planes folds over, so its volume and any model built on it
    are wrong there.

    Returns
    -------
    list of (int, int)
        The crossing pairs, origin first.
    """
    pairs = []
    planes = muscle.planes
    for i in range(len(planes) - 1):
        a, b = planes[i], planes[i + 1]
        ca, cb = np.asarray(a.centroid, float), np.asarray(b.centroid, float)
        na, nb = a.normal, b.normal
        if na @ (cb - ca) < 0:
            na = -na
        if nb @ (cb - ca) < 0:
            nb = -nb
        ahead = (np.asarray(b.points, float) - ca) @ na
        behind = (np.asarray(a.points, float) - cb) @ nb
        if ahead.min() <= 0.0 or behind.max() >= 0.0:
            pairs.append((i, i + 1))
    return pairs


# ---------------------------------------------------------------------------
# Reader

_KEYWORDS = ("numplanes", "tendon", "offset", "matrix", "centroid", "points")
_FLOAT_RE = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?", re.ASCII)
_INT_RE = re.compile(r"\+?\d+", re.ASCII)
_TOKEN_RE = re.compile(r"\S+")
#: Where a run of numbers ends: any letter but the exponent's ``e`` (every keyword starts with one).
_LETTER_RE = re.compile(r"[A-DF-Za-df-z]")
_NUMBERS_RE = re.compile(
    r"(?:[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)(?: [+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)*", re.ASCII
)
_NON_FINITE = {"nan", "+nan", "-nan", "inf", "+inf", "-inf", "infinity", "+infinity", "-infinity"}
#: Two points closer than this (mm) count as the same (a loop's closing point).
_CLOSING_TOL_MM = 1e-6
#: The smallest cross-section a plane may enclose: a plane below it is refused
#: (identical or collinear points) instead of giving NaN downstream.
MIN_PLANE_AREA_MM2 = 1e-6


class _Tokens:
    """Whitespace-separated tokens of a ``.points`` file with their line
    numbers, found one at a time so the file is never held as a token list."""

    def __init__(self, path: str, text: str):
        self.path = path
        self._text = text
        self._matches = _TOKEN_RE.finditer(text)
        self._line = 1
        self._pos = 0
        self.last_line = 1
        self._ahead = self._scan()

    def _scan(self) -> tuple[str, int] | None:
        m = next(self._matches, None)
        if m is None:
            self.last_line = self._line
            return None
        self._line += self._text.count("\n", self._pos, m.start())
        self._pos = m.start()
        self.last_line = self._line
        return m.group(), self._line

    def peek(self) -> tuple[str, int] | None:
        return self._ahead

    def number_block(self, count: int) -> np.ndarray | None:
        """The next ``count`` tokens as floats, read in one pass when they are
        exactly ``count`` well-formed finite numbers within bounds followed by
        a keyword or the end; else ``None`` with nothing consumed (the caller
        reads them one by one to name the bad one)."""
        if self._ahead is None:
            return None
        start = self._pos
        found = _LETTER_RE.search(self._text, start)
        end = found.start() if found else len(self._text)
        if end < len(self._text) and not self._text[end - 1].isspace():
            return None
        chunk = self._text[start:end]
        parts = chunk.split()
        if len(parts) != count or not _NUMBERS_RE.fullmatch(" ".join(parts)):
            return None
        values = np.array(parts, dtype=float)
        if not np.all(np.abs(values) <= MAX_COORDINATE):
            return None
        line = self._line + chunk.count("\n")
        self._matches = _TOKEN_RE.finditer(self._text, end)
        self._pos, self._line = end, line
        self._ahead = self._scan()
        return values

    def next(self) -> tuple[str, int] | None:
        item = self._ahead
        if item is not None:
            self._ahead = self._scan()
        return item

    def error(self, item: tuple[str, int] | None, expected: str) -> FormatError:
        if item is None:
            return FormatError(self.path, self.last_line, f"expected {expected}, got end of file")
        return FormatError(self.path, item[1], f"expected {expected}, got {_show(item[0])}")


def _show(token: str) -> str:
    """A token quoted for an error message, shortened if it is long."""
    return repr(token if len(token) <= 40 else token[:37] + "...")


def _is_keyword(token: str) -> bool:
    return token.lower() in _KEYWORDS


def _is_number(token: str) -> bool:
    return _FLOAT_RE.fullmatch(token) is not None or token.lower() in _NON_FINITE


def _number(tokens: _Tokens, item: tuple[str, int] | None, what: str) -> float:
    """The finite float of ``item`` or a FormatError naming ``what`` was expected."""
    if item is None or _FLOAT_RE.fullmatch(item[0]) is None:
        if item is not None and item[0].lower() in _NON_FINITE:
            raise tokens.error(item, f"a finite number for {what}")
        raise tokens.error(item, f"a number for {what}")
    value = float(item[0])
    if not math.isfinite(value):
        raise tokens.error(item, f"a finite number for {what}")
    if abs(value) > MAX_COORDINATE:
        raise tokens.error(item, f"a number within +-{MAX_COORDINATE:g} for {what}")
    return value


def _numbers(tokens: _Tokens, count: int, section: str, line: int) -> np.ndarray:
    """Exactly ``count`` numbers following the keyword ``section`` (on ``line``)."""
    values = np.empty(count)
    for i in range(count):
        item = tokens.next()
        values[i] = _number(tokens, item, f"'{section}' (line {line}, {count} numbers, this is number {i + 1})")
    return values


@overload
def _keyword(
    tokens: _Tokens, expected: tuple[str, ...], *, allow_end: Literal[False] = False, names: str | None = None
) -> tuple[str, int]: ...


@overload
def _keyword(
    tokens: _Tokens, expected: tuple[str, ...], *, allow_end: bool, names: str | None = None
) -> tuple[str, int] | None: ...


def _keyword(
    tokens: _Tokens, expected: tuple[str, ...], *, allow_end: bool = False, names: str | None = None
) -> tuple[str, int] | None:
    """Consume the next token, which must be one of ``expected`` keywords
    (``names`` overrides how the error message lists them)."""
    item = tokens.peek()
    if names is None:
        names = " or ".join(f"'{k}'" for k in expected) + (" or end of file" if allow_end else "")
    if item is None:
        if allow_end:
            return None
        raise tokens.error(item, names)
    if item[0].lower() not in expected:
        raise tokens.error(item, names)
    tokens.next()
    return item[0].lower(), item[1]


def _count(tokens: _Tokens, keyword: str, line: int) -> int:
    item = tokens.next()
    if item is None or _INT_RE.fullmatch(item[0]) is None:
        raise tokens.error(item, f"a whole number after '{keyword}' (line {line})")
    return int(item[0])


def _read_plane(tokens: _Tokens, first: tuple[str, int]) -> Plane:
    """One plane, from its first keyword (``tendon`` or ``offset``, consumed)."""
    keyword, line = first
    tendon = 0.0
    if keyword == "tendon":
        item = tokens.next()
        tendon = _number(tokens, item, f"'tendon' (line {line})")
        if not 0.0 <= tendon <= 1.0:
            raise tokens.error(item, f"a tendon value between 0 and 1 after 'tendon' (line {line})")
        keyword, line = _keyword(tokens, ("offset",))
    offset = _numbers(tokens, 3, keyword, line)
    _, line = _keyword(tokens, ("matrix",))
    matrix = _numbers(tokens, 16, "matrix", line).reshape(4, 4)
    if not np.any(matrix[2, :3]):
        raise FormatError(tokens.path, line, "expected a plane normal in row 3 of 'matrix', got a zero row")
    _, line = _keyword(tokens, ("centroid",))
    centroid = _numbers(tokens, 3, "centroid", line)
    _, line = _keyword(tokens, ("points",))
    n = _count(tokens, "points", line)
    if n > MAX_POINTS_PER_PLANE:
        raise FormatError(
            tokens.path, line, f"expected at most {MAX_POINTS_PER_PLANE} points in a plane, got 'points {n}'"
        )
    block = tokens.number_block(3 * n)
    if block is not None:
        return _plane(tokens, line, block.reshape(n, 3), offset, matrix, centroid, tendon)
    coords = array("d")
    while (item := tokens.peek()) is not None and not _is_keyword(item[0]) and len(coords) < 3 * n:
        coords.append(_number(tokens, tokens.next(), f"the {n} points of 'points {n}' (line {line})"))
    if len(coords) < 3 * n:
        raise tokens.error(
            tokens.peek(),
            f"{3 * n} numbers ({n} rows of x y z) after 'points {n}' (line {line}), only {len(coords)} numbers before",
        )
    item = tokens.peek()
    if item is not None and _is_number(item[0]):
        raise tokens.error(item, f"{n} rows of x y z as 'points {n}' (line {line}) says, or the next plane")
    return _plane(tokens, line, np.frombuffer(coords, float).reshape(n, 3).copy(), offset, matrix, centroid, tendon)


def _plane(tokens: _Tokens, line: int, points: np.ndarray, offset, matrix, centroid, tendon: float) -> Plane:
    """The plane of ``points`` (read after 'points' on ``line``), refused when degenerate."""
    n = len(points)
    # a few points may repeat (a closing point); many points are degenerate only with no area (below)
    distinct = len(np.unique(np.round(points / _CLOSING_TOL_MM), axis=0)) if n <= 64 else n
    if distinct < 3:
        raise FormatError(tokens.path, line, f"expected at least 3 distinct points after 'points', got {distinct}")
    area = polygon_area_mm2(points)
    if not area >= MIN_PLANE_AREA_MM2:
        raise FormatError(
            tokens.path,
            line,
            f"expected points enclosing an area of at least {MIN_PLANE_AREA_MM2:g} mm^2, got {area:.3g} mm^2 "
            "(the points are identical or in a line)",
        )
    return Plane(points=points, offset=offset, matrix=matrix, centroid=centroid, tendon=tendon)


def _parse(path: str, text: str) -> list[Plane]:
    tokens = _Tokens(path, text)
    declared: tuple[int, int] | None = None
    first = tokens.peek()
    if first is not None and first[0].lower() == "numplanes":
        tokens.next()
        declared = (_count(tokens, "numplanes", first[1]), first[1])
        if declared[0] < 1:
            raise FormatError(path, first[1], f"expected at least 1 plane after 'numplanes', got {declared[0]}")
    planes: list[Plane] = []
    item: tuple[str, int] | None = _keyword(
        tokens, ("tendon", "offset"), names=None if declared else "'numplanes', 'tendon' or 'offset'"
    )
    while item is not None:
        planes.append(_read_plane(tokens, item))
        item = _keyword(tokens, ("tendon", "offset"), allow_end=True)
    if declared is not None and declared[0] != len(planes):
        raise FormatError(
            path, declared[1], f"expected {declared[0]} planes as 'numplanes {declared[0]}' says, got {len(planes)}"
        )
    return planes


def parse_points(text: str, *, name: str = "muscle", path: str | Path = "<text>") -> PointsMuscle:
    """Parse the text of a ``.points`` file.

    Parameters
    ----------
    text : str
        The file's content. Numbers may sit on the keyword's line or on the
        following lines, with any whitespace; CRLF line ends are accepted.
    name : str, keyword-only
        The muscle's name (a file's stem when read from disk).
    path : str or Path, keyword-only
        Shown in error messages.

    Returns
    -------
    PointsMuscle

    Raises
    ------
    FormatError
        ``PATH:LINE: expected ..., got ...`` for a count that does not match,
        a non-number, NaN or infinity, fewer than 3 points, a missing or
        unknown section, a truncated file or a tendon value outside [0, 1].
    """
    return PointsMuscle(name=name, planes=_parse(str(path), text.removeprefix("\ufeff")))


def read_points(path: str | Path) -> PointsMuscle:
    """Read one ``.points`` file; the muscle is named after the file's stem.

    ``teres minor.points`` gives the muscle ``"teres minor"``. See
    :func:`parse_points` for what is accepted and rejected.

    Raises
    ------
    FormatError
        When the file cannot be read, is not a regular file, is larger than
        :data:`~pipeline.io.validate.MAX_POINTS_BYTES`, is not UTF-8 text (a
        byte-order mark is allowed), or breaks the format.
    """
    path = Path(path)
    text = decode_text(path, read_bytes(path, limit=MAX_POINTS_BYTES, what=".points file"))
    return parse_points(text, name=path.stem, path=path)


def read_library(path: str | Path) -> tuple[list[PointsMuscle], list[FormatError]]:
    """Read a ``.points`` file or every ``.points`` file of a folder.

    Broken files do not stop the others: they come back as errors, so a
    library with one bad muscle still loads the rest.

    Parameters
    ----------
    path : str or Path
        A ``.points`` file, or a folder whose ``*.points`` files are read in
        name order.

    Returns
    -------
    muscles : list of PointsMuscle
        The files that loaded.
    errors : list of FormatError
        One per file that did not.

    Raises
    ------
    MuscleBenchError
        When ``path`` does not exist.
    """
    path = Path(path)
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() == ".points" and p.is_file())
    elif path.exists():
        files = [path]
    else:
        raise MuscleBenchError(f"{path}: expected a .points file or a folder of them, got no such path")
    muscles: list[PointsMuscle] = []
    errors: list[FormatError] = []
    for file in files:
        try:
            muscles.append(read_points(file))
        except FormatError as exc:
            errors.append(exc)
    return muscles, errors


# ---------------------------------------------------------------------------
# Writer


def _row(values: np.ndarray) -> str:
    """Numbers as ``%12.6f`` columns; ``-0.000000`` is written as ``0.000000``."""
    return " ".join(f"{v:12.6f}" for v in np.round(np.asarray(values, float), 6) + 0.0)


def _check_plane(muscle: str, index: int, plane: Plane) -> None:
    where = f"muscle {muscle!r}, plane {index}"
    shapes = {"points": (None, 3), "offset": (3,), "matrix": (4, 4), "centroid": (3,)}
    for attr, shape in shapes.items():
        value = np.asarray(getattr(plane, attr), float)
        if value.ndim != len(shape) or any(s is not None and s != v for s, v in zip(shape, value.shape)):
            raise MuscleBenchError(f"{where}: expected {attr} of shape {shape}, got {value.shape}")
        if not np.all(np.isfinite(value)):
            raise MuscleBenchError(f"{where}: expected finite {attr}, got NaN or infinity")
    if len(plane.points) < 3:
        raise MuscleBenchError(f"{where}: expected at least 3 points, got {len(plane.points)}")
    if len(plane.points) > MAX_POINTS_PER_PLANE:
        raise MuscleBenchError(f"{where}: expected at most {MAX_POINTS_PER_PLANE} points, got {len(plane.points)}")
    for attr in ("points", "offset", "matrix", "centroid"):
        if np.abs(np.asarray(getattr(plane, attr), float)).max() > MAX_COORDINATE:
            raise MuscleBenchError(f"{where}: expected {attr} within +-{MAX_COORDINATE:g}, got a larger number")
    if not (math.isfinite(plane.tendon) and 0.0 <= plane.tendon <= 1.0):
        raise MuscleBenchError(f"{where}: expected a tendon value between 0 and 1, got {plane.tendon}")


def format_points(muscle: PointsMuscle) -> str:
    """The text of ``muscle``'s ``.points`` file, in the format's exact layout.

    ``numplanes`` first, then per plane ``tendon`` (always written), ``offset``,
    ``matrix`` (4 rows), ``centroid`` and ``points N`` with one ``x y z`` row
    per point, every number with 6 decimals in 12-character columns.

    Raises
    ------
    MuscleBenchError
        For a muscle without planes, wrong shapes, NaN, fewer than 3 points
        or a tendon value outside [0, 1].
    """
    if not muscle.planes:
        raise MuscleBenchError(f"muscle {muscle.name!r}: expected at least 1 plane to write, got none")
    lines = [f"numplanes {len(muscle.planes)}"]
    for index, plane in enumerate(muscle.planes):
        _check_plane(muscle.name, index, plane)
        lines.append(f"tendon {float(plane.tendon):.6f}")
        lines += ["offset", _row(plane.offset), "matrix"]
        lines += [_row(r) for r in np.asarray(plane.matrix, float)]
        lines += ["centroid", _row(plane.centroid), f"points {len(plane.points)}"]
        lines += [_row(p) for p in np.asarray(plane.points, float)]
    return "\n".join(lines) + "\n"


def write_points(path: str | Path, muscle: PointsMuscle) -> Path:
    """Write ``muscle`` to ``path`` atomically (temporary file, then rename).

    See :func:`format_points` for the layout. Returns the path written.
    """
    return atomic_write_text(path, format_points(muscle))


def save_study_points(study, muscle: PointsMuscle) -> Path:
    """Write ``muscle`` to ``points/<name>.points`` of ``study`` under the
    study's write lock; a study opened read-only is refused."""
    from pipeline.io.lock import check_writable, study_lock
    from pipeline.io.outlines import check_muscle_name

    check_writable(study)
    with study_lock(study.root):
        return write_points(study.points_dir / f"{check_muscle_name(muscle.name)}.points", muscle)


def write_library(folder: str | Path, muscles: list[PointsMuscle]) -> list[Path]:
    """Write each muscle to ``folder/<name>.points`` atomically.

    Every muscle is formatted (and checked) before any file is written, so a
    bad muscle leaves the folder as it was.

    Raises
    ------
    MuscleBenchError
        For a name that cannot be a file name, two muscles with one name, or a
        muscle :func:`format_points` rejects.
    """
    folder = Path(folder)
    texts: dict[str, str] = {}
    for muscle in muscles:
        name = muscle.name
        if not name or name.strip() != name or any(c in name for c in "/\\\0") or name in (".", ".."):
            raise MuscleBenchError(f"expected a muscle name usable as a file name, got {name!r}")
        if name.lower() in (n.lower() for n in texts):
            raise MuscleBenchError(f"expected one muscle per name, got {name!r} twice")
        texts[name] = format_points(muscle)
    folder.mkdir(parents=True, exist_ok=True)
    return [atomic_write_text(folder / f"{name}.points", text) for name, text in texts.items()]
