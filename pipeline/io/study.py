"""The study folder: images, geometry and where outlines, meshes and points live.

A study is a folder (SPEC section 2)::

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

import json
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
        path = self.root / name
        path.mkdir(parents=True, exist_ok=True)
        return path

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
        p = Path(self.image_files[k])
        return p if p.is_absolute() else self.root / p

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
        return atomic_write_json(self.root / STUDY_FILE, self.to_json())

    @classmethod
    def load(cls, root: str | Path, *, cache_bytes: int = DEFAULT_CACHE_BYTES) -> "Study":
        """Open the study in folder ``root`` (reads ``study.json`` only)."""
        root = Path(root)
        path = root / STUDY_FILE
        if not path.is_file():
            raise FormatError(path, None, "no study here (study.json is missing)")
        try:
            obj = json.loads(path.read_text(encoding="utf-8"))
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise FormatError(path, getattr(exc, "lineno", None), f"expected JSON, got {exc}") from None
        if not isinstance(obj, dict) or obj.get("format") != FORMAT_NAME:
            raise FormatError(
                path,
                None,
                f"expected a {FORMAT_NAME} file, got format "
                f"{obj.get('format') if isinstance(obj, dict) else type(obj).__name__!r}",
            )
        if int(obj.get("version", 0)) > FORMAT_VERSION:
            raise FormatError(
                path,
                None,
                f"expected format version <= {FORMAT_VERSION}, got {obj.get('version')} (made by a newer MuscleBench)",
            )
        try:
            directions = np.asarray(obj["space_directions"], float)
            origin = np.asarray(obj["space_origin"], float)
            pixel = float(obj["pixel_mm"])
            spacing = float(obj["slice_spacing_mm"])
            for label, value in (("pixel size", pixel), ("slice spacing", spacing)):
                if not np.isfinite(value) or value <= 0:
                    raise MuscleBenchError(f"{label} must be a positive number of mm, got {value}")
            if directions.shape != (3, 3) or origin.shape != (3,) or not np.all(np.isfinite(origin)):
                raise ValueError("space_directions must be 3x3 and space_origin 3 finite numbers")
            expected = np.diag([pixel, pixel, -spacing])
            if not np.allclose(directions, expected, atol=1e-9):
                raise ValueError(f"space_directions {directions.tolist()} disagree with pixel_mm and slice_spacing_mm")
            study = cls(
                root=root,
                name=str(obj["name"]),
                pixel_mm=pixel,
                slice_spacing_mm=spacing,
                image_files=[str(f) for f in obj["images"]],
                shape=tuple(obj["shape"]),
                z0_mm=float(origin[2]),
                origin_xy_mm=(float(origin[0]), float(origin[1])),
                synthetic=bool(obj.get("synthetic", False)),
                raw=RawLayout.from_json(obj["raw"]) if obj.get("raw") else None,
                thresholds=dict(obj.get("thresholds") or {}),
                meta=dict(obj.get("meta") or {}),
                cache_bytes=cache_bytes,
            )
        except MuscleBenchError as exc:
            raise FormatError(path, None, str(exc).split(": ", 1)[-1]) from None
        except (KeyError, TypeError, ValueError) as exc:
            raise FormatError(path, None, f"expected a complete study description, got a problem with {exc}") from None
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
