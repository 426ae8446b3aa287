"""The harmonic load :class:`~jointdyn.forcing.HarmonicForce`: vector, time values, validation."""

import numpy as np
import pytest

from jointdyn.forcing import HarmonicForce


def test_harmonic_force_vector_and_validation():
    force = HarmonicForce({"x2": 0.5, "x1": -0.1}, omega=2.0)
    np.testing.assert_array_equal(force.vector(("x1", "x2", "x3")), [-0.1, 0.5, 0.0])
    np.testing.assert_allclose(force.at(("x1", "x2"), [0.0, np.pi / 2.0]), [[-0.1, 0.1], [0.5, -0.5]], atol=1e-15)
    assert force.scaled(2.0).to_dict() == {"x2": 1.0, "x1": -0.2}
    assert HarmonicForce([0.0, 2.0]).to_dict(("a", "b")) == {"b": 2.0}
    with pytest.raises(ValueError, match="unknown DOF 'x9'"):
        HarmonicForce({"x9": 1.0}).vector(("x1",))
    with pytest.raises(ValueError, match="amplitudes"):
        HarmonicForce({"x1": 0.0})
    with pytest.raises(ValueError, match=r"amplitudes\['x1'\]"):
        HarmonicForce({"x1": float("nan")})
    with pytest.raises(TypeError, match="amplitudes"):
        HarmonicForce({1: 1.0})
    with pytest.raises(ValueError, match="omega"):
        HarmonicForce({"x1": 1.0}, omega=-1.0)
    with pytest.raises(ValueError, match="has 2 entries"):
        HarmonicForce([1.0, 0.0]).vector(("x1",))
    with pytest.raises(ValueError, match="no `omega`"):
        HarmonicForce({"x1": 1.0}).at(("x1",), 0.0)

