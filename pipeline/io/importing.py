"""Import a folder of slice photographs (or raw RGB frames) as a study.

The thesis shrank the Visible Human frames by keeping the pixels whose x and y
are both even and only every 4th millimetre; ``shrink`` and ``every`` do the
same and update the pixel size and slice spacing accordingly.
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import cast

import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.images import (
    IMAGE_SUFFIXES,
    RAW_SUFFIXES,
    RawLayout,
    load_image,
    load_raw_rgb,
    natural_key,
    save_png,
    verify_image,
)
from pipeline.io.staging import staged_folder
from pipeline.io.study import Study, is_study


@dataclass(frozen=True)
class ImportParams:
    """How to turn source images into a study.

    Attributes
    ----------
    pixel_mm : float
        Size of a source pixel (Visible Human colour frames: 0.33 mm).
    spacing_mm : float
        Distance between consecutive source slices (Visible Human: 1 mm).
    shrink : bool
        Keep every 2nd pixel in x and y (pixel size doubles).
    every : int
        Keep every Nth slice (spacing multiplies by N).
    raw : RawLayout or None
        Layout of raw 24-bit RGB sources; required for ``.raw``/``.rgb`` files.
    """

    pixel_mm: float = 0.33
    spacing_mm: float = 1.0
    shrink: bool = False
    every: int = 1
    raw: RawLayout | None = None

    def __post_init__(self) -> None:
        for label, value in (("pixel size", self.pixel_mm), ("slice spacing", self.spacing_mm)):
            if not np.isfinite(value) or value <= 0:
                raise MuscleBenchError(f"{label} must be a positive number of mm, got {value}")
        if int(self.every) != self.every or self.every < 1:
            raise MuscleBenchError(f"--every must be a whole number >= 1, got {self.every}")

    @property
    def study_pixel_mm(self) -> float:
        return self.pixel_mm * (2 if self.shrink else 1)

    @property
    def study_spacing_mm(self) -> float:
        return self.spacing_mm * self.every


def find_sources(src: str | Path, *, raw: bool) -> list[Path]:
    """The source files of ``src`` (a folder in name order, or one file)."""
    src = Path(src)
    if src.is_file():
        return [src]
    if not src.is_dir():
        raise MuscleBenchError(f"{src}: no such file or folder")
    suffixes = RAW_SUFFIXES if raw else IMAGE_SUFFIXES
    files = sorted(
        (p for p in src.iterdir() if p.is_file() and p.suffix.lower() in suffixes), key=lambda p: natural_key(p.name)
    )
    if not files and raw:
        files = sorted(
            (p for p in src.iterdir() if p.is_file() and not p.name.startswith(".")), key=lambda p: natural_key(p.name)
        )
    if not files:
        kinds = "raw (.raw/.rgb)" if raw else "PNG, TIFF or JPEG"
        raise MuscleBenchError(f"{src}: no {kinds} images in this folder")
    return files


def import_study(
    src: str | Path, out: str | Path, params: ImportParams = ImportParams(), *, name: str | None = None
) -> Study:
    """Import the images of ``src`` into a new study folder ``out``.

    Sources are copied unchanged unless ``shrink`` asks for new pixels; raw
    frames are kept raw (the study records their layout) so a 1,000-slice
    stack imports by copying files. Every image is decoded once on the way
    (:func:`pipeline.io.images.verify_image`), so a truncated or oversized
    file is refused here, naming it. The study is built in a hidden sibling
    folder and renamed to ``out`` when complete: a failed import leaves
    nothing behind. Into a folder that already holds other files, the study
    is written in place and a failure removes only what it wrote.
    """
    out = Path(out)
    if is_study(out):
        raise MuscleBenchError(f"{out}: a study is already there; choose another folder")
    src = Path(src)
    if out.is_dir() and any(out.iterdir()):  # a chosen folder with files of its own: only ours are removed on failure
        return _import_into(src, out, params, name=name or src.stem)
    with staged_folder(out) as staging:
        _import_into(src, staging, params, name=name or src.stem)
    return Study.load(out)


def _import_into(src: Path, out: Path, params: ImportParams, *, name: str) -> Study:
    is_raw = params.raw is not None or (src.is_file() and src.suffix.lower() in RAW_SUFFIXES)
    if is_raw and params.raw is None:
        raise MuscleBenchError(f"{src}: raw RGB files need their size: give --raw WIDTHxHEIGHT[:planar|:interleaved]")
    files = find_sources(src, raw=is_raw)[:: params.every]
    made_out, made_images = not out.exists(), not (out / "images").exists()
    copied: list[Path] = []
    try:
        image_files, shape = _copy_images(files, out, params, is_raw, copied)
        study = _new_study(out, src, name, params, is_raw, image_files, shape)
    except BaseException:
        _remove_import(out, made_out, made_images, copied)
        raise
    return study


def _remove_import(out: Path, made_out: bool, made_images: bool, copied: list[Path]) -> None:
    """Take away what a failed import wrote: the folders it made, else the files it copied."""
    if made_out:
        shutil.rmtree(out, ignore_errors=True)
        return
    for path in copied:
        path.unlink(missing_ok=True)
    if made_images:
        shutil.rmtree(out / "images", ignore_errors=True)


def _copy_images(files: list[Path], out: Path, params: ImportParams, is_raw: bool, copied: list[Path]):
    (out / "images").mkdir(parents=True, exist_ok=True)

    image_files: list[str] = []
    shape: tuple[int, int] | None = None
    for k, path in enumerate(files):
        if is_raw and params.raw is not None:
            if path.stat().st_size != params.raw.nbytes:
                raise FormatError(
                    path,
                    None,
                    f"expected {params.raw.nbytes} bytes for a {params.raw.width}x{params.raw.height} 24-bit "
                    f"RGB frame, got {path.stat().st_size}",
                )
            size = (params.raw.width, params.raw.height)
        else:
            size = verify_image(path)
        if params.shrink:
            image = load_raw_rgb(path, params.raw) if is_raw and params.raw is not None else load_image(path)
            image = image[::2, ::2]
            rel = f"images/slice_{k:04d}.png"
            copied.append(out / rel)
            save_png(out / rel, image)
            size = (image.shape[1], image.shape[0])
        else:
            rel = f"images/{k:04d}_{path.name}"
            copied.append(out / rel)
            shutil.copyfile(path, out / rel)
        if shape is None:
            shape = (size[1], size[0])
        elif shape != (size[1], size[0]):
            raise FormatError(
                path, None, f"expected a {shape[1]}x{shape[0]} image like the first, got {size[0]}x{size[1]}"
            )
        image_files.append(rel)

    return image_files, shape


def _new_study(out, src, name, params, is_raw, image_files, shape) -> Study:
    study = Study(
        root=out,
        name=name,
        pixel_mm=params.study_pixel_mm,
        slice_spacing_mm=params.study_spacing_mm,
        image_files=image_files,
        shape=cast(tuple[int, int], shape),
        raw=params.raw if (is_raw and not params.shrink) else None,
        meta={
            "imported_from": str(src.resolve()),
            "shrink": params.shrink,
            "every": params.every,
            "source_pixel_mm": params.pixel_mm,
            "source_spacing_mm": params.spacing_mm,
        },
    )
    study.save()
    return study
