"""One gate for every file MuscleBench reads: bounded reads, checked JSON,
checked fields, paths kept inside the study and bounded array archives.

Every reader goes through these functions, so a file is refused with a
:class:`~pipeline.errors.FormatError` naming the file, the field or line and
the value, before any work or allocation depends on it:

- :func:`read_bytes` reads regular files only (a FIFO, a device or a folder
  is refused without blocking) and at most ``limit`` bytes;
- :func:`load_json` adds UTF-8 (a byte-order mark allowed), a nesting depth
  bound checked before parsing, and finite numbers only;
- :func:`checked` checks one field's type and range;
- :func:`inside` resolves a path of a study inside the study's folder or
  refuses it, saying the same whether or not the outside path exists;
- :func:`load_npz_arrays` checks each array's header (shape, dtype) before
  its data is inflated.

The limits below are the stated bounds of what a study may hold.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
import zipfile
from pathlib import Path, PurePosixPath
from typing import Any

import numpy as np

from pipeline.errors import FormatError

#: Largest slice image, in pixels, decoded (a 2048 x 1216 Visible Human frame is 2.5 M).
MAX_IMAGE_PIXELS = 64 * 1024 * 1024
#: Most slices in one study.
MAX_SLICES = 20_000
#: Largest JSON file read (study.json, outlines, phantom truth).
MAX_JSON_BYTES = 256 * 1024 * 1024
#: Deepest nesting of JSON arrays and objects (an outline needs 6).
MAX_JSON_DEPTH = 32
#: Largest ``.points`` file read.
MAX_POINTS_BYTES = 256 * 1024 * 1024
#: Most points in one plane of a ``.points`` file (the real muscles' planes hold
#: under 500; the model's simplicity test of a plane grows with the square).
MAX_POINTS_PER_PLANE = 2048
#: Largest coordinate, in mm or pixels, accepted anywhere (a kilometre).
MAX_COORDINATE = 1e6
#: The largest mesh file read (``.vtp``, ``.stl``, ...), in bytes.
MAX_MESH_BYTES = 1024 * 1024 * 1024
#: The largest label-map file read (NRRD, NIfTI), in bytes, and the most voxels it may hold.
MAX_LABEL_MAP_BYTES = 8 * 1024 * 1024 * 1024
MAX_LABEL_VOXELS = 4_000_000_000

_KINDS = {
    stat.S_IFDIR: "a folder",
    stat.S_IFIFO: "a FIFO",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def show(value: Any, width: int = 60) -> str:
    """``repr(value)`` cut to ``width`` characters for an error message."""
    text = repr(value)
    return text if len(text) <= width else text[: width - 3] + "..."


def open_regular(path: str | Path, *, what: str = "file", limit: int | None = None):
    """Open the regular file ``path`` for binary reading.

    Opened without blocking and checked with ``fstat`` on the open file, so a
    FIFO, a device (a link to ``/dev/zero``) or a folder is refused at once,
    as is a file larger than ``limit`` bytes.

    Raises
    ------
    FormatError
        Missing, unreadable, not a regular file, or too large.
    """
    path = Path(path)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise FormatError(path, None, f"no such {what}") from None
    except OSError as exc:
        raise FormatError(path, None, f"expected a readable {what}, got {exc.strerror or exc}") from None
    st = os.fstat(fd)
    problem = None
    if not stat.S_ISREG(st.st_mode):
        problem = f"expected a regular {what}, got {_KINDS.get(stat.S_IFMT(st.st_mode), 'not a regular file')}"
    elif limit is not None and st.st_size > limit:
        problem = f"expected a {what} of at most {limit} bytes, got {st.st_size} bytes"
    if problem:
        os.close(fd)
        raise FormatError(path, None, problem)
    return os.fdopen(fd, "rb")


def check_file(path: str | Path, *, limit: int, what: str = "file") -> Path:
    """``path``, once it is known to be a regular file of at most ``limit``
    bytes (see :func:`open_regular`): the gate for readers that take a file
    name (VTK, pynrrd, nibabel)."""
    with open_regular(path, what=what, limit=limit):
        pass
    return Path(path)


def read_bytes(path: str | Path, *, limit: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them
    (see :func:`open_regular`); a file still growing past ``limit`` is refused."""
    with open_regular(path, what=what, limit=limit) as fh:
        try:
            data = fh.read(limit + 1)
        except OSError as exc:
            raise FormatError(path, None, f"expected a readable {what}, got {exc.strerror or exc}") from None
    if len(data) > limit:
        raise FormatError(path, None, f"expected a {what} of at most {limit} bytes, got more (still growing)")
    return data


def decode_text(path: str | Path, data: bytes) -> str:
    """``data`` as UTF-8 text (a leading byte-order mark dropped), or a
    FormatError naming the line of the first bad byte."""
    if data.startswith(b"\xef\xbb\xbf"):
        data = data[3:]
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise FormatError(path, line, f"expected UTF-8 text, got byte 0x{data[exc.start]:02x}") from None


_JSON_STRING = re.compile(rb'"(?:[^"\\]|\\.)*"', re.DOTALL)


def json_depth(data: bytes) -> int:
    """The deepest nesting of arrays and objects in JSON ``data`` (strings skipped)."""
    b = np.frombuffer(_JSON_STRING.sub(b'""', data), np.uint8)
    step = np.isin(b, (ord("["), ord("{"))).astype(np.int32) - np.isin(b, (ord("]"), ord("}")))
    return int(np.cumsum(step).max(initial=0))


class _NotFinite(ValueError):
    pass


def _finite_float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _NotFinite(text)
    return value


def _bounded_int(text: str) -> int | float:
    if len(text.lstrip("-")) > 18:
        return _finite_float(text)
    return int(text)


def _refuse_constant(text: str) -> None:
    raise _NotFinite(text)


def load_json(path: str | Path, *, limit: int = MAX_JSON_BYTES, what: str = "JSON file") -> Any:
    """Parse the JSON file ``path`` within the stated bounds.

    Refuses a file over ``limit`` bytes, nesting deeper than
    :data:`MAX_JSON_DEPTH` (checked before parsing), text that is not UTF-8,
    and ``NaN``, ``Infinity`` or numbers beyond the float range.
    """
    data = read_bytes(path, limit=limit, what=what)
    depth = json_depth(data)
    if depth > MAX_JSON_DEPTH:
        raise FormatError(path, None, f"expected JSON nested at most {MAX_JSON_DEPTH} deep, got {depth} levels")
    text = decode_text(path, data)
    try:
        return json.loads(text, parse_float=_finite_float, parse_int=_bounded_int, parse_constant=_refuse_constant)
    except _NotFinite as exc:
        raise FormatError(path, None, f"expected finite numbers, got {show(str(exc))}") from None
    except json.JSONDecodeError as exc:
        raise FormatError(path, exc.lineno, f"expected JSON, got {exc.msg}") from None


_REQUIRED = object()


def checked(
    path: str | Path,
    obj: dict,
    key: str,
    kind: type | tuple[type, ...],
    *,
    default: Any = _REQUIRED,
    lo: float | None = None,
    hi: float | None = None,
    where: str = "",
) -> Any:
    """``obj[key]`` checked to be of ``kind`` and, for numbers, finite and
    within ``[lo, hi]``; ``default`` when missing or ``null`` (if given).

    ``int`` takes whole numbers only, ``float`` any finite number (an int is
    converted); ``bool`` is never taken for a number.
    """
    label = f"{where}{key!r}"
    if not isinstance(obj, dict):
        raise FormatError(path, None, f"expected an object holding {label}, got {show(obj)}")
    value = obj.get(key)
    if value is None:
        if default is _REQUIRED:
            raise FormatError(path, None, f"field {label}: expected a value, got none")
        return default
    kinds = kind if isinstance(kind, tuple) else (kind,)
    expected = " or ".join(_KIND_NAMES.get(k, k.__name__) for k in kinds)
    numeric = float in kinds or int in kinds
    if numeric and lo is not None and hi is not None:
        expected += f" from {lo:g} to {hi:g}"
    if isinstance(value, bool) and bool not in kinds:
        ok = False
    elif float in kinds and isinstance(value, int):
        value, ok = float(value), True
    else:
        ok = isinstance(value, kinds)
    if ok and numeric and isinstance(value, (int, float)) and not isinstance(value, bool):
        ok = math.isfinite(value) and (lo is None or value >= lo) and (hi is None or value <= hi)
    if not ok:
        raise FormatError(path, None, f"field {label}: expected {expected}, got {show(value)}")
    return value


_KIND_NAMES = {int: "a whole number", float: "a number", str: "a string", bool: "true or false", list: "a list"}
_KIND_NAMES[dict] = "an object"


def check_version(path: str | Path, obj: dict, current: int) -> int:
    """The file's ``version`` (a whole number 1..``current``), else FormatError."""
    version = obj.get("version", 1) if isinstance(obj, dict) else None
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise FormatError(
            path, None, f"field 'version': expected a whole number from 1 to {current}, got {show(version)}"
        )
    if version > current:
        raise FormatError(
            path, None, f"expected format version <= {current}, got {version} (made by a newer MuscleBench)"
        )
    return version


def finite_array(path: str | Path, value: Any, *, shape: tuple, what: str, bound: float = MAX_COORDINATE) -> np.ndarray:
    """``value`` as a float array of ``shape`` (``None`` = any length) with
    every number finite and within ``bound``, else FormatError."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise FormatError(path, None, f"{what}: expected numbers, got {show(value)}") from None
    if a.ndim != len(shape) or any(s is not None and s != n for s, n in zip(shape, a.shape)):
        raise FormatError(path, None, f"{what}: expected shape {shape}, got {a.shape} ({show(value)})")
    if not np.all(np.isfinite(a)) or (a.size and np.abs(a).max() > bound):
        bad = float(a[~np.isfinite(a) | (np.abs(a) > bound)].flat[0])
        raise FormatError(path, None, f"{what}: expected finite numbers within +-{bound:g}, got {bad!r}")
    return a


# -- containment -------------------------------------------------------------
def inside(root: str | Path, relative: Any, *, source: str | Path, what: str) -> Path:
    """The path ``relative`` of a study resolved inside its folder ``root``.

    One rule for every path a study holds: a relative path without ``..``
    whose real location (symbolic links followed) lies inside ``root``. The
    refusal reads the same whether or not the outside path exists.

    Raises
    ------
    FormatError
        Naming ``source`` (the file holding the path), ``what`` and the value.
    """
    refusal = FormatError(source, None, f"{what}: expected a path inside the study folder, got {show(relative)}")
    if not isinstance(relative, str) or not relative or "\x00" in relative or "\\" in relative:
        raise refusal
    pure = PurePosixPath(relative)
    if pure.is_absolute() or ".." in pure.parts or relative.startswith("~"):
        raise refusal
    base = Path(root).resolve()
    try:
        real = (base / pure).resolve()
    except (OSError, RuntimeError):
        raise refusal from None
    if real != base and base not in real.parents:
        raise refusal
    return base / pure


def study_folder(root: str | Path, name: str) -> Path:
    """The sub-folder ``name`` of a study, created if missing; a symbolic link
    leading out of the study, or a file in its place, is refused."""
    base = Path(root)
    path = base / name
    if path.is_symlink() or path.exists():
        real = path.resolve()
        if base.resolve() not in real.parents:
            raise FormatError(path, None, "expected a folder inside the study, got a link leading outside it")
        if not real.is_dir():
            raise FormatError(path, None, "expected a folder, got a file")
    path.mkdir(parents=True, exist_ok=True)
    return path


# -- array archives -------------------------------------------------------------
def load_npz_arrays(
    path: str | Path, names: tuple[str, ...], *, shape: tuple[int, ...], dtypes: dict[str, tuple[str, ...]]
) -> dict[str, np.ndarray]:
    """Read the arrays ``names`` of the ``.npz`` file ``path``.

    Each array's header is checked (``shape`` and one of its ``dtypes``)
    before its data is inflated, and no more than the header promises is
    read, so a compressed bomb costs nothing.
    """
    out = {}
    try:
        with open_regular(path, what="array archive") as fh, zipfile.ZipFile(fh) as zf:
            for name in names:
                try:
                    member = zf.open(f"{name}.npy")
                except KeyError:
                    raise FormatError(path, None, f"expected an array {name!r}, got none") from None
                with member:
                    version = np.lib.format.read_magic(member)
                    reader = (
                        np.lib.format.read_array_header_1_0
                        if version == (1, 0)
                        else np.lib.format.read_array_header_2_0
                    )
                    got_shape, fortran, dtype = reader(member)
                    if tuple(got_shape) != tuple(shape):
                        raise FormatError(path, None, f"array {name!r}: expected shape {tuple(shape)}, got {got_shape}")
                    if dtype.name not in dtypes[name] or dtype.hasobject:
                        raise FormatError(path, None, f"array {name!r}: expected {'/'.join(dtypes[name])}, got {dtype}")
                    nbytes = int(np.prod(shape)) * dtype.itemsize
                    data = member.read(nbytes)
                    if len(data) != nbytes:
                        raise FormatError(path, None, f"array {name!r}: expected {nbytes} bytes, got {len(data)}")
                    a = np.frombuffer(data, dtype=dtype).reshape(shape, order="F" if fortran else "C")
                    out[name] = a.copy()
    except (zipfile.BadZipFile, EOFError, ValueError, OSError) as exc:
        if isinstance(exc, FormatError):
            raise
        raise FormatError(
            path, None, f"expected a NumPy .npz archive, got {show(str(exc) or type(exc).__name__)}"
        ) from None
    return out
