"""Measured joints: loops -> table -> interpolated describing function, and loop CSV files.

The reference is the Jenkins closed form (paper, Eqs. 4-6): loops sampled
from a Jenkins joint must give back its describing function, with the
convergence orders stated in the docstrings (quadrature ``n^-2`` in points
per loop; interpolation ``h^3`` where the curves are smooth and ``h^1.5``
across the slip onset, where ``k_d - F_c/B ∝ (B - x_crit)^(3/2)``).
"""

from dataclasses import FrozenInstanceError

import numpy as np
import pytest

from jointdyn.joints import describing
from jointdyn.joints.base import Joint
from jointdyn.joints.jenkins import JenkinsJoint
from jointdyn.joints.loops_csv import read_loops_csv, write_loops_csv
from jointdyn.joints.measured import MeasuredJoint, jenkins_loops

STIFFNESS = 2.0
SLIP_FORCE = 3.0  # x_crit = 1.5
X_CRIT = SLIP_FORCE / STIFFNESS


@pytest.fixture
def jenkins():
    return JenkinsJoint("bolt", STIFFNESS, SLIP_FORCE)


@pytest.fixture
def measured(jenkins):
    return MeasuredJoint.from_loops("bolt", jenkins_loops(jenkins, np.linspace(0.5, 8.0, 16) * X_CRIT, 801))


def fitted_order(steps, errors):
    """Slope of log(error) against log(step)."""
    return np.polyfit(np.log(steps), np.log(errors), 1)[0]


def max_error(joint, reference, amplitude):
    """Largest error of ``(F_c, F_s)`` over `amplitude`, in units of the reference's slip force."""
    got_c, got_s = joint.fourier_coefficients(amplitude)
    want_c, want_s = reference.fourier_coefficients(amplitude)
    scale = reference.slip_force
    return np.max(np.abs(got_c - want_c)) / scale, np.max(np.abs(got_s - want_s)) / scale


def closed_form_table(jenkins, amplitudes, name="table"):
    """A measured joint built from the exact coefficients: isolates the interpolation error."""
    in_phase, quadrature = jenkins.fourier_coefficients(amplitudes)
    return MeasuredJoint(name, amplitudes, in_phase, quadrature, peak_force=jenkins.slip_force)


# -- the model -------------------------------------------------------------------------
def test_measured_joint_is_a_joint(measured):
    assert isinstance(measured, Joint)
    assert measured.stuck_stiffness == pytest.approx(STIFFNESS, rel=1e-12)
    assert measured.slip_force == pytest.approx(SLIP_FORCE, rel=1e-15)
    assert measured.linear_limit == pytest.approx(X_CRIT, rel=1e-4)
    assert measured.amplitude_range == pytest.approx((0.5 * X_CRIT, 8.0 * X_CRIT))
    with pytest.raises(FrozenInstanceError):
        measured.load_scale = 2.0
    with pytest.raises(ValueError):
        measured.amplitudes[0] = 1.0  # read-only table


def test_reproduces_the_jenkins_closed_form(measured, jenkins):
    at_nodes = max_error(measured, jenkins, measured.amplitudes)
    assert max(at_nodes) < 2e-5
    between = max_error(measured, jenkins, np.linspace(0.0, 8.0 * X_CRIT, 2001))
    assert between[0] < 0.05  # F_c: worst just above the slip onset (order 1.5 there)
    assert between[1] < 2e-5  # F_s: E(B) is linear above x_crit and PCHIP keeps it exact
    scalar = measured.fourier_coefficients(3.0)
    assert isinstance(scalar[0], float) and isinstance(scalar[1], float)


def test_convergence_in_points_per_loop(jenkins):
    """Quadrature error at the measured amplitudes: second order in the phase step."""
    amplitudes = np.linspace(0.6, 8.0, 12) * X_CRIT
    counts = np.array([50, 200, 800, 3200])
    errors = []
    for n in counts:
        joint = MeasuredJoint.from_loops("bolt", jenkins_loops(jenkins, amplitudes, int(n)))
        errors.append(max(max_error(joint, jenkins, joint.amplitudes)))
    order = -fitted_order(counts, errors)
    assert 1.8 < order < 2.3, (errors, order)
    assert errors[-1] < 2e-6


def test_convergence_in_number_of_amplitudes_smooth_range(jenkins):
    """Above the onset ``k(B)`` is smooth: PCHIP is third order; ``E(B)`` is linear, hence exact."""
    counts = np.array([9, 17, 33, 65])
    steps = 6.5 * X_CRIT / (counts - 1)
    check = np.linspace(1.5, 8.0, 1001) * X_CRIT
    errors_c, errors_s = [], []
    for n in counts:
        joint = closed_form_table(jenkins, np.linspace(1.5, 8.0, n) * X_CRIT)
        error_c, error_s = max_error(joint, jenkins, check)
        errors_c.append(error_c)
        errors_s.append(error_s)
    order = fitted_order(steps, errors_c)
    assert 2.7 < order < 3.8, (errors_c, order)
    assert errors_c[-1] < 5e-5
    assert max(errors_s) < 1e-13


def test_convergence_in_number_of_amplitudes_across_the_onset(jenkins):
    """Across the slip onset ``k_d - k ∝ (B - x_crit)^1.5`` limits the order to 1.5.

    The grids keep ``x_crit`` at the same place relative to the nodes (midway
    between two), so the error is the asymptotic one; the onset itself is
    found exactly from the secant of ``E``.
    """
    counts = np.array([15, 30, 60, 120])
    steps = 7.5 * X_CRIT / counts
    check = np.linspace(0.5, 8.0, 3001) * X_CRIT
    errors_c, errors_s = [], []
    for n, h in zip(counts, steps):
        joint = closed_form_table(jenkins, 0.5 * X_CRIT + h * (np.arange(n) + 0.5))
        assert joint.linear_limit == pytest.approx(X_CRIT, rel=1e-12)
        inside = check[check <= joint.amplitude_range[1]]
        error_c, error_s = max_error(joint, jenkins, inside)
        errors_c.append(error_c)
        errors_s.append(error_s)
    order = fitted_order(steps, errors_c)
    assert 1.35 < order < 1.9, (errors_c, order)
    assert max(errors_s) < 1e-13


def test_end_to_end_accuracy_table(jenkins):
    """Loops (points per loop) and amplitudes together: both error sources add up."""
    check = np.linspace(1.5, 8.0, 501) * X_CRIT
    coarse = MeasuredJoint.from_loops("bolt", jenkins_loops(jenkins, np.linspace(1.5, 8.0, 9) * X_CRIT, 51))
    fine = MeasuredJoint.from_loops("bolt", jenkins_loops(jenkins, np.linspace(1.5, 8.0, 33) * X_CRIT, 801))
    assert max(max_error(fine, jenkins, check)) < 0.1 * max(max_error(coarse, jenkins, check))
    assert max(max_error(fine, jenkins, check)) < 3e-4


# -- slip onset and the ends of the range ------------------------------------------------------
def test_linear_limit_from_jenkins_loops_is_x_crit(jenkins):
    for n in (201, 801, 3201):
        loops = jenkins_loops(jenkins, np.array([0.4, 0.8, 1.3, 1.9, 2.6]) * X_CRIT, n)
        joint = MeasuredJoint.from_loops("bolt", loops)
        assert joint.linear_limit == pytest.approx(X_CRIT, rel=20.0 / n**2)  # O(n^-2), like the energies


def test_below_range_when_the_lowest_loop_is_stuck(jenkins):
    joint = closed_form_table(jenkins, np.array([0.5, 2.0, 3.0, 4.0]) * X_CRIT)
    amplitude = np.array([0.0, 0.1, 0.3, 0.5, 0.9]) * X_CRIT
    in_phase, quadrature = joint.fourier_coefficients(amplitude)
    np.testing.assert_allclose(in_phase, STIFFNESS * amplitude, rtol=1e-14)
    np.testing.assert_array_equal(quadrature, 0.0)
    # the onset comes from the secant through the first two dissipating loops
    assert joint.linear_limit == pytest.approx(X_CRIT, rel=1e-12)
    assert describing.dissipated_energy(joint, 0.99 * X_CRIT) == 0.0


def test_below_range_when_every_loop_dissipates(jenkins):
    """No evidence of a linear range: ``E ∝ B^3`` below the lowest loop, ``linear_limit = 0``."""
    joint = closed_form_table(jenkins, np.array([2.0, 3.0, 4.0]) * X_CRIT)
    assert joint.linear_limit == 0.0
    low = 2.0 * X_CRIT
    energy_low = describing.dissipated_energy(jenkins, low)
    amplitude = np.array([0.25, 0.5, 0.999999, 1.0]) * low
    energy = describing.dissipated_energy(joint, amplitude)
    np.testing.assert_allclose(energy, energy_low * (amplitude / low) ** 3, rtol=1e-12)
    stiffness = describing.equivalent_stiffness(joint, amplitude)
    np.testing.assert_allclose(stiffness, joint.stuck_stiffness, rtol=1e-14)
    assert joint.stuck_stiffness == pytest.approx(jenkins.fourier_coefficients(low)[0] / low)
    assert joint.fourier_coefficients(0.0) == (0.0, 0.0)


def test_linear_limit_rules_at_the_edges(jenkins):
    linear = closed_form_table(jenkins, np.array([0.2, 0.5, 0.9]) * X_CRIT)
    assert linear.linear_limit == pytest.approx(0.9 * X_CRIT)
    np.testing.assert_array_equal(linear.fourier_coefficients(np.linspace(0, 0.9 * X_CRIT, 7))[1], 0.0)
    one_dissipating = closed_form_table(jenkins, np.array([0.5, 0.8, 1.6]) * X_CRIT)
    assert one_dissipating.linear_limit == pytest.approx(0.8 * X_CRIT)  # no secant: the last stuck loop


def test_interpolant_is_shape_preserving(measured):
    amplitude = np.linspace(0.0, measured.amplitude_range[1], 4001)
    stiffness = describing.equivalent_stiffness(measured, amplitude)
    energy = describing.dissipated_energy(measured, amplitude)
    assert np.all(np.diff(stiffness) <= 1e-12) and np.all(stiffness <= measured.stuck_stiffness * (1 + 1e-12))
    assert np.all(np.diff(energy) >= -1e-12) and np.all(energy >= 0.0)


def test_above_range_raises(measured):
    top = measured.amplitude_range[1]
    measured.fourier_coefficients(top)  # the top itself is measured
    with pytest.raises(ValueError, match=r"outside the measured range \[0\.75, 12\]"):
        measured.fourier_coefficients([1.0, 1.01 * top])
    with pytest.raises(ValueError, match="amplitude"):
        measured.fourier_coefficients(-1.0)


# -- Coulomb similarity --------------------------------------------------------------------
@pytest.mark.parametrize("factor", [0.5, 2.0, 3.7])
def test_with_slip_force_matches_a_scaled_jenkins_joint(measured, factor):
    scaled = measured.with_slip_force(factor * SLIP_FORCE)
    reference = JenkinsJoint("bolt", STIFFNESS, factor * SLIP_FORCE)
    assert scaled.load_scale == pytest.approx(factor)
    assert scaled.slip_force == pytest.approx(factor * SLIP_FORCE)
    assert scaled.stuck_stiffness == measured.stuck_stiffness
    assert scaled.linear_limit == pytest.approx(factor * measured.linear_limit)
    assert scaled.amplitude_range == pytest.approx(tuple(factor * np.array(measured.amplitude_range)))
    at_nodes = max_error(scaled, reference, factor * measured.amplitudes)
    assert max(at_nodes) < 2e-5
    # exactly the similarity law against the unscaled table
    amplitude = np.linspace(0.0, scaled.amplitude_range[1], 301)
    in_phase, quadrature = scaled.fourier_coefficients(amplitude)
    base_c, base_s = measured.fourier_coefficients(amplitude / factor)
    np.testing.assert_allclose(in_phase, factor * base_c, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(quadrature, factor * base_s, rtol=1e-13, atol=1e-15)
    with pytest.raises(ValueError, match="outside the measured range"):
        scaled.fourier_coefficients(1.001 * scaled.amplitude_range[1])


def test_with_slip_force_round_trip_and_validation(measured):
    back = measured.with_slip_force(2.0 * SLIP_FORCE).with_slip_force(SLIP_FORCE)
    assert back.load_scale == pytest.approx(1.0)
    with pytest.raises(ValueError, match="slip_force` must be positive"):
        measured.with_slip_force(0.0)


# -- construction and validation -------------------------------------------------------------
def test_from_loops_accepts_a_sequence_and_a_mapping(jenkins):
    loops = jenkins_loops(jenkins, [1.0, 2.0, 4.0], 101)
    from_mapping = MeasuredJoint.from_loops("bolt", loops)
    from_sequence = MeasuredJoint.from_loops("bolt", list(reversed(list(loops.values()))))
    np.testing.assert_array_equal(from_mapping.amplitudes, from_sequence.amplitudes)
    np.testing.assert_array_equal(from_mapping.in_phase, from_sequence.in_phase)
    np.testing.assert_array_equal(from_mapping.quadrature, from_sequence.quadrature)


def test_from_loops_validation(jenkins):
    loops = jenkins_loops(jenkins, [1.0, 2.0, 4.0], 101)
    x, f = loops[4.0]
    with pytest.raises(ValueError, match="2 or more amplitudes"):
        MeasuredJoint.from_loops("bolt", [loops[1.0]])
    with pytest.raises(ValueError, match="generates energy"):
        MeasuredJoint.from_loops("bolt", [loops[1.0], (x[::-1], f[::-1])])
    with pytest.raises(ValueError, match="same amplitude"):
        MeasuredJoint.from_loops("bolt", [loops[1.0], (x, f), (x.copy(), f.copy())])
    with pytest.raises(ValueError, match=r"loop at amplitude 3\.0.*does not match"):
        MeasuredJoint.from_loops("bolt", {1.0: loops[1.0], 3.0: (x, f)})
    with pytest.raises(ValueError, match="loop 1.*not closed"):
        MeasuredJoint.from_loops("bolt", [loops[1.0], (x[:-20], f[:-20])])
    with pytest.raises(ValueError, match="at least 5 points"):
        MeasuredJoint.from_loops("bolt", [loops[1.0], (x[[0, 25, 50, 0]], f[[0, 25, 50, 0]])])


@pytest.mark.parametrize(
    "change, match",
    [
        ({"amplitudes": [2.0, 1.0]}, "strictly increasing"),
        ({"amplitudes": [1.0]}, "at least 2"),
        ({"in_phase": [1.0, 2.0, 3.0]}, "one value per amplitude"),
        ({"in_phase": [0.0, 2.0]}, "in_phase` must be >= 0, and > 0 at the lowest"),
        ({"in_phase": [1.0, -2.0]}, "in_phase` must be >= 0"),
        ({"quadrature": [0.0, 0.5]}, "quadrature` must be <= 0"),
        ({"quadrature": [0.0, np.nan]}, "finite"),
        ({"peak_force": 0.0}, "peak_force` must be positive"),
        ({"load_scale": -1.0}, "load_scale` must be positive"),
    ],
)
def test_table_validation(change, match):
    table = {"name": "j", "amplitudes": [1.0, 2.0], "in_phase": [2.0, 3.0], "quadrature": [0.0, -1.0]}
    table["peak_force"] = 3.0
    table.update(change)
    with pytest.raises(ValueError, match=match):
        MeasuredJoint(**table)


def test_loop_method_needs_a_force_law(measured):
    with pytest.raises(TypeError, match="force law"):
        describing.fourier_coefficients(measured, 2.0, method="loop")


# -- CSV files -------------------------------------------------------------------------------
def test_csv_round_trip(tmp_path, jenkins):
    loops = jenkins_loops(jenkins, np.array([0.5, 1.5, 3.0, 6.0]) * X_CRIT, 64)
    path = tmp_path / "loops.csv"
    write_loops_csv(path, loops)
    assert path.read_text().splitlines()[0] == "amplitude,displacement,force"
    back = read_loops_csv(path)
    assert list(back) == list(loops)
    for amplitude in loops:
        np.testing.assert_array_equal(back[amplitude][0], loops[amplitude][0])
        np.testing.assert_array_equal(back[amplitude][1], loops[amplitude][1])
    original = MeasuredJoint.from_loops("bolt", loops)
    again = MeasuredJoint.from_loops("bolt", back)
    np.testing.assert_array_equal(again.in_phase, original.in_phase)
    np.testing.assert_array_equal(again.quadrature, original.quadrature)


def test_csv_accepts_reordered_columns_comments_and_blank_lines(tmp_path, jenkins):
    loops = jenkins_loops(jenkins, [1.0, 2.0], 9)
    lines = ["# a comment", " Force , Amplitude,DISPLACEMENT", ""]
    for amplitude, (x, f) in loops.items():
        lines += [f"{float(fi)!r},{amplitude!r},{float(xi)!r}" for xi, fi in zip(x, f)] + [""]
    path = tmp_path / "loops.csv"
    path.write_text("\n".join(lines))
    back = read_loops_csv(path)
    np.testing.assert_array_equal(back[2.0][1], loops[2.0][1])


def test_write_validation(tmp_path, jenkins):
    loops = jenkins_loops(jenkins, [1.0, 2.0], 9)
    with pytest.raises(ValueError, match="2 or more amplitudes"):
        write_loops_csv(tmp_path / "x.csv", {1.0: loops[1.0]})
    with pytest.raises(ValueError, match="not closed"):
        write_loops_csv(tmp_path / "x.csv", [loops[1.0], (loops[2.0][0][:-3], loops[2.0][1][:-3])])
    with pytest.raises(ValueError, match="same amplitude"):
        write_loops_csv(tmp_path / "x.csv", [loops[1.0], loops[1.0]])
    assert not (tmp_path / "x.csv").exists()


def _loop_rows(amplitude, n=9, closed=True, scale=1.0):
    theta = np.linspace(0.0, 2.0 * np.pi, n)
    x = scale * amplitude * np.cos(theta)
    f = np.clip(2.0 * x + np.sin(theta), -3.0, 3.0)
    if closed:
        x[-1], f[-1] = x[0], f[0]
    return [f"{amplitude!r},{float(xi)!r},{float(fi)!r}" for xi, fi in zip(x, f)]


HEADER = ["amplitude,displacement,force"]
ONE, TWO = _loop_rows(1.0), _loop_rows(2.0)
GOOD = HEADER + ONE + TWO
NEGATIVE = [row.replace("1.0,", "-1.0,", 1) for row in ONE]


@pytest.mark.parametrize(
    "lines, match",
    [
        pytest.param([], "file is empty", id="empty"),
        pytest.param(["amplitude,displacement"] + ONE + TWO, r"missing column\(s\) \['force'\]", id="missing-column"),
        pytest.param(
            ["amplitude,displacement,force,temperature"] + ONE + TWO,
            r"unknown column\(s\) \['temperature'\]",
            id="extra-column",
        ),
        pytest.param(["amplitude,displacement,displacement"] + ONE + TWO, "missing column", id="repeated-column"),
        pytest.param(
            ["amplitude,stretch,force"] + ONE + TWO,
            r"missing column\(s\) \['displacement'\].*unknown column\(s\) \['stretch'\]",
            id="renamed-column",
        ),
        pytest.param(GOOD[:3] + ["1.0,0.5"] + GOOD[3:], "line 4: expected 3 fields", id="short-row"),
        pytest.param(
            GOOD[:3] + ["1.0,0.5,abc"] + GOOD[3:], "line 4: `force` is not a number: 'abc'", id="non-numeric"
        ),
        pytest.param(GOOD[:3] + ["1.0,nan,0.0"] + GOOD[3:], "line 4: `displacement` must be finite", id="nan"),
        pytest.param(GOOD[:3] + ["1.0,0.1,inf"] + GOOD[3:], "line 4: `force` must be finite", id="inf"),
        pytest.param(HEADER + NEGATIVE + TWO, "line 2: `amplitude` must be positive", id="negative-amplitude"),
        pytest.param(HEADER + ONE, r"2 or more amplitudes, found 1", id="one-amplitude"),
        pytest.param(
            HEADER + ONE[:5] + TWO + ONE[5:],
            "line 16: the rows of amplitude 1.0 must be consecutive",
            id="split-block",
        ),
        pytest.param(
            HEADER + _loop_rows(1.0, n=4) + TWO,
            r"amplitude 1\.0 \(lines 2-5\): a loop needs at least 5 points",
            id="too-few-points",
        ),
        pytest.param(
            HEADER + ONE[:-2] + TWO, r"amplitude 1\.0 \(lines 2-8\): the loop is not closed", id="not-closed"
        ),
        pytest.param(
            HEADER + ONE + _loop_rows(2.0, scale=1.1),
            r"amplitude 2\.0.*does not match half its peak-to-peak",
            id="amplitude-mismatch",
        ),
        pytest.param(
            HEADER + ONE + _loop_rows(2.0, scale=0.0), r"amplitude 2\.0.*displacement must vary", id="no-motion"
        ),
    ],
)
def test_bad_csv_raises_naming_file_and_problem(tmp_path, lines, match):
    path = tmp_path / "bad_loops.csv"
    path.write_text("\n".join(lines) + ("\n" if lines else ""))
    with pytest.raises(ValueError, match=match) as error:
        read_loops_csv(path)
    assert str(path) in str(error.value)


@pytest.mark.parametrize("scale", [1.0, 1.7])
def test_fourier_derivatives_are_the_slopes_of_the_interpolated_table(measured, scale):
    """Analytic slopes of the interpolants against central differences, inside the pieces and below the range."""
    joint = measured.with_slip_force(scale * measured.slip_force)
    low, high = joint.amplitude_range
    for amplitude in [0.3 * low, 0.5 * (low + high), 0.93 * high, 1.31 * joint.linear_limit]:
        h = 1e-6 * amplitude
        plus, minus = joint.fourier_coefficients(amplitude + h), joint.fourier_coefficients(amplitude - h)
        slopes = joint.fourier_derivatives(amplitude)
        for i in range(2):
            assert slopes[i] == pytest.approx((plus[i] - minus[i]) / (2 * h), rel=1e-5, abs=1e-8)
    np.testing.assert_allclose(np.array(joint.fourier_derivatives(np.array([0.5 * (low + high)]))).ravel(),
                               joint.fourier_derivatives(0.5 * (low + high)))
