"""The main job writes every figure and a report whose numbers come from the run."""

import re

from jointdyn import report


def test_reproduce_writes_figures_and_report(tmp_path):
    path = report.reproduce(tmp_path)
    text = path.read_text()
    for number in (2, 3, 4, 6, 7, 8):
        figure = tmp_path / f"figure_{number}.png"
        assert figure.stat().st_size > 10_000, figure
        assert f"figure_{number}.png" in text
    # the exact integrator's energy residuals reported for the four Fig. 2 cases are at round-off
    residuals = [float(x) for x in re.findall(r"exact: energy residual \|  \| (-?[0-9.e+-]+)", text)]
    assert len(residuals) == 4 and max(abs(r) for r in residuals) < 1e-12
    assert "3.1626" in text
