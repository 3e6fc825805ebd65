"""Regenerate docs/screenshots/timeline.png: the Timeline workspace playing the
31-muscle synthetic library (run under xvfb-run)."""

import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from PySide6.QtWidgets import QApplication

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def wait(app, seconds: float, until=None) -> None:
    """Run the event loop for ``seconds`` or until ``until()`` is true."""
    end = time.perf_counter() + seconds
    while time.perf_counter() < end and not (until and until()):
        app.processEvents()
        time.sleep(0.01)


def main() -> int:
    app = QApplication.instance() or QApplication([])
    from app.document import StudyDocument
    from app.workspaces.timeline import TimelineWorkspace
    from pipeline.study import Study
    from pipeline.synthetic_library import write_synthetic_library

    with tempfile.TemporaryDirectory() as tmp:
        images = [np.full((32, 32, 3), 40 * k, np.uint8) for k in range(2)]
        study = Study.create(Path(tmp) / "study", "synthetic library demo", images, pixel_mm=1.0, slice_spacing_mm=1.0, synthetic=True)
        write_synthetic_library(study.points_dir, 31)
        ws = TimelineWorkspace(StudyDocument(study))
        ws.resize(1500, 850)
        ws.show()
        wait(app, 60, until=lambda: not ws.preparing and not ws.plotting)
        ws.wireframe_box.setChecked(True)
        ws.paths_box.setChecked(True)
        ws.bar.seek(45)
        wait(app, 1.5)
        wait(app, 60, until=lambda: not ws.preparing and not ws.plotting)
        wait(app, 0.5)
        out = ROOT / "docs" / "screenshots" / "timeline.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        ws.grab().save(str(out))
        from PIL import Image

        Image.open(out).convert("RGB").quantize(colors=192).save(out, optimize=True)
        ws.close_workspace()
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
