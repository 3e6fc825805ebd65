"""The MuscleBench main window: opens a study and hosts the workspaces."""

from __future__ import annotations

import dataclasses
import gc
import importlib
import os
import sys
from pathlib import Path

from PySide6.QtCore import QByteArray, QSettings, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QApplication,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMessageBox,
    QTabWidget,
    QWidget,
)

from app.document import StudyDocument
from app.errors import error_dialog
from app.shortcuts import shortcut, show_shortcuts
from app.workspaces import WORKSPACES
from pipeline.io.lock import open_session, session_holder_text
from pipeline.io.study import Study, is_study

ORGANISATION = "MuscleBench"
APPLICATION = "MuscleBench"
MAX_RECENT = 8
#: The smallest window: it fits a 1366x768 laptop screen with a panel and a title bar.
MINIMUM_SIZE = (1024, 640)
#: Redo's keys: the one the README names and the one other programs use.
REDO_KEYS = ("Ctrl+Shift+Z", "Ctrl+Y")


def data_dir() -> Path:
    """Where MuscleBench keeps its own files (the built-in phantom study).

    ``$MUSCLEBENCH_DATA`` overrides ``$XDG_DATA_HOME/musclebench``.
    """
    if os.environ.get("MUSCLEBENCH_DATA"):
        return Path(os.environ["MUSCLEBENCH_DATA"])
    base = Path(os.environ.get("XDG_DATA_HOME") or Path.home() / ".local" / "share")
    return base / "musclebench"


def default_phantom(seed: int = 0) -> Study:
    """The built-in synthetic phantom study, generated on first use."""
    from pipeline.phantom.generate import make_phantom_study

    root = data_dir() / f"phantom-seed{seed}"
    if is_study(root):
        return Study.load(root)
    print(f"musclebench: generating the synthetic phantom study in {root} ...", file=sys.stderr)
    return make_phantom_study(root, seed=seed)


def settings() -> QSettings:
    return QSettings(ORGANISATION, APPLICATION)


def recent_studies(s: QSettings | None = None) -> list[str]:
    """The remembered study folders, most recent first.

    QSettings gives a one-entry list back as a plain string (INI files
    keep no type), so a string is one entry, not a sequence of characters.
    """
    value = (s or settings()).value("recent_studies")
    if value is None:
        return []
    if isinstance(value, str):
        value = [value]
    return [str(v) for v in value if v]


def uses_slices(ws: QWidget) -> bool:
    """True when workspace ``ws`` shows one slice of the stack at a time."""
    return any(c.__name__ == "SlicesWorkspace" for c in type(ws).__mro__)


class _PendingTab(QWidget):
    """A tab whose workspace is built when the tab is first opened."""

    def __init__(self, module_name: str, class_name: str, parent: QWidget | None = None):
        super().__init__(parent)
        self.module_name = module_name
        self.class_name = class_name


class MainWindow(QMainWindow):
    """The workbench: File menu, one tab per workspace, a status bar that
    tells what is under the cursor."""

    def __init__(self, study: Study | None = None, parent: QWidget | None = None):
        super().__init__(parent)
        self.setWindowTitle("MuscleBench")
        self.document: StudyDocument | None = None
        self.workspaces: list[QWidget] = []
        self.tabs = QTabWidget(self)
        self.tabs.setDocumentMode(True)
        self.tabs.currentChanged.connect(self._on_tabs_current_changed)
        self.setCentralWidget(self.tabs)
        self.cursor_label = QLabel(self)
        self.statusBar().addPermanentWidget(self.cursor_label)
        self._build_menus()
        self._restore_geometry()
        if study is not None:
            self.set_study(study)

    # -- menus ------------------------------------------------------------
    def _build_menus(self) -> None:
        file_menu = self.menuBar().addMenu("&File")
        self._add_action(file_menu, "&Open study...", self._on_open_triggered, QKeySequence.StandardKey.Open)
        self._add_action(file_menu, "&New study from import...", self._on_import_triggered, "Ctrl+Shift+N")
        self._add_action(file_menu, "Open the synthetic &phantom", self._on_phantom_triggered)
        self.recent_menu = file_menu.addMenu("&Recent studies")
        self.recent_menu.aboutToShow.connect(self._fill_recent_menu)
        file_menu.addSeparator()
        from app.labels_actions import LabelActions

        self.labels = LabelActions(self)
        self._add_action(file_menu, "Import &labels...", self.labels.choose_import)
        self._add_action(file_menu, "Import PNG &masks...", lambda: self.labels.choose_import(folder=True))
        self._add_action(file_menu, "&Export labels...", self.labels.choose_export)
        file_menu.addSeparator()
        self._add_action(file_menu, "&Quit", self.close, QKeySequence.StandardKey.Quit)

        self.edit_menu = self.menuBar().addMenu("&Edit")
        self.slice_menu = self.menuBar().addMenu("&Slice")
        self.slice_actions = [
            self._add_action(
                self.slice_menu, "&Previous slice", lambda: self._step_slice(-1), shortcut("previous_slice")
            ),
            self._add_action(self.slice_menu, "&Next slice", lambda: self._step_slice(1), shortcut("next_slice")),
        ]
        self.workspace_menus: list = []
        self.help_menu = self.menuBar().addMenu("&Help")
        self._add_action(self.help_menu, "&Keyboard shortcuts", lambda: show_shortcuts(self), shortcut("shortcuts"))
        self._add_action(self.help_menu, "&About MuscleBench", self._on_about_triggered)

    def _add_action(self, menu, text, slot, shortcut=None) -> QAction:
        action = QAction(text, self)
        if shortcut is not None:
            action.setShortcut(QKeySequence(shortcut))
        action.triggered.connect(slot)
        menu.addAction(action)
        return action

    # -- study ------------------------------------------------------------
    def set_study(self, study: Study) -> None:
        """Show ``study`` and remember it.

        The first tab's workspace is built at once, the others when their
        tab is first opened (so start-up imports no 3D library). It is
        built before the old study closes, so a study that cannot be shown
        (a slice image that does not decode) raises and leaves the current
        study open as it was.
        """
        session, study = self._take_session(study)
        document = StudyDocument(study, self)
        try:
            first = self._make_workspace(document, *WORKSPACES[0][:2])
        except BaseException:
            document.deleteLater()
            if session is not None:
                session.release()
            raise
        self._release_session()
        self._session = session
        self._show_read_only(study.read_only)

        for ws in self.workspaces:
            if hasattr(ws, "close_workspace"):
                ws.close_workspace()
        pages = [self.tabs.widget(i) for i in range(self.tabs.count())]
        self.tabs.blockSignals(True)
        self.tabs.clear()
        for page in pages:
            page.deleteLater()
        for menu in self.workspace_menus:
            self.menuBar().removeAction(menu.menuAction())
        self.workspace_menus = []
        self.edit_menu.clear()
        if self.document is not None:
            self.document.deleteLater()
        self.document = document
        self.workspaces = []

        undo = document.undo_stack.createUndoAction(document, "&Undo")
        undo.setShortcut(QKeySequence.StandardKey.Undo)
        redo = document.undo_stack.createRedoAction(document, "&Redo")
        redo.setShortcuts([QKeySequence(k) for k in REDO_KEYS])
        self.edit_menu.addActions([undo, redo])
        document.message.connect(lambda text: self.statusBar().showMessage(text, 8000))

        for module_name, class_name, title in WORKSPACES:
            self.tabs.addTab(_PendingTab(module_name, class_name, self.tabs), title)
        self._install_workspace(0, first)
        self.tabs.setCurrentIndex(0)
        self.tabs.blockSignals(False)
        self._on_tabs_current_changed(0)
        synthetic = "  [synthetic]" if study.synthetic else ""
        read_only = "  [read-only]" if study.read_only else ""
        self.setWindowTitle(f"{study.name}{synthetic}{read_only} - MuscleBench")
        self.statusBar().showMessage(
            f"{study.root}: {study.n_slices} slices of {study.shape[1]}x{study.shape[0]} px, "
            f"{study.pixel_mm:g} mm pixels, {study.slice_spacing_mm:g} mm apart",
            10000,
        )
        self._remember(study.root)

    def _make_workspace(self, document: StudyDocument, module_name: str, class_name: str) -> QWidget:
        cls = getattr(importlib.import_module(module_name), class_name)
        return cls(document, self.tabs)

    def _install_workspace(self, index: int, ws: QWidget) -> None:
        """Put the built workspace ``ws`` in tab ``index`` in place of its placeholder."""
        page = self.tabs.widget(index)
        title = self.tabs.tabText(index)
        blocked = self.tabs.blockSignals(True)
        current = self.tabs.currentIndex()
        self.tabs.removeTab(index)
        self.tabs.insertTab(index, ws, title)
        self.tabs.setCurrentIndex(current)
        self.tabs.blockSignals(blocked)
        page.deleteLater()
        ws.setFocusPolicy(Qt.FocusPolicy.ClickFocus)
        if uses_slices(ws):
            ws.setFocusProxy(ws.view)
        if hasattr(ws, "statusText"):
            ws.statusText.connect(lambda text, ws=ws: self._on_workspace_status(ws, text))
        for menu in getattr(ws, "menus", lambda: [])():
            self.menuBar().insertMenu(self.help_menu.menuAction(), menu)
            self.workspace_menus.append(menu)
        self.workspaces = [w for i in range(self.tabs.count()) if not isinstance(w := self.tabs.widget(i), _PendingTab)]

    def build_tab(self, index: int) -> QWidget | None:
        """The workspace of tab ``index``, built now if it was not; None when it cannot be built."""
        page = self.tabs.widget(index)
        if not isinstance(page, _PendingTab):
            return page
        ws = None
        with error_dialog(self, f"Cannot open the {self.tabs.tabText(index)} tab", wait_cursor=True):
            ws = self._make_workspace(self.document, page.module_name, page.class_name)
            self._install_workspace(index, ws)
        return ws

    def _on_tabs_current_changed(self, index: int) -> None:
        ws = self.build_tab(index) if index >= 0 else None
        on = ws is not None and uses_slices(ws)
        for action in self.slice_actions:
            action.setEnabled(on)
        if ws is not None:
            ws.setFocus(Qt.FocusReason.OtherFocusReason)

    def _step_slice(self, step: int) -> None:
        if self.document is not None:
            self.document.step_slice(step)

    def keyPressEvent(self, event) -> None:
        """Up and Down step the slices wherever in a slice workspace no widget took them."""
        ws = self.tabs.currentWidget()
        step = {Qt.Key.Key_Up: -1, Qt.Key.Key_Down: 1}.get(event.key())
        if step is not None and ws is not None and uses_slices(ws) and not event.modifiers():
            self._step_slice(step)
            event.accept()
            return
        super().keyPressEvent(event)

    def _on_workspace_status(self, ws: QWidget, text: str) -> None:
        if self.tabs.currentWidget() is ws:
            self.cursor_label.setText(text)

    def open_study(self, path: str | Path) -> bool:
        """Open the study at ``path``; errors go to a dialog. True when opened."""
        opened = False
        with error_dialog(self, "Cannot open study", wait_cursor=True):
            self.set_study(Study.load(path))
            opened = True
        return opened

    def workspace(self, cls_name: str) -> QWidget | None:
        """The workspace of class ``cls_name`` (or a subclass), built now if its tab was not opened yet."""
        found = next((w for w in self.workspaces if cls_name in (c.__name__ for c in type(w).__mro__)), None)
        if found is not None:
            return found
        for i in range(self.tabs.count()):
            page = self.tabs.widget(i)
            if isinstance(page, _PendingTab) and page.class_name == cls_name:
                return self.build_tab(i)
        return None

    def _remember(self, root: Path) -> None:
        s = settings()
        root = str(Path(root).resolve())
        recent = [r for r in recent_studies(s) if r != root]
        s.setValue("recent_studies", [root, *recent][:MAX_RECENT])
        s.setValue("last_study", root)

    def _fill_recent_menu(self) -> None:
        self.recent_menu.clear()
        for root in recent_studies():
            action = self.recent_menu.addAction(root)
            action.triggered.connect(lambda _=False, r=root: self.open_study(r))
        if self.recent_menu.isEmpty():
            self.recent_menu.addAction("(none yet)").setEnabled(False)

    # -- slots ------------------------------------------------------------
    def _on_open_triggered(self) -> None:
        path = QFileDialog.getExistingDirectory(self, "Open a study folder")
        if path:
            self.open_study(path)

    def _on_import_triggered(self) -> None:
        from app.import_dialog import ImportDialog

        dialog = ImportDialog(self)
        if dialog.exec():
            with error_dialog(self, "Cannot import", wait_cursor=True):
                self.set_study(dialog.run_import())

    def _on_phantom_triggered(self) -> None:
        with error_dialog(self, "Cannot make the phantom", wait_cursor=True):
            self.set_study(default_phantom())

    def _on_about_triggered(self) -> None:
        QMessageBox.about(
            self,
            "About MuscleBench",
            "MuscleBench turns colour cryosection photographs into measured, "
            "dynamic muscle models (after Levine 1997).",
        )

    # -- settings ---------------------------------------------------------
    def _restore_geometry(self) -> None:
        s = settings()
        geometry = s.value("geometry")
        if isinstance(geometry, QByteArray) and not geometry.isEmpty():
            self.restoreGeometry(geometry)
        else:
            self.resize(1400, 900)
        state = s.value("window_state")
        if isinstance(state, QByteArray) and not state.isEmpty():
            self.restoreState(state)

    def closeEvent(self, event) -> None:
        s = settings()
        s.setValue("geometry", self.saveGeometry())
        s.setValue("window_state", self.saveState())
        for ws in self.workspaces:
            if hasattr(ws, "close_workspace"):
                ws.close_workspace()
        self._release_session()
        super().closeEvent(event)

    def _take_session(self, study: Study):
        """Become the study's one editing window: ``(lock, study)``, or
        ``(None, a read-only copy of study)`` naming the window that edits it."""
        if (
            getattr(self, "_session", None) is not None
            and Path(self._session.root).resolve() == Path(study.root).resolve()
        ):
            return self._session, study  # the same study again: keep this window's session
        session, holder = open_session(study.root)
        if session is None:
            return None, dataclasses.replace(study, read_only=f"{session_holder_text(holder)} has it open for editing")
        self.destroyed.connect(lambda *_, lock=session: lock.release())
        return session, study

    def _release_session(self) -> None:
        if getattr(self, "_session", None) is not None:
            self._session.release()
            self._session = None

    def _show_read_only(self, reason: str) -> None:
        """The banner of a study another window is editing: nothing here is saved."""
        if not hasattr(self, "read_only_banner"):
            self.read_only_banner = QLabel(self)
            self.read_only_banner.setStyleSheet("background: #ffd54f; color: black; padding: 6px; font-weight: bold;")
            bar = self.addToolBar("Read-only")
            bar.setObjectName("read_only_bar")
            bar.setMovable(False)
            bar.addWidget(self.read_only_banner)
            self._read_only_bar = bar
        self.read_only_banner.setText(f"Read-only: {reason}. Edits here are not saved; close the other window to edit.")
        self._read_only_bar.setVisible(bool(reason))


def initial_study(path: str | None) -> Study:
    """The study to open: ``path``, else the last one, else the phantom."""
    if path:
        return Study.load(path)
    last = settings().value("last_study")
    if last and is_study(last):
        try:
            return Study.load(last)
        except ValueError as exc:
            print(f"musclebench: cannot reopen {last}: {exc}", file=sys.stderr)
    return default_phantom()


def run_gui(path: str | None = None) -> int:
    """Open the workbench on ``path`` (see :func:`initial_study`)."""
    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setOrganizationName(ORGANISATION)
    app.setApplicationName(APPLICATION)
    study = initial_study(path)
    window = MainWindow(study)
    window.show()
    freeze_startup_objects()
    return app.exec()


def freeze_startup_objects() -> None:
    """Exempt every object alive now (modules, Qt, VTK and matplotlib
    wrappers, the window) from Python's full garbage collections.

    A full collection walks every tracked object; with the libraries of a
    workbench loaded that took 100-190 ms, a visible stall in the middle of a
    playback, while the objects made after start-up take a few ms. Objects
    frozen here are still freed by reference counting; only cycles among
    them are never collected, and start-up makes few worth collecting.
    """
    gc.collect()
    gc.freeze()
