"""What C and C++ libraries print to file descriptor 2, kept off the terminal (urdfdom's parse
errors, Ray's core retrying a cluster it cannot reach): the command line's errors are one
line of its own, and the library's words go into that line where they say more."""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from collections.abc import Iterator


@contextlib.contextmanager
def captured(lines: list[str]) -> Iterator[None]:
    """Keep what is written to file descriptor 2 meanwhile off the terminal, and append it
    to ``lines``, one string a line (Python's own ``sys.stderr`` is flushed first)."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        try:
            os.dup2(sink.fileno(), 2)
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines.extend(sink.read().decode("utf-8", "replace").splitlines())
