"""Screenshot of the slice editor's Refine step for the README.

Writes ``docs/screenshots/slice-editor-refine.png``: the synthetic phantom's
biceps outlined by a seed click on two slices and interpolated between them
(the per-slice report in the side panel), with the Brush tool active, its
radius and the tendon lightness controls in the panel.
Run under Xvfb::

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python scripts/screenshot_slice_editor_refine.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
OUT = ROOT / "docs" / "screenshots"


def wait(app, condition, timeout=30.0) -> bool:
    end = time.time() + timeout
    while not condition() and time.time() < end:
        app.processEvents()
        time.sleep(0.01)
    return condition()


def save(window, name: str) -> Path:
    from PIL import Image

    from widgets.qt_image import qimage_to_rgb

    path = OUT / name
    OUT.mkdir(parents=True, exist_ok=True)
    rgb = qimage_to_rgb(window.grab().toImage())
    Image.fromarray(rgb).quantize(colors=192, method=Image.Quantize.MEDIANCUT).save(path, optimize=True)
    print(f"{path}: {path.stat().st_size // 1024} kB")
    return path


def main() -> None:
    from PySide6.QtWidgets import QApplication

    from app.main_window import MainWindow
    from pipeline.phantom import load_truth, make_phantom_study

    app = QApplication.instance() or QApplication(sys.argv)
    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
        window = MainWindow(study)
        window.resize(1500, 950)
        window.show()
        ws = window.workspace("SliceEditorWorkspace")
        m = truth.muscle("biceps")
        k = int(m.seed["slice"])
        window.document.set_muscle(m.name)
        for kk in (k - 3, k + 3):
            window.document.set_slice(kk)
            ws.place_seed(float(m.seed["x"]), float(m.seed["y"]))
            wait(app, lambda: ws._rough_task is None and ws.current_outline() is not None)
        ws.interpolate()
        wait(app, lambda: ws._long_task is None)
        window.document.set_slice(k)
        ws.set_step(2)
        ws.set_tool("brush")
        ws.brush_radius.setValue(3.0)
        centre = ws.current_outline().regions[0].outer.mean(axis=0)
        ws.view.set_zoom(3.0)
        ws.view.centerOn(float(centre[0]), float(centre[1]))
        wait(app, lambda: False, 0.4)
        save(window, "slice-editor-refine.png")
        window.close()


if __name__ == "__main__":
    main()
