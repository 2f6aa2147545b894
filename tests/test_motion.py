"""Motion profiles of the characterisation rig (bioflight.models.motion)."""

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bioflight.models import motion as mo
from bioflight.models.scene import rotation_matrix


def _central_diff(f, t, h):
    return (f(t + h) - f(t - h)) / (2 * h)


@pytest.mark.parametrize("amplitude_deg, omega", [(1.0, 0.6), (10.0, 12.0), (45.0, 125.0)])
def test_sine_rate_is_derivative_of_angle(amplitude_deg, omega):
    s = mo.Sine(math.radians(amplitude_deg), omega, phase=0.3)
    t = np.linspace(0.0, 3 * s.period, 400)
    h = 1e-6 / omega
    # central difference error (A w)(w h)^2/6 is far below the tolerance
    assert_allclose(s.rate(t), _central_diff(s.angle, t, h), rtol=0, atol=1e-7 * s.rate_amplitude)
    assert s.rate_amplitude == pytest.approx(math.radians(amplitude_deg) * omega)


def test_chirp_rate_is_derivative_of_angle():
    c = mo.LogChirp(0.6, 125.0, 20.0, rate_amplitude=2.0, angle_limit=math.radians(10))
    t = np.linspace(0.01, 19.99, 5000)
    h = 1e-6
    assert_allclose(c.rate(t), _central_diff(c.angle, t, h), rtol=0, atol=2e-5)


def test_chirp_frequency_and_amplitude_laws():
    c = mo.LogChirp(0.6, 125.0, 30.0, rate_amplitude=2.0, angle_limit=math.radians(10))
    assert c.omega(0.0) == pytest.approx(0.6)
    assert c.omega(30.0) == pytest.approx(125.0)
    assert c.omega(15.0) == pytest.approx(math.sqrt(0.6 * 125.0))      # geometric mean at mid-sweep
    # the phase is the integral of the frequency
    t = np.linspace(0, 30, 30001)
    integral = np.concatenate([[0.0], np.cumsum((c.omega(t[1:]) + c.omega(t[:-1])) / 2 * np.diff(t))])
    assert_allclose(c.phase(t), integral, rtol=1e-6, atol=1e-6)
    # a = R / sqrt(w^2 + wc^2): angle-limited at low w, rate-limited at high w
    wc = 2.0 / math.radians(10)
    assert c.amplitude_at(0.6) == pytest.approx(2.0 / math.hypot(0.6, wc))
    assert c.amplitude_at(125.0) * 125.0 == pytest.approx(2.0 / math.sqrt(1 + (wc / 125.0) ** 2))
    assert c.time_at(c.omega(7.5)) == pytest.approx(7.5)
    assert c.angle(-1.0) == 0.0 and c.rate(31.0) == 0.0


def test_roll_and_pitch_profiles_give_euler_angles_and_rates():
    t = np.linspace(0, 2, 501)
    roll = mo.roll_sine(math.radians(20), 5.0)
    phi, theta, psi = roll.euler(t)
    assert_allclose(phi, math.radians(20) * np.sin(5 * t), atol=1e-15)
    assert_allclose(theta, 0.0, atol=1e-15)
    p, q, r = roll.body_rates(t)
    assert_allclose(p, roll.roll_rate(t), atol=1e-12)
    assert_allclose(q, 0.0, atol=1e-15)
    pitch = mo.pitch_sine(math.radians(20), 5.0)
    phi, theta, psi = pitch.euler(t)
    assert_allclose(theta, math.radians(20) * np.sin(5 * t), atol=1e-12)
    assert_allclose(phi, 0.0, atol=1e-12)
    assert_allclose(psi, 0.0, atol=1e-12)
    p, q, r = pitch.body_rates(t)
    assert_allclose(q, pitch.pitch_rate(t), atol=1e-12)
    assert_allclose(_central_diff(pitch.pitch, t, 1e-6), q, atol=1e-6)


def test_sign_conventions():
    # p > 0: right side down (body +y goes toward world +z, down); q > 0: nose up (body +x toward -z)
    right_down = mo.axis_rotation(0.0, 0.1) @ np.array([0.0, 1.0, 0.0])
    nose_up = mo.axis_rotation(math.pi / 2, 0.1) @ np.array([1.0, 0.0, 0.0])
    assert right_down[2] > 0 and nose_up[2] < 0
    # the roll rotation is the scene's z-y-x Euler rotation with roll only
    assert_allclose(mo.axis_rotation(0.0, 0.3), rotation_matrix(0.3, 0.0, 0.0), atol=1e-15)


@pytest.mark.parametrize("azimuth_deg", [37.0, 135.0, 250.0])
def test_oblique_axis_kinematics(azimuth_deg):
    m = mo.axis_sine(math.radians(30), 4.0, math.radians(azimuth_deg))
    t = np.linspace(0.0, 2.0, 301)
    # body rates are the rate about the fixed axis along that axis
    p, q, r = m.body_rates(t)
    n = mo.axis_vector(math.radians(azimuth_deg))
    assert_allclose(np.column_stack([p, q, r]), m.rate(t)[:, None] * n, atol=1e-15)
    # the rotation matrices are those of its own Euler angles
    phi, theta, psi = m.euler(t)
    assert_allclose(m.rotations(t), rotation_matrix(phi, theta, psi), atol=1e-12)
    # Euler rates from the kinematics equal the numerical derivative of the Euler angles
    h = 1e-6
    for k, rate in enumerate(m.euler_rates(t)):
        numeric = (np.asarray(m.euler(t + h)[k]) - np.asarray(m.euler(t - h)[k])) / (2 * h)
        assert_allclose(rate, numeric, atol=1e-6)
    # the angular velocity recovered from R_dot R^T (world frame) is rate * n: fixed axis
    rdot = (m.rotations(t + h) - m.rotations(t - h)) / (2 * h)
    omega_skew = rdot @ np.swapaxes(m.rotations(t), 1, 2)
    omega_world = np.column_stack([omega_skew[:, 2, 1], omega_skew[:, 0, 2], omega_skew[:, 1, 0]])
    assert_allclose(omega_world, m.rate(t)[:, None] * n, atol=1e-6)


def test_stepped_sines_are_continuous_and_fit_whole_periods():
    seq = mo.stepped_sines(math.radians(3), [0.6, 10.0, 125.0])
    for seg in seq.segments:
        w = seg.motion.waveform.omega
        period = 2 * math.pi / w
        # starts and ends level, so the attitude is continuous from segment to segment
        assert seg.motion.angle(0.0) == pytest.approx(0.0, abs=1e-12)
        assert seg.motion.angle(seg.duration) == pytest.approx(0.0, abs=1e-9)
        # the fit window is whole periods, after at least 0.1 s of settling
        n_fit = (seg.duration - seg.fit_from) / period
        assert n_fit == pytest.approx(round(n_fit), abs=1e-9) and round(n_fit) >= 1
        assert seg.fit_from >= 0.1 - 1e-12
        assert (seg.duration - seg.fit_from) >= min(0.5, period) - 1e-12
    # consecutive and piecewise
    starts = [s.start for s in seq.segments]
    stops = [s.stop for s in seq.segments]
    assert_allclose(starts[1:], stops[:-1])
    t = np.linspace(0, seq.duration, 20001)
    beta = seq.angle(t)
    assert np.max(np.abs(np.diff(beta))) < math.radians(3) * 125 * (t[1] - t[0]) * 1.01
    assert_allclose(seq.body_rates(t)[0], seq.rate(t), atol=1e-15)


def test_azimuth_sweep_rotates_the_rate_vector():
    seq = mo.azimuth_sweep(math.radians(5), 10.0, [0.0, math.pi / 2, math.pi])
    t_mid = [s.start + s.duration / 4 for s in seq.segments]
    p, q, _ = seq.body_rates(np.array(t_mid))
    rate = seq.rate(np.array(t_mid))
    assert_allclose(p, rate * np.array([1.0, 0.0, -1.0]), atol=1e-12)
    assert_allclose(q, rate * np.array([0.0, 1.0, 0.0]), atol=1e-12)
