"""The study folder: images, geometry and where outlines, meshes and points live.

A study is a folder::

    study.json   name, format version, image list, pixel size, slice positions,
                 the image-to-world affine (NRRD style), default thresholds
    images/      the slice images, never modified
    outlines/    one JSON file per muscle
    meshes/      reconstructed surfaces per muscle
    points/      the .points library

World coordinates are millimetres: ``x = x0 + col * pixel``, ``y = y0 + row *
pixel`` (anterior is up, i.e. smaller row), ``z = z0 - k * spacing`` (slice 0
is the most superior; superior is larger z); ``x0`` and ``y0`` are 0 unless
the study was made from a label map placed elsewhere. The frame is
:data:`pipeline.geometry.WORLD_SPACE`, left-posterior-superior. The affine is written once, as NRRD
writes ``space origin`` and ``space directions``, and used everywhere.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.geometry import WORLD_SPACE
from pipeline.io.atomic import atomic_write_json
from pipeline.io.images import RawLayout, load_image, load_raw_rgb, save_png
from pipeline.io.validate import (
    MAX_IMAGE_PIXELS,
    MAX_SLICES,
    check_version,
    checked,
    finite_array,
    inside,
    load_json,
    show,
    study_folder,
)

STUDY_FILE = "study.json"
FORMAT_NAME = "musclebench-study"
FORMAT_VERSION = 1

#: Default cache budget: about 34 full 2048x1216 RGB slices.
DEFAULT_CACHE_BYTES = 256 * 1024 * 1024


class SliceCache:
    """A least-recently-used cache of decoded slices bounded in bytes.

    Opening a 1,000-slice study loads nothing; each slice is decoded on first
    use and the oldest are dropped once ``max_bytes`` is exceeded.
    """

    def __init__(self, loader, max_bytes: int = DEFAULT_CACHE_BYTES):
        self._loader = loader
        self.max_bytes = int(max_bytes)
        self._items: OrderedDict[int, np.ndarray] = OrderedDict()
        self._lock = threading.Lock()
        self.nbytes = 0

    def get(self, k: int) -> np.ndarray:
        with self._lock:
            if k in self._items:
                self._items.move_to_end(k)
                return self._items[k]
        image = self._loader(k)
        image.setflags(write=False)
        with self._lock:
            if k not in self._items:
                self._items[k] = image
                self.nbytes += image.nbytes
            while self.nbytes > self.max_bytes and len(self._items) > 1:
                _, old = self._items.popitem(last=False)
                self.nbytes -= old.nbytes
        return image

    def clear(self) -> None:
        with self._lock:
            self._items.clear()
            self.nbytes = 0

    def __len__(self) -> int:
        return len(self._items)


@dataclass
class Study:
    """A study folder and its geometry. See the module docstring."""

    root: Path
    name: str
    pixel_mm: float
    slice_spacing_mm: float
    image_files: list[str]
    shape: tuple[int, int]
    z0_mm: float = 0.0
    synthetic: bool = False
    raw: RawLayout | None = None
    thresholds: dict = field(default_factory=dict)
    meta: dict = field(default_factory=dict)
    cache_bytes: int = DEFAULT_CACHE_BYTES
    origin_xy_mm: tuple[float, float] = (0.0, 0.0)
    #: Why this study may not be written (another window is editing it), or "".
    read_only: str = ""

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        self.shape = (int(self.shape[0]), int(self.shape[1]))
        self.origin_xy_mm = (float(self.origin_xy_mm[0]), float(self.origin_xy_mm[1]))
        for label, value in (("pixel size", self.pixel_mm), ("slice spacing", self.slice_spacing_mm)):
            if not np.isfinite(value) or value <= 0:
                raise MuscleBenchError(
                    f"{self.root / STUDY_FILE}: {label} must be a positive number of mm, got {value}"
                )
        if not self.image_files:
            raise MuscleBenchError(f"{self.root / STUDY_FILE}: a study needs at least one image")
        self._cache = SliceCache(self._load_slice, self.cache_bytes)

    # -- geometry ---------------------------------------------------------
    @property
    def n_slices(self) -> int:
        return len(self.image_files)

    @property
    def z_mm(self) -> np.ndarray:
        """(K,) slice positions in mm; slice 0 is the most superior."""
        return self.z0_mm - np.arange(self.n_slices) * self.slice_spacing_mm

    @property
    def space_directions(self) -> np.ndarray:
        """(3, 3) world step of one index along col, row and slice (rows)."""
        return np.diag([self.pixel_mm, self.pixel_mm, -self.slice_spacing_mm])

    @property
    def space_origin(self) -> np.ndarray:
        return np.array([*self.origin_xy_mm, self.z0_mm])

    @property
    def affine(self) -> np.ndarray:
        """(4, 4) map of ``[col, row, k, 1]`` to world ``[x, y, z, 1]`` (column vectors)."""
        a = np.eye(4)
        a[:3, :3] = self.space_directions.T
        a[:3, 3] = self.space_origin
        return a

    def pixel_to_world(self, cols, rows, ks) -> np.ndarray:
        """World mm ``(N, 3)`` of pixel centres ``(col, row)`` on slices ``k``."""
        ijk = np.stack(np.broadcast_arrays(*(np.asarray(v, float) for v in (cols, rows, ks))), axis=-1).reshape(-1, 3)
        return ijk @ self.space_directions + self.space_origin

    def world_to_pixel(self, xyz) -> np.ndarray:
        """Fractional ``(col, row, k)`` ``(N, 3)`` of world points ``(N, 3)``."""
        xyz = np.asarray(xyz, float).reshape(-1, 3)
        return (xyz - self.space_origin) @ np.linalg.inv(self.space_directions)

    # -- folders ----------------------------------------------------------
    def _folder(self, name: str) -> Path:
        return study_folder(self.root, name)

    @property
    def outlines_dir(self) -> Path:
        return self._folder("outlines")

    @property
    def meshes_dir(self) -> Path:
        return self._folder("meshes")

    @property
    def points_dir(self) -> Path:
        return self._folder("points")

    @property
    def truth_dir(self) -> Path:
        return self._folder("truth")

    # -- images -----------------------------------------------------------
    def image_path(self, k: int) -> Path:
        self._check_index(k)
        return inside(self.root, self.image_files[k], source=self.root / STUDY_FILE, what=f"image of slice {k}")

    def _check_index(self, k: int) -> None:
        if not 0 <= int(k) < self.n_slices:
            raise MuscleBenchError(f"slice {k} is outside the study (0..{self.n_slices - 1})")

    def _load_slice(self, k: int) -> np.ndarray:
        path = self.image_path(k)
        image = load_raw_rgb(path, self.raw) if self.raw is not None else load_image(path)
        if image.shape[:2] != self.shape:
            raise FormatError(
                path, None, f"expected a {self.shape[1]}x{self.shape[0]} image, got {image.shape[1]}x{image.shape[0]}"
            )
        return image

    def image(self, k: int) -> np.ndarray:
        """Slice ``k`` as a read-only ``(H, W, 3) uint8`` array (cached)."""
        self._check_index(k)
        return self._cache.get(int(k))

    @property
    def cache(self) -> SliceCache:
        return self._cache

    # -- persistence ------------------------------------------------------
    def to_json(self) -> dict:
        return {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "synthetic": self.synthetic,
            "pixel_mm": self.pixel_mm,
            "slice_spacing_mm": self.slice_spacing_mm,
            "shape": list(self.shape),
            "images": list(self.image_files),
            "raw": self.raw.to_json() if self.raw else None,
            "z_mm": [round(float(z), 6) for z in self.z_mm],
            "space": f"{WORLD_SPACE} (x = x0 + col * pixel, y = y0 + row * pixel, z = z0 - k * spacing)",
            "space_origin": self.space_origin.tolist(),
            "space_directions": self.space_directions.tolist(),
            "thresholds": self.thresholds,
            "meta": self.meta,
        }

    def save(self) -> Path:
        """Write ``study.json`` atomically."""
        from pipeline.io.lock import check_writable

        check_writable(self)
        return atomic_write_json(self.root / STUDY_FILE, self.to_json())

    @classmethod
    def load(cls, root: str | Path, *, cache_bytes: int = DEFAULT_CACHE_BYTES) -> "Study":
        """Open the study in folder ``root`` (reads ``study.json`` only).

        Every field is checked before use (:mod:`pipeline.io.validate`): its
        type, a finite value in range, image sizes and counts within the
        stated limits, and every image path inside the folder. Opening also
        finishes or removes what an interrupted save left behind
        (:func:`pipeline.io.lock.recover`).
        """
        from pipeline.io.lock import recover

        root = Path(root)
        path = root / STUDY_FILE
        if not path.is_file():
            raise FormatError(path, None, "no study here (study.json is missing)")
        obj = load_json(path, what="study.json file")
        if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
            got = obj.get("format") if isinstance(obj, dict) else type(obj).__name__
            raise FormatError(path, None, f"expected a {FORMAT_NAME} file, got format {show(got)}")
        check_version(path, obj, FORMAT_VERSION)
        pixel = checked(path, obj, "pixel_mm", float, lo=1e-4, hi=1e3)
        spacing = checked(path, obj, "slice_spacing_mm", float, lo=1e-4, hi=1e4)
        shape = checked(path, obj, "shape", list)
        if len(shape) != 2 or any(isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 65535 for v in shape):
            raise FormatError(
                path, None, f"field 'shape': expected [rows, columns], two whole numbers 1..65535, got {show(shape)}"
            )
        if shape[0] * shape[1] > MAX_IMAGE_PIXELS:
            raise FormatError(
                path, None, f"field 'shape': expected images of at most {MAX_IMAGE_PIXELS} pixels, got {show(shape)}"
            )
        images = checked(path, obj, "images", list)
        if not 1 <= len(images) <= MAX_SLICES:
            raise FormatError(path, None, f"field 'images': expected 1 to {MAX_SLICES} image paths, got {len(images)}")
        for i, rel in enumerate(images):
            inside(root, rel, source=path, what=f"field 'images' entry {i}")
        directions = finite_array(path, obj.get("space_directions"), shape=(3, 3), what="field 'space_directions'")
        origin = finite_array(path, obj.get("space_origin"), shape=(3,), what="field 'space_origin'")
        if not np.allclose(directions, np.diag([pixel, pixel, -spacing]), atol=1e-9):
            raise FormatError(
                path,
                None,
                f"field 'space_directions': {directions.tolist()} disagree with pixel_mm and slice_spacing_mm",
            )
        raw = checked(path, obj, "raw", dict, default=None)
        if raw is not None:
            width = checked(path, raw, "width", int, lo=1, hi=65535, where="raw ")
            height = checked(path, raw, "height", int, lo=1, hi=65535, where="raw ")
            layout = checked(path, raw, "layout", str, default="planar", where="raw ")
            if layout not in ("planar", "interleaved") or [height, width] != shape:
                raise FormatError(
                    path,
                    None,
                    f"field 'raw': expected a {shape[1]}x{shape[0]} planar or interleaved layout, got {show(raw)}",
                )
            raw = RawLayout(width, height, layout == "planar")
        study = cls(
            root=root,
            name=checked(path, obj, "name", str),
            pixel_mm=pixel,
            slice_spacing_mm=spacing,
            image_files=list(images),
            shape=tuple(shape),
            z0_mm=float(origin[2]),
            origin_xy_mm=(float(origin[0]), float(origin[1])),
            synthetic=checked(path, obj, "synthetic", bool, default=False),
            raw=raw,
            thresholds=checked(path, obj, "thresholds", dict, default={}),
            meta=checked(path, obj, "meta", dict, default={}),
            cache_bytes=cache_bytes,
        )
        recover(study.root)
        return study

    @classmethod
    def create(
        cls,
        root: str | Path,
        name: str,
        images: Iterable[np.ndarray],
        *,
        pixel_mm: float,
        slice_spacing_mm: float,
        z0_mm: float = 0.0,
        origin_xy_mm: tuple[float, float] = (0.0, 0.0),
        synthetic: bool = False,
        meta: dict | None = None,
        thresholds: dict | None = None,
    ) -> "Study":
        """Make a new study in ``root`` from RGB arrays (written as PNG)."""
        root = Path(root)
        (root / "images").mkdir(parents=True, exist_ok=True)
        files: list[str] = []
        shape = None
        for k, image in enumerate(images):
            image = np.asarray(image)
            if shape is None:
                shape = image.shape[:2]
            elif image.shape[:2] != shape:
                raise MuscleBenchError(
                    f"image {k} is {image.shape[1]}x{image.shape[0]}, the first was {shape[1]}x{shape[0]}"
                )
            rel = f"images/slice_{k:04d}.png"
            save_png(root / rel, image)
            files.append(rel)
        if shape is None:
            raise MuscleBenchError("a study needs at least one image")
        study = cls(
            root=root,
            name=name,
            pixel_mm=pixel_mm,
            slice_spacing_mm=slice_spacing_mm,
            image_files=files,
            shape=shape,
            z0_mm=z0_mm,
            origin_xy_mm=origin_xy_mm,
            synthetic=synthetic,
            meta=dict(meta or {}),
            thresholds=dict(thresholds or {}),
        )
        study.save()
        return study


def is_study(path: str | Path) -> bool:
    """True when ``path`` is a folder holding ``study.json``."""
    return (Path(path) / STUDY_FILE).is_file()
