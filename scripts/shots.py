"""What the screenshot scripts share: the repository on ``sys.path``, the main
window opened on a study at the screenshots' size, running the event loop
until something is ready, and saving a widget as a small PNG in
``docs/screenshots``. Run the scripts under Xvfb (``make screenshots``)."""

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


def open_window(study):
    """The workbench's main window on ``study``, shown at 1500 x 950."""
    from app.main_window import MainWindow

    window = MainWindow(study)
    window.resize(1500, 950)
    window.show()
    return window


def save(widget, name: str) -> Path:
    """Grab ``widget`` and write it as ``docs/screenshots/NAME``, quantised to
    192 colours to keep the README light. Native-window 3D views
    (:class:`widgets.native_plotter.NativePlotter`) are pasted from their own
    render."""
    import numpy as np
    from PIL import Image
    from PySide6.QtCore import QPoint

    from widgets.native_plotter import NativePlotter
    from widgets.qt_image import qimage_to_rgb

    path = OUT / name
    OUT.mkdir(parents=True, exist_ok=True)
    rgb = qimage_to_rgb(widget.grab().toImage())
    for view in widget.findChildren(NativePlotter):
        # Qt cannot grab what VTK draws in a native window: paste VTK's own image.
        if view.isVisible():
            corner = view.mapTo(widget, QPoint(0, 0))
            shot = np.asarray(view.screenshot(return_img=True))[..., :3]
            h, w = min(shot.shape[0], rgb.shape[0] - corner.y()), min(shot.shape[1], rgb.shape[1] - corner.x())
            rgb[corner.y() : corner.y() + h, corner.x() : corner.x() + w] = shot[:h, :w]
    Image.fromarray(rgb).quantize(colors=192, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(f"{path}: {path.stat().st_size // 1024} kB")
    return path
