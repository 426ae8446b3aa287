"""jointdyn: transient response of structures whose damping is dominated by friction joints.

Deployable trusses, bolted assemblies, friction dampers: a linear structure
(mass, stiffness, damping) with hysteretic joints (Jenkins, measured from
loops, or any :class:`~jointdyn.joints.base.Joint`), released from a
quasi-static push. The package answers

- the exact free decay (:func:`simulate`, event-driven with closed-form
  phases; ``method="stuck-modal"`` scales to many DOF and joints);
- fast estimates (:func:`estimate`: the Half-Cycle and Amplitude Averaging
  methods of Foelsche, Griffin and Bielak, single DOF and modal);
- design questions (:func:`optimize`, :func:`verify`: the slip force, i.e.
  normal load, that damps a mode best; :func:`compare`: every method
  against the exact one);
- the steady forced response (:func:`forced_response`: harmonic balance
  with continuation in frequency and stability, or a synthesis from a
  backbone, for a :class:`HarmonicForce`).

A typical task::

    import jointdyn

    model = jointdyn.load_model("examples/two_dof.toml")
    exact = jointdyn.simulate(model)                    # 30 periods of the lowest stuck mode
    aa = jointdyn.estimate(model, method="amplitude-averaging")
    best = jointdyn.optimize(model, "J1", "friction-damping-ratio", mode=2)

Modes are numbered from 1 (``mode=1`` is the lowest), in arguments, labels
and JSON. Units are the user's consistent set throughout.

``simulate``, ``estimate``, ``optimize`` and ``compare`` are modules that
can be called as their main function (``jointdyn.simulate(model)`` is
``jointdyn.simulate.simulate(model)``; ``jointdyn.simulate.RK4`` is the RK4
method). The names below are imported when first used, so ``import
jointdyn`` is cheap.
"""

from __future__ import annotations

import importlib

#: Public name -> the module that defines it.
_EXPORTS = {
    "load_model": "jointdyn.io",
    "Model": "jointdyn.structure",
    "Structure": "jointdyn.structure",
    "Joint": "jointdyn.joints.base",
    "JenkinsJoint": "jointdyn.joints.jenkins",
    "MeasuredJoint": "jointdyn.joints.measured",
    "simulate": "jointdyn.simulate",
    "estimate": "jointdyn.estimate",
    "optimize": "jointdyn.optimize",
    "verify": "jointdyn.optimize",
    "compare": "jointdyn.compare",
    "forced_response": "jointdyn.forced",
    "HarmonicForce": "jointdyn.forcing",
    "examples": "jointdyn.examples",
}

__all__ = ["__version__", *_EXPORTS]


def _version() -> str:
    from importlib import metadata  # read when asked: importing it costs more than the rest of the package face

    try:
        return metadata.version("jointdyn")
    except metadata.PackageNotFoundError:  # running from a source tree that is not installed
        return "0+unknown"


def __getattr__(name: str):
    if name == "__version__":
        return _version()
    if name in _EXPORTS:
        module = importlib.import_module(_EXPORTS[name])
        return module if module.__name__ == f"jointdyn.{name}" else getattr(module, name)
    raise AttributeError(f"module 'jointdyn' has no attribute {name!r}")


def __dir__():
    return sorted(__all__)
