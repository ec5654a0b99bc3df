"""Progress reporting kept out of the library.

Library functions accept an optional ``progress(done, total, label)`` callable
and never print; the command line passes :func:`stderr_progress`.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable

Progress = Callable[[int, int, str], None]


def stderr_progress(min_interval: float = 0.5) -> Progress:
    """A progress callback that writes ``label: done/total`` lines to stderr, throttled."""
    last = [0.0]

    def report(done: int, total: int, label: str = "") -> None:
        now = time.monotonic()
        if done < total and now - last[0] < min_interval:
            return
        last[0] = now
        sys.stderr.write(f"  {label} {done}/{total}\n")
        sys.stderr.flush()

    return report


def no_progress(done: int, total: int, label: str = "") -> None:
    """A progress callback that does nothing."""
