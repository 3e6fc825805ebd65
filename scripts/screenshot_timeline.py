"""Regenerate docs/screenshots/timeline.png: the Timeline workspace playing the
31-muscle synthetic library (run under xvfb-run)."""

import sys
import tempfile
from pathlib import Path

import numpy as np
from PySide6.QtWidgets import QApplication
from shots import save, wait  # first: puts the repository on sys.path


def main() -> int:
    app = QApplication.instance() or QApplication([])
    from app.document import StudyDocument
    from app.workspaces.timeline import TimelineWorkspace
    from pipeline.io.study import Study
    from pipeline.model.synthetic_library import write_synthetic_library

    with tempfile.TemporaryDirectory() as tmp:
        images = [np.full((32, 32, 3), 40 * k, np.uint8) for k in range(2)]
        study = Study.create(
            Path(tmp) / "study", "synthetic library demo", images, pixel_mm=1.0, slice_spacing_mm=1.0, synthetic=True
        )
        write_synthetic_library(study.points_dir, 31)
        ws = TimelineWorkspace(StudyDocument(study))
        ws.resize(1500, 850)
        ws.show()
        wait(app, lambda: not ws.preparing and not ws.plotting, 60)
        ws.wireframe_box.setChecked(True)
        ws.paths_box.setChecked(True)
        ws.bar.seek(45)
        wait(app, None, 1.5)
        wait(app, lambda: not ws.preparing and not ws.plotting, 60)
        wait(app, None, 0.5)
        save(ws, "timeline.png")
        ws.close_workspace()
    return 0


if __name__ == "__main__":
    sys.exit(main())
