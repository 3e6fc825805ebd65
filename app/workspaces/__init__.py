"""The workspaces of the main window, in tab order.

Each entry names a module and a ``QWidget`` subclass built as
``cls(document, parent)``; it may define ``title`` (the tab's text),
``shortcut`` (a key to switch to it), ``menus() -> list[QMenu]`` and
``close_workspace()``.
"""

WORKSPACES = [
    ("app.workspaces.slice_editor", "SliceEditorWorkspace"),
    ("app.workspaces.reconstruct", "ReconstructWorkspace"),
    ("app.workspaces.slicer", "SlicerWorkspace"),
    ("app.workspaces.timeline", "TimelineWorkspace"),
]
