"""Loading slice images: PNG, TIFF, JPEG and raw 24-bit RGB.

Every loader returns an ``(H, W, 3) uint8`` RGB array. Grey, 16-bit and RGBA
images are converted with an :class:`ImageConversionWarning`, never a crash;
files that cannot be read raise :class:`~pipeline.errors.FormatError` naming
the file.
"""

from __future__ import annotations

import io
import re
import warnings
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from pipeline.errors import FormatError, MuscleBenchError
from pipeline.io.validate import MAX_IMAGE_PIXELS, read_bytes

IMAGE_SUFFIXES = (".png", ".tif", ".tiff", ".jpg", ".jpeg")
RAW_SUFFIXES = (".raw", ".rgb")


class ImageConversionWarning(UserWarning):
    """An image was not 8-bit RGB and was converted."""


@dataclass(frozen=True)
class RawLayout:
    """How a raw 24-bit RGB file is laid out.

    ``planar``: all red bytes, then all green, then all blue (the Visible
    Human Male colour frames); ``interleaved``: R G B per pixel.
    """

    width: int
    height: int
    planar: bool = True

    def __post_init__(self) -> None:
        if self.width <= 0 or self.height <= 0 or self.width * self.height > MAX_IMAGE_PIXELS:
            raise MuscleBenchError(
                f"raw size must be positive and at most {MAX_IMAGE_PIXELS} pixels, got {self.width}x{self.height}"
            )

    @property
    def nbytes(self) -> int:
        return self.width * self.height * 3

    @classmethod
    def parse(cls, text: str) -> "RawLayout":
        """Parse ``WIDTHxHEIGHT[:planar|:interleaved]`` (default planar)."""
        m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*(?::\s*(planar|interleaved))?\s*", text)
        if not m:
            raise MuscleBenchError(f"raw layout: expected WIDTHxHEIGHT[:planar|:interleaved], got {text!r}")
        return cls(int(m[1]), int(m[2]), (m[3] or "planar") == "planar")

    def to_json(self) -> dict:
        return {"width": self.width, "height": self.height, "layout": "planar" if self.planar else "interleaved"}

    @classmethod
    def from_json(cls, obj: dict) -> "RawLayout":
        return cls(int(obj["width"]), int(obj["height"]), obj.get("layout", "planar") == "planar")


def to_rgb8(image: np.ndarray, *, source: str = "image") -> np.ndarray:
    """Convert grey, 16-bit, float or RGBA ``image`` to ``(H, W, 3) uint8``.

    Warns with :class:`ImageConversionWarning` saying what was converted.
    """
    a = np.asarray(image)
    if a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in (1, 3, 4)) or a.size == 0:
        raise FormatError(source, None, f"expected an (H, W) or (H, W, 3|4) image, got shape {a.shape}")
    notes = []
    if a.dtype != np.uint8:
        if a.dtype == np.uint16:
            a = (a >> 8).astype(np.uint8)
            notes.append("16-bit to 8-bit")
        elif np.issubdtype(a.dtype, np.floating):
            if not np.all(np.isfinite(a)):
                raise FormatError(source, None, "expected finite pixel values, got NaN or infinity")
            scale = 255.0 if a.max(initial=0) <= 1.0 else 1.0
            a = np.clip(a * scale, 0, 255).round().astype(np.uint8)
            notes.append(f"{image.dtype} to 8-bit")
        else:
            a = np.clip(a, 0, 255).astype(np.uint8)
            notes.append(f"{image.dtype} to 8-bit")
    if a.ndim == 2 or a.shape[2] == 1:
        a = np.repeat(a.reshape(a.shape[0], a.shape[1], 1), 3, axis=2)
        notes.append("grey to RGB")
    elif a.shape[2] == 4:
        a = a[:, :, :3]
        notes.append("RGBA to RGB (alpha dropped)")
    if notes:
        warnings.warn(f"{source}: converted {', '.join(notes)}", ImageConversionWarning, stacklevel=2)
    return np.ascontiguousarray(a)


#: Largest image file read, in bytes (an uncompressed 64 M pixel RGBA TIFF).
MAX_IMAGE_BYTES = 4 * MAX_IMAGE_PIXELS + (1 << 20)


def image_header(path: str | Path, data: bytes | None = None) -> tuple[int, int]:
    """``(width, height)`` of an image file from its header alone, refusing
    sizes over :data:`~pipeline.io.validate.MAX_IMAGE_PIXELS` (a
    decompression bomb) before anything is decoded."""
    from PIL import Image

    if data is None:
        data = read_bytes(path, limit=MAX_IMAGE_BYTES, what="image file")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                width, height = im.size
    except Image.DecompressionBombError:
        raise FormatError(
            path,
            None,
            f"expected an image of at most {MAX_IMAGE_PIXELS} pixels, got a far larger one (a decompression bomb?)",
        ) from None
    except (OSError, ValueError, SyntaxError):
        raise FormatError(path, None, "expected a PNG, TIFF or JPEG image, got a file no decoder reads") from None
    if width * height > MAX_IMAGE_PIXELS or width < 1 or height < 1:
        raise FormatError(path, None, f"expected an image of 1 to {MAX_IMAGE_PIXELS} pixels, got {width}x{height}")
    return width, height


def verify_image(path: str | Path) -> tuple[int, int]:
    """Decode the whole image once and return ``(width, height)``.

    A truncated or damaged file is refused here, naming it, instead of
    failing later on first use.
    """
    from PIL import Image

    data = read_bytes(path, limit=MAX_IMAGE_BYTES, what="image file")
    size = image_header(path, data)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data)) as im:
                im.load()
    except (OSError, ValueError, SyntaxError) as exc:
        raise FormatError(path, None, f"expected a complete image, got a damaged or incomplete file ({exc})") from None
    for signature, trailer, name in ((b"\x89PNG", b"IEND", "IEND chunk"), (b"\xff\xd8", b"\xff\xd9", "end marker")):
        if data.startswith(signature) and trailer not in data[-1024:]:
            raise FormatError(path, None, f"expected a complete image, got an incomplete file (no {name} at its end)")
    return size


def load_image(path: str | Path) -> np.ndarray:
    """Load a PNG, TIFF or JPEG file as ``(H, W, 3) uint8`` RGB.

    The size is checked from the header (:func:`image_header`) before the
    pixels are decoded.
    """
    path = Path(path)
    raw = read_bytes(path, limit=MAX_IMAGE_BYTES, what="image file")
    image_header(path, raw)
    data = np.frombuffer(raw, dtype=np.uint8)
    img = cv2.imdecode(data, cv2.IMREAD_UNCHANGED) if data.size else None
    if img is None:
        raise FormatError(path, None, "expected a PNG, TIFF or JPEG image, got a file no decoder reads")
    if img.ndim == 3 and img.shape[2] == 3:
        img = img[:, :, ::-1]
    elif img.ndim == 3 and img.shape[2] == 4:
        img = img[:, :, [2, 1, 0, 3]]
    return to_rgb8(img, source=str(path))


def decode_raw_rgb(data: bytes | np.ndarray, layout: RawLayout, *, source: str = "raw data") -> np.ndarray:
    """Decode raw 24-bit RGB bytes laid out as ``layout`` to ``(H, W, 3) uint8``."""
    buf = np.frombuffer(data, dtype=np.uint8) if not isinstance(data, np.ndarray) else data.reshape(-1)
    if buf.size != layout.nbytes:
        raise FormatError(
            source,
            None,
            f"expected {layout.nbytes} bytes for a {layout.width}x{layout.height} 24-bit RGB image, got {buf.size}",
        )
    if layout.planar:
        return np.ascontiguousarray(buf.reshape(3, layout.height, layout.width).transpose(1, 2, 0))
    return buf.reshape(layout.height, layout.width, 3).copy()


def load_raw_rgb(path: str | Path, layout: RawLayout) -> np.ndarray:
    """Load a raw 24-bit RGB file (planar or interleaved)."""
    path = Path(path)
    data = read_bytes(path, limit=max(layout.nbytes, MAX_IMAGE_BYTES), what="raw image file")
    return decode_raw_rgb(data, layout, source=str(path))


def save_png(path: str | Path, image: np.ndarray) -> Path:
    """Write an RGB (or single-channel) uint8 image as PNG, atomically."""
    from pipeline.io.atomic import atomic_write_bytes

    a = np.asarray(image)
    if a.ndim == 3:
        a = a[:, :, ::-1]
    ok, buf = cv2.imencode(".png", a)
    if not ok:  # pragma: no cover - OpenCV encodes any uint8 array
        raise MuscleBenchError(f"could not encode {path} as PNG")
    return atomic_write_bytes(path, buf.tobytes())


def natural_key(name: str) -> list:
    """Sort key that orders ``slice2`` before ``slice10``."""
    return [int(t) if t.isdigit() else t.lower() for t in re.split(r"(\d+)", name)]
