"""Regenerate docs/screenshots/surface.png: the Surface workspace after
reconstructing the synthetic phantom's biceps from its true labels, the low
mesh shown with the outline rings (run under xvfb-run)."""

import tempfile
from pathlib import Path

from PySide6.QtWidgets import QApplication
from shots import save, wait  # first: puts the repository on sys.path


def main() -> int:
    app = QApplication.instance() or QApplication([])
    from app.document import StudyDocument
    from app.workspaces.reconstruct import SOURCE_TRUTH, ReconstructWorkspace
    from pipeline.phantom.generate import make_phantom_study

    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0, slices=24, size=240)
        ws = ReconstructWorkspace(StudyDocument(study))
        ws.resize(1500, 850)
        ws.show()
        ws.set_source(SOURCE_TRUTH)
        ws.set_muscle("biceps")
        ws.start_reconstruction(["biceps"])
        wait(app, lambda: ws.task is None, 600)
        ws.view.plotter.camera.Azimuth(-25)
        ws.view.plotter.camera.Elevation(10)
        wait(app, None, 1.0)
        save(ws, "surface.png")
        ws.close_workspace()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
