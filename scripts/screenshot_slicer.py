"""Regenerate docs/screenshots/slicer.png: the Slice planes workspace on the
synthetic phantom's biceps (low mesh), auto-sliced into 12 planes with tendon
values from the phantom's labels, one slice selected (run under xvfb-run)."""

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
    from app.workspaces.slicer import SlicerWorkspace
    from pipeline.phantom import load_truth, make_phantom_study
    from pipeline.reconstruct import ReconstructParams, reconstruct, write_reconstruction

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
        wait(app, 300, until=lambda: ws._task is None)
        ws.tendon_from_outlines()
        ws.export_points()
        ws.select_slice(4)
        ws.view.plotter.camera.Azimuth(-30)
        ws.view.plotter.camera.Elevation(10)
        wait(app, 1.0)
        out = ROOT / "docs" / "screenshots" / "slicer.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        ws.grab().save(str(out))
        from PIL import Image

        Image.open(out).convert("RGB").quantize(colors=192).save(out, optimize=True)
        ws.close_workspace()
    print(out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
