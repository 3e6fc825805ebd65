"""The MuscleBench application: main window, workspaces, undo commands, CLI."""
