"""The progress protocol: ``progress(done, total)``, called by long-running functions as they go.

Library functions never draw progress bars; they accept ``progress=None``
or a callable ``progress(done, total)`` (work done so far and the total, in
the function's own units: points of a sweep, steps of a report, ...). The
command line turns it into a bar on stderr.
"""

from __future__ import annotations


class Steps:
    """Counts the steps of a known total and reports each to a ``progress(done, total)`` callable.

    Called with no argument (or a count), it is the step callback the
    functions doing the work take.
    """

    def __init__(self, total: int, progress=None, done: int = 0):
        if progress is not None and not callable(progress):
            raise TypeError(f"`progress` must be None or a callable progress(done, total), got "
                            f"{type(progress).__name__}")
        self.total, self.progress, self.done = int(total), progress, int(done)
        if self.progress is not None:
            self.progress(self.done, self.total)

    def __call__(self, count: int = 1) -> None:
        self.done += count
        if self.progress is not None:
            self.progress(self.done, self.total)
