"""Heavy modules imported when first used, so that ``import jointdyn`` and the command line start fast.

``linalg()`` is :mod:`scipy.linalg` (about 0.1-0.3 s to import); a
single-DOF exact run never needs it.
"""

from __future__ import annotations


def linalg():
    """:mod:`scipy.linalg`, imported on the first call."""
    import scipy.linalg

    return scipy.linalg
