"""What the screenshot scripts share: the repository on ``sys.path``, running
the event loop until something is ready, and saving a widget as a small PNG
in ``docs/screenshots``. Run the scripts under Xvfb (``make screenshots``)."""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OUT = ROOT / "docs" / "screenshots"


def wait(app, condition=None, timeout: float = 20.0) -> bool:
    """Run ``app``'s events until ``condition()`` is true or ``timeout`` s pass."""
    end = time.perf_counter() + timeout
    while not (condition is not None and condition()) and time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.01)
    return condition is None or bool(condition())


def save(widget, name: str) -> Path:
    """Grab ``widget`` and write it as ``docs/screenshots/NAME``, quantised to
    192 colours to keep the README light."""
    from PIL import Image

    from widgets.qt_image import qimage_to_rgb

    path = OUT / name
    OUT.mkdir(parents=True, exist_ok=True)
    rgb = qimage_to_rgb(widget.grab().toImage())
    Image.fromarray(rgb).quantize(colors=192, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(f"{path}: {path.stat().st_size // 1024} kB")
    return path
