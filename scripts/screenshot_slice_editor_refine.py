"""Screenshots of the slice editor's Rough outline and Refine steps for the README.

Writes ``docs/screenshots/slice-editor-refine.png``: the synthetic phantom's
biceps outlined by a seed click on two slices and interpolated between them
(the per-slice report in the side panel), with the Brush tool active, its
radius and the tendon lightness controls in the panel.

Writes ``docs/screenshots/slice-editor-tendon.png``: Step 2 on a slice near
the biceps' inferior end, half tendon, after a Tendon colour click there (the swatch in
the threshold panel), a seed click and propagation down to it: the outline
takes in the light tendon, its tendon part hatched.
Run under Xvfb::

    xvfb-run -a -s "-screen 0 1600x1000x24" .venv/bin/python scripts/screenshot_slice_editor_refine.py
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

from shots import open_window, save, wait  # first: puts the repository on sys.path


def main() -> None:
    from PySide6.QtWidgets import QApplication

    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth

    app = QApplication.instance() or QApplication(sys.argv)
    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0)
        truth = load_truth(study)
        window = open_window(study)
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
        tendon_screenshot(app, window, ws, truth)
        window.close()


def tendon_screenshot(app, window, ws, truth) -> None:
    """Sample the biceps tendon near its inferior end, seed, propagate there, and grab Step 2."""
    import numpy as np
    from scipy import ndimage

    m = truth.muscle("biceps")
    own_tendon = (truth.labels == m.label) & truth.tendon
    k0 = int(m.seed["slice"])
    # the inferior slice where the tendon is about half the cross-section: dark muscle and light tendon side by side
    fraction = own_tendon.sum(axis=(1, 2)) / np.maximum((truth.labels == m.label).sum(axis=(1, 2)), 1)
    end = k0 + 1 + int(np.argmin(np.abs(fraction[k0 + 1 :] - 0.5)))
    for k in list(ws.store.get(m.name).slices):
        ws.commit(k, None, "clear for the screenshot")
    window.document.set_slice(end)
    ws.set_step(1)
    ws.set_tool("tendon_colour")
    depth = ndimage.distance_transform_edt(np.pad(own_tendon[end], 1))[1:-1, 1:-1]
    ty, tx = np.unravel_index(int(np.argmax(depth)), depth.shape)
    ws.sample_tendon(float(tx), float(ty))
    window.document.set_slice(k0)
    ws.set_tool("seed")
    ws.place_seed(float(m.seed["x"]), float(m.seed["y"]))
    wait(app, lambda: ws._rough_task is None and ws.current_outline() is not None)
    while window.document.current_slice < end:
        k = window.document.current_slice
        ws.propagate(1)
        wait(app, lambda: ws._long_task is None)
        if window.document.current_slice == k:
            break
    ws.set_step(1)
    ws.set_tool("tendon_colour")
    centre = ws.current_outline().regions[0].outer.mean(axis=0)
    ws.view.set_zoom(3.0)
    ws.view.centerOn(float(centre[0]), float(centre[1]))
    wait(app, lambda: False, 0.4)
    save(window, "slice-editor-tendon.png")


if __name__ == "__main__":
    main()
