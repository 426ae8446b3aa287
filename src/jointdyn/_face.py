"""Subpackages that are also their main function: ``jointdyn.simulate(model)`` calls ``jointdyn.simulate.simulate``.

``simulate``, ``estimate``, ``optimize`` and ``compare`` name both a module
(with its method classes and helpers) and the function a user calls most.
Making the module callable keeps both spellings working whatever was
imported first: ``jointdyn.simulate(model)`` and ``jointdyn.simulate.RK4``.
"""

from __future__ import annotations

import sys
import types


def make_callable(module_name: str, function) -> None:
    """Let the module `module_name` be called as `function`."""

    class CallableModule(types.ModuleType):
        def __call__(self, *args, **kwargs):
            return function(*args, **kwargs)

    sys.modules[module_name].__class__ = CallableModule
