"""Run directories that are never half-written, never silently overwritten, and never take a
user's own folder with them.

Everything is written into a hidden sibling directory first, which is renamed into place
only when the run has finished writing. Every run directory holds a marker file,
:data:`MARKER`; ``--force`` replaces only a directory that is empty or a previous run (it
holds nothing but the files a run writes), never one with anything else in it.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import PathfollowError

#: the file that marks a directory as one pathfollow wrote
MARKER = ".pathfollow-run"
#: what a run directory holds (runs from before the marker are recognised by these alone)
RUN_FILES = frozenset({
    "summary.json", "trajectory.csv", "scenario.json", "top_view.png", "view_3d.png",
    "joints.png", "virtual_outputs.png", "iso9283.png", "animation.gif", "path-vs-trajectory.png",
    MARKER,
})  # fmt: skip
#: a run's bag folder (``--bag``, ``pathfollow export``) and what it holds
BAG = "bag"


class RunDirError(PathfollowError):
    """The output directory exists (and ``--force`` was not given) or cannot be made."""


def is_run_directory(folder: Path) -> bool:
    """True when ``folder`` holds nothing but what pathfollow writes: a run's files (with
    or without the marker: runs from before it have none), or folders that are runs (a
    demo). A user's file inside makes it not a run, so that ``--force`` never deletes it."""
    entries = list(folder.iterdir())
    return bool(entries) and all(
        (e.is_file() and e.name in RUN_FILES)
        or (e.is_dir() and (is_bag_directory(e) if e.name == BAG else is_run_directory(e)))
        for e in entries
    )


def is_bag_directory(folder: Path) -> bool:
    """True when ``folder`` holds nothing but a rosbag2's metadata.yaml and MCAP files."""
    return all(e.is_file() and (e.name == "metadata.yaml" or e.suffix == ".mcap")
               for e in folder.iterdir())  # fmt: skip


@contextlib.contextmanager
def signals_held() -> Iterator[None]:
    """Ctrl-C and SIGTERM wait until the block is done (they are taken, and raised, as it
    ends): for writing a run's log whole."""
    held = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, held)


@contextlib.contextmanager
def run_directory(
    out: str | Path, force: bool = False, made: bool = True, key: str = "--out"
) -> Iterator[Path]:
    """Yield a staging directory; on success it replaces ``out``, on failure (an error, an
    interrupt, a termination signal) it vanishes and ``out`` is left as it was.

    With ``made=False`` the staging path yielded does not exist yet, for writers that create
    their folder themselves (a bag), and no run marker is written into it.
    """
    target = Path(out)
    check_target(target, force, key)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        holder = Path(tempfile.mkdtemp(prefix=f".{target.name}.", dir=target.parent))
    except OSError as exc:
        blocking = next((p for p in target.parents if p.exists() and not p.is_dir()), None)
        why = exc.strerror if blocking is None else f"{str(blocking)!r} is a file"
        raise RunDirError(f"{key}: cannot create {str(target)!r} ({why})") from None
    staging = holder if made else holder / target.name
    try:
        yield staging
        if made:
            (staging / MARKER).write_text("a run directory written by pathfollow\n")
    except BaseException as exc:
        interrupted = not isinstance(exc, Exception)  # Ctrl-C, a termination signal, exit
        if interrupted:  # a second signal waits until the staging folder is gone
            with signals_held():
                shutil.rmtree(holder, ignore_errors=True)
        else:
            shutil.rmtree(holder, ignore_errors=True)
        raise
    if target.exists():
        old = target.with_name(f".{target.name}.old")
        shutil.rmtree(old, ignore_errors=True)
        target.rename(old)
        staging.rename(target)
        shutil.rmtree(old, ignore_errors=True)
    else:
        staging.rename(target)
    if not made:
        holder.rmdir()


def check_target(target: Path, force: bool, key: str = "--out") -> None:
    """Refuse, before anything runs, an ``--out`` that cannot be written or replaced."""
    shown = str(target)
    if not target.name or target.name in (".", "..") or _holds_cwd(target):
        raise RunDirError(
            f"{key}: {shown!r} is (or contains) the current directory; a run is written as a "
            "new folder: give its name, e.g. --out runs/e90"
        )
    if not target.exists():
        return
    if not target.is_dir():
        raise RunDirError(f"{key}: {shown!r} exists and is not a directory")
    if not force:
        raise RunDirError(f"{key}: {shown!r} already exists; choose another or add --force")
    try:
        empty = not any(target.iterdir())
        ours = empty or (
            is_bag_directory(target) if target.name == BAG else is_run_directory(target)
        )
    except OSError as exc:
        raise RunDirError(f"{key}: cannot read {shown!r} ({exc.strerror})") from None
    if not ours:
        raise RunDirError(
            f"{key}: {shown!r} exists and is not a pathfollow run (it holds files a run does not "
            "write); --force replaces only a previous run: choose another folder"
        )


def _holds_cwd(target: Path) -> bool:
    try:
        here = Path(os.getcwd()).resolve()
    except OSError:
        return False
    resolved = target.resolve()
    return resolved == here or resolved in here.parents
