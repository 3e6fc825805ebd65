"""Errors become dialogs only here, at the GUI's edge."""

from __future__ import annotations

import logging
import re
import traceback
from contextlib import contextmanager

from PySide6.QtCore import Qt
from PySide6.QtWidgets import QApplication, QMessageBox, QWidget

from pipeline.errors import MuscleBenchError

log = logging.getLogger("musclebench")

#: The last message shown, for tests and the status bar.
last_error: str | None = None


_SLICE_INDEX = re.compile(r"\b(slices?) (\d+)(?:( and | to | or )(\d+))?\b|\((\d+)\.\.(\d+)\)")


def one_based_slices(message: str) -> str:
    """An error message's 0-based slice numbers counted from 1: "slice N",
    "slices N and M" (or "to", "or") and index ranges "(0..N)".

    For the pipeline's errors about a study's slices, shown where the
    window counts slices from 1. Stricter than the slice editor's
    ``one_based_message``: an error may say "between 0 and 1" of something else.
    """

    def shift(m: re.Match) -> str:
        if m.group(5) is not None:
            return f"({int(m.group(5)) + 1}..{int(m.group(6)) + 1})"
        second = f"{m.group(3)}{int(m.group(4)) + 1}" if m.group(4) else ""
        return f"{m.group(1)} {int(m.group(2)) + 1}{second}"

    return _SLICE_INDEX.sub(shift, message)


def show_error(parent: QWidget | None, title: str, exc: BaseException | str) -> QMessageBox:
    """Show ``exc`` in a window-modal message box that does not block the event loop."""
    global last_error
    if isinstance(exc, BaseException) and not isinstance(exc, (MuscleBenchError, OSError)):
        text = (
            f"This is a bug in MuscleBench, not in your input ({type(exc).__name__}: {exc}). The log has the details."
        )
        log.error("%s\n%s", title, "".join(traceback.format_exception(exc)))
    else:
        text = str(exc)
    last_error = text
    box = QMessageBox(QMessageBox.Icon.Warning, title, text, QMessageBox.StandardButton.Ok, parent)
    box.setWindowModality(Qt.WindowModality.WindowModal)
    box.setAttribute(Qt.WidgetAttribute.WA_DeleteOnClose)
    box.open()
    return box


@contextmanager
def error_dialog(parent: QWidget | None, title: str, *, wait_cursor: bool = False):
    """Run the block; show any error in a dialog instead of raising it."""
    if wait_cursor:
        QApplication.setOverrideCursor(Qt.CursorShape.WaitCursor)
    try:
        yield
    except Exception as exc:  # noqa: BLE001 - the GUI must keep running
        show_error(parent, title, exc)
    finally:
        if wait_cursor:
            QApplication.restoreOverrideCursor()
