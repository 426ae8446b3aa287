"""The README's Python API example runs as written, and its results are physically sound."""

import re
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def python_api_block() -> str:
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Python API", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, flags=re.S)
    assert match, "the README's Python API section has no python block"
    return match.group(1)


def test_the_python_api_example_runs(capsys, monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace = {}
    exec(compile(python_api_block(), "README.md", "exec"), namespace)
    out = capsys.readouterr().out
    exact, aa, best = namespace["exact"], namespace["aa"], namespace["best"]
    # the exact integrator conserves energy to round-off; the estimate has the model's two modes
    assert abs(exact.energy.relative_residual) < 1e-12
    assert [mode.label for mode in aa.modes] == ["mode 1", "mode 2"] and aa.modes[0].omega < aa.modes[1].omega
    # the optimum is inside its search range and damps mode 2 more than the model as given
    low, high = best.bounds[0]
    assert low < best.slip_forces[0] < high
    assert best.modes_after[1].zeta > best.modes_before[1].zeta
    assert "mode 2: " in out and "amplitude-averaging (physical)" in out
    assert np.isfinite(best.objective)
