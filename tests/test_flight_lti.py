"""The block-wise hold response (models/flight/lti.py) against python-control's forced_response and
impulse_response, which step the same recursion one sample at a time."""

import control as ct
import numpy as np
import pytest

from bioflight.models.flight import lti, roll


def _loop():
    """The roll loop of (4.56) around G_A (4.60) / s^2, its D term through a 400 rad/s pole: d_i -> phi."""
    plant = ct.series(ct.ss(roll.actuator()), ct.ss(ct.tf([1.0], [1.0, 0.0, 0.0])))
    return ct.feedback(plant, ct.ss(ct.tf([roll.K3 * roll.K2, roll.K3 * roll.K1], [1.0 / 400.0, 1.0])))


@pytest.mark.parametrize("n", [2, 101, 4001])
def test_the_response_is_python_controls(n):
    sys = _loop()
    t = np.linspace(0.0, 4.0, n)
    u = np.where((t > 0.5) & (t < 0.6), 1.0, 0.0) + 0.1 * np.sin(7 * t)
    a = np.atleast_2d(ct.forced_response(sys, t, u, X0=np.arange(sys.nstates) * 1e-3).outputs)
    b = lti.response(sys, t, u, x0=np.arange(sys.nstates) * 1e-3)
    assert b.shape == a.shape
    assert np.max(np.abs(a - b)) <= 1e-12 * np.max(np.abs(a))


def test_the_impulse_is_python_controls_and_the_open_plant_too():
    sys = _loop()
    t = np.linspace(0.0, 3.0, 3001)
    a = np.squeeze(ct.impulse_response(sys, t).outputs)
    assert np.max(np.abs(a - lti.impulse(sys, t)[0])) <= 1e-12 * np.max(np.abs(a))
    plant = ct.ss(roll.actuator())              # G_A has a right-half-plane pole: the sums still agree
    u = np.cos(3 * t)
    a = np.squeeze(ct.forced_response(plant, t, u).outputs)
    assert np.max(np.abs(a - lti.response(plant, t, u)[0])) <= 1e-10 * np.max(np.abs(a))


def test_a_grid_that_is_not_uniform_is_refused():
    with pytest.raises(ValueError, match="uniform"):
        lti.response(_loop(), np.array([0.0, 0.1, 0.3]), np.zeros(3))
