"""The MPU-6000 rate-gyro model (bioflight.models.gyro)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bioflight.models.gyro import Gyro, second_order_from_bandwidth_delay


def _fit(t, y, w):
    a = np.column_stack([np.sin(w * t), np.cos(w * t), np.ones_like(t)])
    c = np.linalg.lstsq(a, y, rcond=None)[0]
    return c[0] + 1j * c[1]


@pytest.mark.parametrize("branch", ["overdamped", "underdamped"])
def test_filter_meets_the_datasheet_figures(branch):
    g = Gyro(branch=branch, read_delay_s=0.0)
    wb = 2 * math.pi * 42.0
    num, den = g.filter_tf().num, g.filter_tf().den
    # -3 dB at 42 Hz, evaluated from the polynomial coefficients
    h = np.polyval(num, 1j * wb) / np.polyval(den, 1j * wb)
    assert abs(h) == pytest.approx(1 / math.sqrt(2), rel=1e-9)
    # group delay at low frequency: minus the phase slope, numerically
    w1 = 1e-3
    phase = np.angle(np.polyval(num, 1j * w1) / np.polyval(den, 1j * w1))
    assert -phase / w1 == pytest.approx(4.8e-3, rel=1e-6)
    assert np.polyval(num, 0) / np.polyval(den, 0) == pytest.approx(1.0)
    poles = np.roots(den)
    if branch == "overdamped":
        assert np.all(np.abs(poles.imag) < 1e-9) and g.zeta > 1
    else:
        assert np.all(np.abs(poles.imag) > 1) and g.zeta < 1 / math.sqrt(2)


def test_no_second_order_filter_for_an_impossible_delay():
    # shorter than a first-order filter's 1/w_b: neither branch can reach it
    wb = 2 * math.pi * 42.0
    with pytest.raises(ValueError):
        second_order_from_bandwidth_delay(42.0, 0.5 / wb, "overdamped")


def test_total_delay_and_read_delay():
    g = Gyro()
    assert g.read_delay == pytest.approx(0.5e-3)
    assert g.total_delay == pytest.approx(4.8e-3 + 0.5e-3)
    late = Gyro(read_delay_s=12e-3)
    for w in (10.0, 100.0):
        extra = np.angle(late.response(w) / g.response(w))
        assert extra == pytest.approx(-w * (12e-3 - 0.5e-3))


@pytest.mark.parametrize("w", [5.0, 50.0, 100.0, 200.0])
def test_simulated_phase_and_gain_match_the_transfer_function(w):
    g = Gyro()
    period = 2 * math.pi / w
    t = np.arange(0.0, max(1.0, 6 * period) + period * 4, 1e-3)
    y = g.simulate(lambda x: np.sin(w * x), t)
    keep = t >= t[-1] - 4 * period           # after the start transient (< 20 ms)
    measured = _fit(t[keep], y[keep], w)
    expected = g.response(w)
    # the first-order-hold simulation of an 8x oversampled sine is exact to ~(w h)^2/12
    assert abs(measured) == pytest.approx(abs(expected), rel=2e-4)
    assert math.degrees(np.angle(measured / expected)) == pytest.approx(0.0, abs=0.02)


def test_sampled_input_matches_callable_and_starts_steady():
    g = Gyro()
    t = np.arange(0.0, 0.5, 1e-3)
    x = 0.3 + 0.1 * np.sin(20 * t)
    a = g.simulate(lambda s: 0.3 + 0.1 * np.sin(20 * s), t)
    b = g.simulate(x, t)
    # the sampled input is held at its first value for the half sample before t = 0 (the
    # read delay), a difference that dies out with the filter (poles >= 327 rad/s: < 1e-6
    # after 30 ms); after that, linear interpolation of 1 kHz samples of a 20 rad/s sine
    # differs by < (w T)^2/8 of its amplitude
    assert np.max(np.abs(a[30:] - b[30:])) < 0.1 * (20e-3) ** 2 / 8 * 2
    flat = g.simulate(lambda s: np.full_like(s, 1.7), t)
    assert_allclose(flat, 1.7, rtol=1e-12)
