"""Regenerate docs/screenshots/slicer.png: the Slice planes workspace on the
synthetic phantom's biceps (low mesh), auto-sliced into 12 planes with tendon
values from the phantom's labels, one slice selected (run under xvfb-run)."""

import tempfile
from pathlib import Path

from PySide6.QtWidgets import QApplication
from shots import save, wait  # first: puts the repository on sys.path


def main() -> int:
    app = QApplication.instance() or QApplication([])
    from app.document import StudyDocument
    from app.workspaces.slicer import SlicerWorkspace
    from pipeline.phantom.generate import make_phantom_study
    from pipeline.phantom.truth import load_truth
    from pipeline.surface.reconstruct import (
        ReconstructParams,
        reconstruct,
        write_reconstruction,
    )

    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0, slices=24, size=240)
        truth = load_truth(study)
        rec = reconstruct(truth.labels == truth.muscle("biceps").label, study.affine, ReconstructParams())
        write_reconstruction(study, "biceps", rec)
        ws = SlicerWorkspace(StudyDocument(study))
        ws.resize(1500, 850)
        ws.show()
        ws.load_muscle("biceps")
        ws.start_auto_slice(12)
        wait(app, lambda: ws._task is None, 300)
        ws.tendon_from_outlines()
        ws.export_points()
        ws.select_slice(4)
        ws.view.plotter.camera.Azimuth(-30)
        ws.view.plotter.camera.Elevation(10)
        wait(app, None, 1.0)
        save(ws, "slicer.png")
        ws.close_workspace()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
