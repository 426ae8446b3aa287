"""The benchmark's own arithmetic (its timings are not tested: they are printed by `jointdyn bench`)."""

import numpy as np
import pytest

from jointdyn import benchmark, examples
from jointdyn.results import Extrema, TimeResponse


def _response(values):
    times = np.arange(1, len(values) + 1, dtype=float)
    return TimeResponse(method="test", dof_names=("x1",), t_end=10.0,
                        extrema=(Extrema(times=times, values=np.asarray(values, dtype=float)),),
                        events=(), rest_position=None, final_sliders=np.zeros(0), energy=None)


def test_extrema_error_pairs_extrema_and_refuses_mismatched_counts():
    reference = _response([1.0, -0.8, 0.6])
    assert benchmark.extrema_error(reference, _response([1.0, -0.7, 0.6]), 2.0) == pytest.approx(0.05)
    assert benchmark.extrema_error(reference, _response([1.0, -0.8]), 1.0) == 0.0  # one extremum short: paired part
    assert benchmark.extrema_error(reference, _response([1.0]), 1.0) == np.inf


def test_scaling_chain_is_lightly_damped_and_loaded_to_the_slip_force():
    model = benchmark._chain(200, 20)
    s = model.structure
    omega = np.sqrt(np.min(np.linalg.eigvalsh(s.stuck_stiffness())))  # unit masses
    zeta = s.damping[0, 0] / (2 * omega)
    assert zeta == pytest.approx(0.01, rel=1e-9)
    forces = s.joints[0].stiffness * (s.connections @ model.initial_displacement - s.release_sliders(model.initial_displacement))
    assert np.allclose(np.abs(forces), [j.slip_force for j in s.joints])
    assert s.n_joints == 20


def test_scaling_rows_fit_and_plot(tmp_path, monkeypatch):
    monkeypatch.setattr(benchmark, "SCALING_CHAINS", ((10, 1), (100, 4), (150, 6)))
    monkeypatch.setattr(benchmark, "SCALING_TRUSSES", ((2, 1), (8, 2), (12, 2)))
    rows, data = benchmark.scaling_rows(tmp_path, periods=0.2)
    assert [p[0] for p in data["chain"]] == [10, 100, 150]
    assert all(p[2] > 0 and p[3] > 0 for family in data.values() for p in family)
    fits = [row for row in rows if row.method.startswith("fitted exponent")]
    assert len(fits) == 2 and all("time ~ n^" in row.accuracy for row in fits)
    assert (tmp_path / "scaling.png").stat().st_size > 1000
    table = benchmark.format_table(rows)
    assert "150 DOF / 6 J" in table


def test_agreement_rows_compare_the_two_references(monkeypatch):
    monkeypatch.setattr(benchmark, "AGREEMENT_CASES", (("chain 10 DOF/2 J", lambda: benchmark._chain(10, 2), 3.0),))
    exact, modal = benchmark.agreement_rows()
    assert exact.method == "exact" and modal.method == "stuck-modal"
    error = float(modal.accuracy.split("mode 1 err ")[1].split(";")[0])
    assert error < 1e-5  # the two methods are independent: their first-mode extrema agree
    assert "DOFs paired" in modal.accuracy and "x faster than exact" in modal.ratio


def test_interleaved_best_takes_turns_and_reports_time_per_call():
    import time

    order = []
    runs = {"a": (lambda: order.append("a"), 2), "b": (lambda: (order.append("b"), time.sleep(0.002)), 3)}
    best = benchmark.interleaved_best(runs, rounds=2)
    assert order == ["a", "a", "b", "b", "b"] * 2
    assert best["b"] >= 0.002 and 0 < best["a"] < best["b"]


@pytest.mark.parametrize("eps", examples.FIGURE_2_EPS)
def test_speed_bound_is_the_same_motion_as_the_exact_method(eps):
    from jointdyn import benchmark_speed
    from jointdyn.simulate import simulate

    model = examples.single_dof(eps)
    bound = benchmark_speed.closed_form_bound(*benchmark_speed._sdf_parameters(model), 200.0)
    exact = simulate(model, 200.0).extrema[0]
    assert len(bound) == len(exact)
    np.testing.assert_allclose([b[0] for b in bound], exact.times, rtol=0, atol=1e-10)
    np.testing.assert_allclose([b[1] for b in bound], exact.values, rtol=0, atol=1e-12)


def test_speed_opensees_row_reaches_its_accuracy():
    from jointdyn import benchmark_speed
    from jointdyn.simulate import simulate

    make = benchmark_speed._opensees()
    if make is None:
        pytest.skip("the optional opensees package is not installed")
    model = examples.single_dof(0.5)
    parameters = benchmark_speed._sdf_parameters(model)
    exact = simulate(model, 60.0).extrema[0]
    dt, error = benchmark_speed.opensees_at_accuracy(make, parameters, 60.0, exact)
    assert error <= 1e-4 and dt < 0.2


def test_swing_map_time_errors_tell_agreement_from_a_miss():
    assert benchmark._time_error(None, None) != benchmark._time_error(None, None)  # NaN: neither reached
    assert benchmark._time_error(2.0, None) == np.inf
    assert benchmark._time_error(2.2, 2.0) == pytest.approx(0.1)
    assert benchmark._worst([float("nan"), -0.3, 0.1]) == -0.3
    assert benchmark._fmt_pct(float("nan")) == "not reached (both)"


def test_swing_map_case_rows_measure_the_map_against_the_reference():
    rows = benchmark.swing_map_case_rows("chain", lambda: benchmark._ground_chain(4, (0, 2)), "exact")
    methods = [row.method for row in rows]
    assert any(m.startswith("swing-map [") for m in methods) and any(m.startswith("swing-map (map) [map]") for m in methods)
    envelope = next(row for row in rows if row.method == "swing-map: modal envelope err")
    assert float(envelope.accuracy.split()[0]) <= 0.05 and envelope.met in ("yes", "no")
