"""Conversions between numpy images and Qt images."""

from __future__ import annotations

import numpy as np
from PySide6.QtGui import QImage, QPixmap


def rgb_to_qimage(image: np.ndarray) -> QImage:
    """An ``(H, W, 3) uint8`` RGB array as a QImage that owns its pixels."""
    a = np.ascontiguousarray(image, dtype=np.uint8)
    if a.ndim != 3 or a.shape[2] != 3:
        raise ValueError(f"expected an (H, W, 3) RGB image, got shape {a.shape}")
    h, w, _ = a.shape
    return QImage(a.data, w, h, 3 * w, QImage.Format.Format_RGB888).copy()


def rgb_to_qpixmap(image: np.ndarray) -> QPixmap:
    """An ``(H, W, 3) uint8`` RGB array as a QPixmap."""
    return QPixmap.fromImage(rgb_to_qimage(image))


def qimage_to_rgb(image: QImage) -> np.ndarray:
    """A QImage (any format) as an ``(H, W, 3) uint8`` RGB array."""
    img = image.convertToFormat(QImage.Format.Format_RGB888)
    w, h, bpl = img.width(), img.height(), img.bytesPerLine()
    buf = np.frombuffer(img.constBits(), dtype=np.uint8, count=bpl * h).reshape(h, bpl)
    return buf[:, : 3 * w].reshape(h, w, 3).copy()
