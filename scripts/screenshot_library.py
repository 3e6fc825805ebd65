"""The Library tab on a phantom study whose points/ folder holds a small
synthetic library: ``docs/screenshots/library.png``."""

import tempfile
from pathlib import Path

from shots import open_window, save, wait

from pipeline.model.synthetic_library import write_synthetic_library
from pipeline.phantom.generate import make_phantom_study


def main() -> None:
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication([])
    with tempfile.TemporaryDirectory() as tmp:
        study = make_phantom_study(Path(tmp) / "study", seed=0, slices=16, size=200)
        write_synthetic_library(study.points_dir, 7)
        window = open_window(study)
        tabs = window.tabs
        index = next(i for i in range(tabs.count()) if tabs.tabText(i) == "Library")
        tabs.setCurrentIndex(index)
        wait(app, lambda: hasattr(tabs.widget(index), "table"), timeout=60)
        library = tabs.widget(index)
        wait(app, lambda: library.table.rowCount() >= 7, timeout=60)
        library.table.selectRow(2)
        wait(app, timeout=3.0)
        save(window, "library.png")
        window.close()


if __name__ == "__main__":
    main()
