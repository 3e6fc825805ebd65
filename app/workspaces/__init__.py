"""The workspaces of the main window, in tab order.

Each entry names a module, a ``QWidget`` subclass built as
``cls(document, parent)`` and the tab's text, so the window can show every
tab and build (and import) a workspace only when its tab is first opened.
The class may define ``title`` (the tab's text when built on its own),
``shortcut`` (a key to switch to it), ``menus() -> list[QMenu]`` and
``close_workspace()``.
"""

WORKSPACES = [
    ("app.workspaces.slice_editor", "SliceEditorWorkspace", "Outline"),
    ("app.workspaces.reconstruct", "ReconstructWorkspace", "Surface"),
    ("app.workspaces.slicer", "SlicerWorkspace", "Slice planes"),
    ("app.workspaces.library", "LibraryWorkspace", "Library"),
    ("app.workspaces.timeline", "TimelineWorkspace", "Timeline"),
]
