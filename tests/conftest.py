"""Shared fixtures: the paper's single-DOF models."""

import pytest

from jointdyn import examples


@pytest.fixture(params=examples.FIGURE_2_EPS, ids=lambda eps: f"eps={eps}")
def figure_2_model(request):
    return examples.single_dof(request.param)
