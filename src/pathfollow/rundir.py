"""Run directories that are never half-written and never silently overwritten.

Everything is written into a hidden sibling directory first, which is renamed into place
only when the run has finished writing.
"""

from __future__ import annotations

import contextlib
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import PathfollowError


class RunDirError(PathfollowError):
    """The output directory exists (and ``--force`` was not given) or cannot be made."""


@contextlib.contextmanager
def run_directory(out: str | Path, force: bool = False) -> Iterator[Path]:
    """Yield a staging directory; on success it replaces ``out``, on failure it vanishes."""
    target = Path(out)
    if target.exists() and not force:
        raise RunDirError(f"--out: {str(target)!r} already exists; choose another or add --force")
    if target.exists() and not target.is_dir():
        raise RunDirError(f"--out: {str(target)!r} exists and is not a directory")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        raise RunDirError(f"--out: cannot create {str(target)!r} ({exc.strerror})") from None
    try:
        yield staging
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if target.exists():
        old = target.with_name(f".{target.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        target.rename(old)
        staging.rename(target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        staging.rename(target)
