"""numba's on-disk cache for pathfollow's kernels, stamped with all of their sources at once.

numba stamps a cached kernel with the content hash of the one file that defines it. A kernel
that calls a function of another module compiles that function into itself, so after an edit
of that other module the cache still matches and the old code runs: an edit of the joint
position barrier in ``control/limits.py`` left the step compiled in ``control/step.py`` with
the old barrier, silently, until the caches were deleted by hand.

:class:`PackageCacheLocator` keeps numba's own place for the cache (``__pycache__`` beside
the source) and numba's index and invalidation, and replaces the stamp: one hash of every
module of the package that uses numba (their paths relative to the package and their
contents). An edit of any of them recompiles every kernel once; a packed copy of the same
sources (the wheel, ``make wheel``) has the same stamp, so the caches it ships still load.
:func:`install` puts it first in numba's list of locators; the package does so before any of
its kernels is defined. If numba's internals have moved, numba's own stamps stay in use.
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

PACKAGE = Path(__file__).resolve().parent


def package_stamp(root: Path = PACKAGE) -> str:
    """The sha256 of every ``.py`` file under ``root`` that mentions numba: its path relative
    to ``root`` and its bytes, in path order."""
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        text = path.read_bytes()
        if b"numba" not in text:
            continue
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(text).digest())
    return digest.hexdigest()


@functools.cache
def _stamp_once() -> str:
    return package_stamp()  # once a process: the sources do not change under a run


def _numba(*names: str):
    """The first of ``names`` that numba's caching module has (its names lost or gained a
    leading underscore between releases), or None."""
    from numba.core import caching

    return next((getattr(caching, n) for n in names if hasattr(caching, n)), None)


_Base = _numba("InTreeCacheLocator", "_InTreeCacheLocator")

if _Base is not None:

    class PackageCacheLocator(_Base):  # type: ignore[misc,valid-type]
        """numba's in-tree locator for pathfollow's own files, with :func:`package_stamp`."""

        def get_source_stamp(self):
            return _stamp_once()

        @classmethod
        def from_function(cls, py_func, py_file):
            try:
                inside = Path(py_file).resolve().is_relative_to(PACKAGE)
            except OSError:
                inside = False
            if not inside:
                return None
            return super().from_function(py_func, py_file)


def install() -> bool:
    """Put :class:`PackageCacheLocator` first in numba's locators (once); False when numba's
    internals do not have the list it goes into."""
    impl = _numba("CacheImpl", "_CacheImpl")
    classes = getattr(impl, "_locator_classes", None)
    if _Base is None or not isinstance(classes, list):
        return False
    if PackageCacheLocator not in classes:
        classes.insert(0, PackageCacheLocator)
    return True
