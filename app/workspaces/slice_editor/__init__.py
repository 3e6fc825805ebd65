"""The slice editor workspace: outline muscles in the three steps of the thesis."""

from app.workspaces.slice_editor.messages import load_catalogue, one_based_message, study_muscles
from app.workspaces.slice_editor.toolbar import STEPS, TOOLS
from app.workspaces.slice_editor.workspace import SliceEditorWorkspace
from pipeline.outline.annotations import load_tendon_colour

__all__ = [
    "STEPS",
    "TOOLS",
    "SliceEditorWorkspace",
    "load_catalogue",
    "load_tendon_colour",
    "one_based_message",
    "study_muscles",
]
