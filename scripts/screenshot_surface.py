"""Regenerate docs/screenshots/surface.png: the Surface workspace after
reconstructing the synthetic phantom's biceps from its true labels, the low
mesh shown with the outline rings (run under xvfb-run)."""

import sys
import tempfile
import time
from pathlib import Path

from PySide6.QtWidgets import QApplication

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def wait(app, seconds: float, until=None) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end and not (until is not None and until()):
        app.processEvents()
        time.sleep(0.01)


def main() -> int:
    app = QApplication.instance() or QApplication([])
    from app.document import StudyDocument
    from app.workspaces.reconstruct import SOURCE_TRUTH, ReconstructWorkspace
    from pipeline.phantom import make_phantom_study

    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "phantom", seed=0, slices=24, size=240)
        ws = ReconstructWorkspace(StudyDocument(study))
        ws.resize(1500, 850)
        ws.show()
        ws.set_source(SOURCE_TRUTH)
        ws.set_muscle("biceps")
        ws.decimation_combo.setCurrentText("schroeder")
        ws.start_reconstruction(["biceps"])
        wait(app, 600, until=lambda: ws.task is None)
        ws.view.plotter.camera.Azimuth(-25)
        ws.view.plotter.camera.Elevation(10)
        wait(app, 1.0)
        out = ROOT / "docs" / "screenshots" / "surface.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        ws.grab().save(str(out))
        from PIL import Image

        Image.open(out).convert("RGB").quantize(colors=192).save(out, optimize=True)
        ws.close_workspace()
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
