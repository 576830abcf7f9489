"""numba's on-disk cache for pathfollow's kernels, stamped with all of their sources at once.

numba stamps a cached kernel with the content hash of the one file that defines it. A kernel
that calls a function of another module compiles that function into itself, so after an edit
of that other module the cache still matches and the old code runs: an edit of the joint
position barrier in ``control/limits.py`` left the step compiled in ``control/step.py`` with
the old barrier, silently, until the caches were deleted by hand.

:data:`LOCATORS` keep numba's own places for the cache (``NUMBA_CACHE_DIR`` when set, else
``__pycache__`` beside the source) and numba's index and invalidation, and replace the
stamp: one hash of every module of the package that uses numba (their paths relative to the
package and their contents). An edit of any of them recompiles every kernel once; a packed
copy of the same sources (the wheel, ``make wheel``) has the same stamp, so the caches it
ships still load. :func:`install` puts them first in numba's list of locators; the package
does so before any of its kernels is defined. If numba's internals have moved, numba's own
stamps stay in use.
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


class _PackageStamp:
    """A numba locator's behaviour for pathfollow's own files, with :func:`package_stamp`
    (mixed in before one of numba's locators, whose place for the cache it keeps)."""

    def get_source_stamp(self):
        return _stamp_once()

    @classmethod
    def from_function(cls, py_func, py_file):
        try:
            inside = Path(py_file).resolve().is_relative_to(PACKAGE)
        except OSError:
            inside = False
        return super().from_function(py_func, py_file) if inside else None


def _locators() -> list[type]:
    """numba's file-backed locators, in numba's order (``NUMBA_CACHE_DIR`` when it is set,
    else beside the source, else the user's cache directory), each with the package's stamp."""
    made = []
    for names in (("UserProvidedCacheLocator", "_UserProvidedCacheLocator"),
                  ("InTreeCacheLocator", "_InTreeCacheLocator"),
                  ("UserWideCacheLocator", "_UserWideCacheLocator")):  # fmt: skip
        base = _numba(*names)
        if base is not None:
            made.append(type("Package" + names[0], (_PackageStamp, base), {}))
    return made


LOCATORS = _locators()


def install() -> bool:
    """Put :data:`LOCATORS` first in numba's list of locators (once); False when numba's
    internals do not have the list they go into."""
    impl = _numba("CacheImpl", "_CacheImpl")
    classes = getattr(impl, "_locator_classes", None)
    if not LOCATORS or not isinstance(classes, list):
        return False
    if LOCATORS[0] not in classes:
        classes[:0] = LOCATORS
    return True
