"""The Library tab: every ``.points`` file of the study with its planes,
length and volume, and the library posed in 3D at a chosen stretch."""

from app.workspaces.library.workspace import LibraryWorkspace

__all__ = ["LibraryWorkspace"]
