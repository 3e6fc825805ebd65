"""Output folders that appear whole or not at all.

A folder of outputs (an imported study, a phantom, a model's time series) is
built in a hidden sibling ``.NAME.XXXXXXXX.partial`` and renamed into place
when every file is written; a failure removes the sibling, so a failed run
leaves nothing behind.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from pipeline.errors import MuscleBenchError


def _replaceable(folder: Path, suffixes: tuple[str, ...]) -> bool:
    return all(p.is_file() and not p.is_symlink() and p.suffix.lower() in suffixes for p in folder.iterdir())


@contextmanager
def staged_folder(out: str | Path, *, replaces: tuple[str, ...] = ()) -> Iterator[Path]:
    """Build the folder ``out`` in a hidden sibling, renamed to ``out`` at the end.

    Parameters
    ----------
    out : path
        Must not exist, or be an empty folder, or (with ``replaces``) a
        folder holding only files with those suffixes (a previous run's
        outputs), which the new folder replaces.
    replaces : tuple of str, keyword-only
        Suffixes (``".vtp"``) of the files a previous run of the same writer
        leaves, which may be replaced.

    Yields
    ------
    Path
        The staging folder to write into. When the block raises, it is
        removed and ``out`` is as it was.
    """
    out = Path(out)
    if out.is_symlink() or (out.exists() and not out.is_dir()):
        raise MuscleBenchError(f"{out}: expected a folder to write into, got a file or a link")
    old = out.is_dir() and any(out.iterdir())
    if old and not (replaces and _replaceable(out, replaces)):
        kinds = f"one holding only {', '.join(replaces)} files" if replaces else "an empty one"
        raise MuscleBenchError(f"{out}: expected a new folder or {kinds}; choose another folder")
    out.parent.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    try:
        yield staging
        os.chmod(staging, 0o777 & ~_umask())
        if old:
            aside = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".old", dir=out.parent))
            os.rename(out, aside / out.name)
            os.rename(staging, out)
            shutil.rmtree(aside, ignore_errors=True)
        else:
            if out.exists():
                out.rmdir()
            os.rename(staging, out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask
