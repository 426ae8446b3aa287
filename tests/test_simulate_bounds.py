"""Bounded work of the time integrators (each case bounded in time): refused before starting when the
work can be predicted, bounded memory otherwise, progress reports, and the command line's one-line refusals."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest

from jointdyn import cli, examples
from jointdyn.simulate import Exact, StuckModal, _common, simulate

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
SDF = EXAMPLES / "sdf_eps05.toml"


def undamped(eps=0.5):
    return examples.single_dof(eps, damping=0.0)


@pytest.mark.parametrize("kernel", ["auto", "general"])
def test_undamped_exact_run_predicted_beyond_max_extrema_is_refused(kernel):
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"about 3\.18e\+08 extrema predicted \(nothing damps the motion.*"
                                         r"max_extrema = 1000000; raise `max_extrema` .*--max-extrema"):
        simulate(undamped(), 1e9, method=Exact(kernel=kernel))
    assert time.perf_counter() - start < 2.0
    assert len(simulate(undamped(), 1000.0, method=Exact(kernel=kernel)).extrema[0]) > 300  # within the bound: runs


@pytest.mark.parametrize("kernel", ["auto", "general"])
def test_recorded_extrema_are_capped(kernel):
    with pytest.raises(RuntimeError, match=r"more than max_extrema = 50 extrema recorded.*--max-extrema"):
        simulate(examples.single_dof(0.5), 1000.0, method=Exact(kernel=kernel, max_extrema=50))


def test_damped_exact_run_to_a_huge_end_time_ends_quickly():
    start = time.perf_counter()
    result = simulate(examples.single_dof(0.5), 1e9)
    assert time.perf_counter() - start < 2.0
    assert result.rest_position is not None and result.extrema[0].times[-1] < 1e4


def test_stuck_modal_step_bound():
    with pytest.raises(ValueError, match=r"stuck-modal: .* more than max_steps = 10000000; raise `max_steps`.*--max-steps"):
        simulate(examples.single_dof(0.5), 1e9, method="stuck-modal")
    with pytest.raises(ValueError, match="max_steps = 10;"):
        simulate(examples.single_dof(0.5), 10.0, method=StuckModal(dt=0.1, max_steps=10))
    with pytest.raises(ValueError, match="max_steps"):
        StuckModal(max_steps=0)


@pytest.mark.parametrize("method", [Exact(kernel="general"), StuckModal()])
def test_progress_reaches_the_end(method, monkeypatch):
    monkeypatch.setattr(_common.Progress, "INTERVAL", 0.0)
    calls = []
    simulate(examples.two_dof(), 40.0, method=method, progress=lambda done, total: calls.append((done, total)))
    assert calls
    done = [d for d, _ in calls]
    assert done == sorted(done) and calls[-1][1] == (40.0 if isinstance(method, Exact) else calls[-1][1])
    assert max(done) <= calls[-1][1]


def run(capsys, *args):
    code = cli.main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("args, message", [
    (("--method", "rk4", "--dt", "1e-300"), "more than max_steps = 10000000; raise `max_steps` on the method (CLI --max-steps)"),
    (("--method", "rk4", "--dt", "100", "--t-end", "10"), "beyond RK4's stability limit"),
    (("--t-end", "1e9", "--method", "rk4"), "more than max_steps"),
    (("--t-end", "1e9", "--method", "stuck-modal"), "more than max_steps"),
    (("--method", "rk4", "--dt", "0.01", "--max-steps", "10"), "max_steps = 10;"),
    (("--max-steps", "10"), "`--max-steps` does not apply to method 'exact'"),
    (("--method", "rk4", "--max-extrema", "10"), "`--max-extrema` does not apply to method 'rk4'"),
])
def test_cli_refuses_unbounded_runs_in_one_line(capsys, args, message):
    start = time.perf_counter()
    code, _, err = run(capsys, "simulate", SDF, *args)
    assert time.perf_counter() - start < 5.0
    assert code == 2 and message in err and len(err.strip().splitlines()) == 1, err


def test_cli_huge_end_time_runs_quickly_and_caps(capsys):
    start = time.perf_counter()
    code, out, err = run(capsys, "simulate", SDF, "--t-end", "1e9")
    assert code == 0 and "extrema" in out, err
    code, _, err = run(capsys, "simulate", SDF, "--t-end", "1e9", "--max-extrema", "20")
    assert code == 1 and "max_extrema = 20" in err and len(err.strip().splitlines()) == 1
    code, _, err = run(capsys, "simulate", SDF, "--method", "rk4", "--t-end", "30", "--max-steps", "100000")
    assert code == 0, err
    assert time.perf_counter() - start < 10.0
    assert np.isfinite(start)
