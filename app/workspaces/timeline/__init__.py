"""The timeline workspace: a ``.points`` library played through the muscle model."""

from app.workspaces.timeline.jobs import default_plotted_slices, plot_measures
from app.workspaces.timeline.workspace import TimelineWorkspace

__all__ = ["TimelineWorkspace", "default_plotted_slices", "plot_measures"]
