"""Screenshots of the slice editor for the README.

Writes ``docs/screenshots/slice-editor.png`` (the synthetic phantom: one seed
click, a cut between two touching muscles, propagation, every muscle shown)
and ``docs/screenshots/real-slice-outline.png`` (the Visible Human Female
slice in ``../shared/data``, imported as a one-slice study in a temporary
folder with 0.33 mm pixels, a seed in an arm muscle), skipped when that file
is absent. Run under Xvfb::

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python scripts/screenshot_slice_editor.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from shots import (  # first: puts the repository on sys.path
    ROOT,
    open_window,
    save,
    wait,
)

REAL_SLICE = ROOT.parent / "shared" / "data" / "visible-female-avf1432a.png"
#: An arm muscle on the real slice (x = col, y = row), found by looking at it.
REAL_SEED = (1720, 285)


def phantom_shot(app) -> None:
    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth

    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
        window = open_window(study)
        import numpy as np
        from scipy import ndimage

        ws = window.workspace("SliceEditorWorkspace")
        m = truth.muscle("triceps long")
        k = m.seed["slice"]
        window.document.set_slice(k)
        for other in truth.muscles:
            inside = ndimage.distance_transform_edt(truth.labels[k] == other.label)
            if inside.max() < 4:
                continue
            row, col = np.unravel_index(int(np.argmax(inside)), inside.shape)
            window.document.set_muscle(other.name)
            ws.place_seed(float(col), float(row))
            wait(app, lambda: ws._rough_task is None and ws.current_outline() is not None)
        window.document.set_muscle(m.name)
        ws.propagate(1)
        wait(app, lambda: ws._long_task is None)
        window.document.set_slice(k)
        ws.set_step(2)
        ws.set_tool("vertex")
        ws.show_all_box.setChecked(True)
        ws.view.set_zoom(2.2)
        ws.view.centerOn(200, 215)
        wait(app, lambda: False, 0.3)
        save(window, "slice-editor.png")
        window.close()


def real_shot(app) -> None:
    from pipeline.io.images import load_image
    from pipeline.io.study import Study

    if not REAL_SLICE.is_file():
        print(f"skipped: {REAL_SLICE} is absent")
        return
    with tempfile.TemporaryDirectory() as tmp:
        study = Study.create(
            Path(tmp) / "real",
            "Visible Human Female 1432a",
            [load_image(REAL_SLICE)],
            pixel_mm=0.33,
            slice_spacing_mm=0.33,
        )
        window = open_window(study)
        ws = window.workspace("SliceEditorWorkspace")
        window.document.set_muscle("Biceps brachii")
        ws.set_step(1)
        ws.place_seed(*REAL_SEED)
        wait(app, lambda: ws._rough_task is None)
        print(ws.messages[-1] if ws.messages else "no message")
        ws.view.set_zoom(0.9)
        ws.view.centerOn(*REAL_SEED)
        wait(app, lambda: False, 0.3)
        save(window, "real-slice-outline.png")
        window.close()


def main() -> int:
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication(sys.argv[:1])
    phantom_shot(app)
    real_shot(app)
    return 0


if __name__ == "__main__":
    sys.exit(main())
