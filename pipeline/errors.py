"""One family of errors for everything MuscleBench rejects.

A :class:`MuscleBenchError` means bad input and nothing else: the GUI shows
its message in a dialog and the CLI prints it on stderr and exits 2. It
derives from :class:`ValueError`, so callers that only know the standard
library still catch it. Any other exception is a bug (a traceback, exit 1).
Cancellation is not an error of the input: :class:`CancelledError` stands
apart from both.
"""

from __future__ import annotations

from pathlib import Path


class MuscleBenchError(ValueError):
    """Bad input: a broken file, a wrong size, NaN, an empty outline..."""


class FormatError(MuscleBenchError):
    """A file that cannot be read, with the file and line where it went wrong.

    The message reads ``FILE:LINE: expected ..., got ...`` (the line is left
    out when the problem is the file as a whole).
    """

    def __init__(self, path: str | Path, line: int | None, message: str):
        self.path = str(path)
        self.line = line
        self.detail = message
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: {message}")


class CancelledError(Exception):
    """Long work stopped by the user; nothing was written."""
