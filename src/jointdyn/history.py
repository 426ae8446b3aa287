"""Sampled time histories: displacement, velocity, slider positions and joint forces.

:func:`sample_history` runs :func:`jointdyn.simulate.simulate` and returns,
at a uniform sampling step, the displacement and velocity of every DOF and
the slider position and force of every joint; :meth:`History.write` saves
them as CSV, ``.npz`` or Parquet (with pyarrow).

The simulators return displacements and velocities at output times but not
the slider history, so it is rebuilt here, exactly for Jenkins joints: a
Jenkins slider is the play (backlash) operator of its joint's stretch
``e = b @ x`` with half-width ``x_crit = slip_force / stiffness``::

    s(t_k) = min(max(s(t_{k-1}), e(t_k) - x_crit), e(t_k) + x_crit),    f = k (e - s)

This is exact if the time grid holds every instant where a slip ends (a
turning point of ``e`` while slipping): in between, ``e`` is monotone while
the joint slips and ``s`` is constant while it sticks. Those instants are
the ``stick`` events of the integration, so the model is integrated twice,
the second time with output at the sampling times and at every event time.
"""

from __future__ import annotations

import csv
import io as _text_io
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jointdyn import _validate, output
from jointdyn.structure import Model

#: File types :meth:`History.write` knows, by suffix.
FORMATS = (".csv", ".npz", ".parquet")


@dataclass(frozen=True)
class History:
    """A sampled transient.

    Attributes
    ----------
    time : ndarray, shape (n_times,)
        Sampling times, uniform from 0 (time).
    dof_names : tuple of str
    displacement, velocity : ndarray, shape (n_dof, n_times)
        (length, length/time).
    joint_names : tuple of str
    slider_names : tuple of str
        One per Jenkins element (:meth:`~jointdyn.structure.Structure.joint_elements`):
        the joint's name for a joint of one element, ``"<joint>.<k>"`` (from 1) otherwise.
    slider : ndarray, shape (n_elements, n_times)
        Slider positions (length).
    joint_force : ndarray, shape (n_joints, n_times)
        ``k_j (b_j @ x - s_j)`` (force); ``|f| <= slip_force`` up to round-off.
    """

    time: np.ndarray
    dof_names: tuple
    displacement: np.ndarray
    velocity: np.ndarray
    joint_names: tuple
    slider: np.ndarray
    joint_force: np.ndarray
    slider_names: tuple = ()

    @property
    def n_times(self) -> int:
        return int(self.time.size)

    def columns(self, dofs=None) -> dict:
        """Named columns, ``time`` first, then ``displacement:<dof>``, ``velocity:<dof>``,
        ``slider:<joint>``, ``joint_force:<joint>``.

        Parameters
        ----------
        dofs : sequence of str or None
            DOF names to include (default: all).
        """
        if dofs is None:
            rows = range(len(self.dof_names))
        else:
            unknown = [name for name in dofs if name not in self.dof_names]
            if unknown:
                raise ValueError(f"`dofs`: no DOF named {unknown[0]!r}")
            rows = [self.dof_names.index(name) for name in dofs]
        out = {"time": self.time}
        for quantity, array in (("displacement", self.displacement), ("velocity", self.velocity)):
            for i in rows:
                out[f"{quantity}:{self.dof_names[i]}"] = array[i]
        for k, name in enumerate(self.slider_names or self.joint_names):
            out[f"slider:{name}"] = self.slider[k]
        for j, name in enumerate(self.joint_names):
            out[f"joint_force:{name}"] = self.joint_force[j]
        return out

    def write(self, path, dofs=None) -> None:
        """Write the history to `path`: ``.csv``, ``.npz`` or ``.parquet`` (needs pyarrow).

        Through :func:`jointdyn.output.write`, so the file is never half
        written (see :meth:`encode` for the contents).
        """
        output.write(path, self.encode(Path(path).suffix, dofs))

    def encode(self, suffix: str, dofs=None) -> bytes:
        """The file contents for a ``.csv``, ``.npz`` or ``.parquet`` (needs pyarrow) file.

        CSV values keep full double precision (``%.17g``); ``.npz`` holds
        the arrays of this object (and ``dof_names``, ``joint_names``),
        restricted to `dofs` if given.
        """
        if suffix not in FORMATS:
            raise ValueError(f"history file must end in {', '.join(FORMATS)}, got {suffix!r}")
        columns = self.columns(dofs)
        if suffix == ".csv":
            text = _text_io.StringIO()
            writer = csv.writer(text, lineterminator="\n")
            writer.writerow(list(columns))
            table = np.column_stack(list(columns.values()))
            writer.writerows([[f"{value:.17g}" for value in row] for row in table])
            return text.getvalue().encode("utf-8")
        if suffix == ".npz":
            rows = [self.dof_names.index(name) for name in dofs] if dofs is not None else list(
                range(len(self.dof_names)))
            buffer = _text_io.BytesIO()
            np.savez_compressed(buffer, time=self.time, dof_names=np.array([self.dof_names[i] for i in rows]),
                                displacement=self.displacement[rows], velocity=self.velocity[rows],
                                joint_names=np.array(self.joint_names), slider=self.slider,
                                slider_names=np.array(self.slider_names or self.joint_names),
                                joint_force=self.joint_force)
            return buffer.getvalue()
        try:
            import pyarrow
            import pyarrow.parquet
        except ImportError:
            raise ImportError("writing .parquet needs pyarrow: pip install 'jointdyn[parquet]'") from None
        sink = pyarrow.BufferOutputStream()
        pyarrow.parquet.write_table(pyarrow.table({key: pyarrow.array(value) for key, value in columns.items()}), sink)
        return sink.getvalue().to_pybytes()


def play(stretch: np.ndarray, x_crit: np.ndarray, initial: np.ndarray) -> np.ndarray:
    """Play (backlash) operator: Jenkins slider positions along a stretch history.

    Parameters
    ----------
    stretch : ndarray, shape (n_sliders, n_times)
        ``e_j(t_k)`` (length); column 0 is the state of `initial`.
    x_crit : ndarray, shape (n_sliders,)
        Half-width ``slip_force / stiffness`` (length).
    initial : ndarray, shape (n_sliders,)
        Slider positions at ``t_0`` (length).

    Returns
    -------
    ndarray, shape (n_sliders, n_times)
        ``s_k = clip(s_{k-1}, e_k - x_crit, e_k + x_crit)``, ``s_0 = initial``.
    """
    sliders = np.empty_like(stretch)
    current = np.array(initial, dtype=float)
    sliders[:, 0] = current
    for k in range(1, stretch.shape[1]):
        current = np.minimum(np.maximum(current, stretch[:, k] - x_crit), stretch[:, k] + x_crit)
        sliders[:, k] = current
    return sliders


def sample_times(t_end: float, sample_dt: float) -> np.ndarray:
    """``0, dt, 2 dt, ...`` up to `t_end` (included when it is a multiple of `dt` to round-off)."""
    t_end = _validate.positive("t_end", t_end)
    sample_dt = _validate.positive("sample_dt", sample_dt)
    count = int(np.floor(t_end / sample_dt * (1.0 + 1e-12))) + 1
    if count > 10_000_000:
        raise ValueError(f"`sample_dt` = {sample_dt} gives {count} samples; at most 10,000,000")
    return np.minimum(np.arange(count) * sample_dt, t_end)


def sample_history(model: Model, t_end: float, sample_dt: float, method="exact", modes=None, extrema_dofs="all",
                   force=None):
    """Integrate `model` and sample its displacement, velocity, sliders and joint forces.

    Parameters
    ----------
    model : Model
        Structure (Jenkins joints) and initial displacement (length).
    t_end : float
        End time (time), > 0.
    sample_dt : float
        Sampling step (time), > 0; samples at ``0, dt, 2 dt, ... <= t_end``.
    method, modes, extrema_dofs, force
        As for :func:`jointdyn.simulate.simulate` (`force`: a harmonic load
        ``F cos(omega t)``, or None for free motion).

    Returns
    -------
    response : TimeResponse
        Of the second integration; its own history (``time``,
        ``displacement``, ``velocity``) is at the samples and the event times.
    history : History
        At the samples only.

    Notes
    -----
    See the module docstring: the slider positions are the play operator of
    the joints' stretches on a grid that includes every stick/slip event, so
    they are exact for the exact method (to round-off); for RK4 and
    stuck-modal they are as accurate as those methods' events.
    """
    from jointdyn.simulate import simulate

    if not isinstance(model, Model):
        raise TypeError(f"`model` must be a Model, got {type(model).__name__}")
    samples = sample_times(t_end, sample_dt)
    structure = model.structure
    if structure.n_joints:
        first = simulate(model, t_end, method=method, extrema_dofs=[], force=force)
        events = np.array([event.time for event in first.events if 0.0 < event.time <= t_end])
        grid = np.union1d(samples, events)
    else:
        grid = samples
    response = simulate(model, t_end, method=method, output_times=grid, modes=modes, extrema_dofs=extrema_dofs,
                        force=force)
    at_samples = np.searchsorted(grid, samples)
    elements = structure.joint_elements()
    stretch = elements.connections @ response.displacement
    sliders = play(stretch, elements.slip_force / elements.stiffness, elements.release(model.initial_displacement))
    force = np.zeros((structure.n_joints, grid.size))
    np.add.at(force, elements.joint, elements.stiffness[:, None] * (stretch - sliders))
    arrays = {"time": samples, "displacement": response.displacement[:, at_samples],
              "velocity": response.velocity[:, at_samples], "slider": sliders[:, at_samples],
              "joint_force": force[:, at_samples]}
    for array in arrays.values():
        array.setflags(write=False)
    counts = np.bincount(elements.joint, minlength=structure.n_joints)
    slider_names, seen = [], np.zeros(structure.n_joints, dtype=int)
    for j in elements.joint:
        seen[j] += 1
        name = structure.joints[j].name
        slider_names.append(name if counts[j] == 1 else f"{name}.{seen[j]}")
    history = History(dof_names=structure.dof_names, joint_names=tuple(joint.name for joint in structure.joints),
                      slider_names=tuple(slider_names), **arrays)
    return response, history
