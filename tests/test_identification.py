"""Monte Carlo identification (2.10)-(2.22), on reduced runs."""

from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from bioflight.models.ocellar.identification import (
    STATES,
    IdentificationSettings,
    analyse,
    apply_high_pass,
    compare_rate_gains,
    dissertation_reading,
    expected_rate_gains,
    expected_rate_gains_of,
    fit_gain,
    fit_high_pass,
    format_result,
    high_pass_filter,
    horizon_gradient,
    identify,
    integrate_body_rates,
    linear_sensor_relations,
    luminance_derivative,
    luminance_gradients,
    partial_f_ratio,
    relative_variance,
    run_identification,
    state_trajectory,
    symmetrise,
)
from bioflight.models.ocellar.ocellus import FOUR_OCELLI, THREE_OCELLI
from bioflight.models.scene import featureless_scene, make_scene, ray_bundle, rotation_matrix

J = {s: k for k, s in enumerate(STATES)}


# ----------------------------------------------------------- independent expectation


def _continuum_luminance(alpha, lz, lh, lg, half_angle, n_theta=4000):
    """I of a horizontal ocellus pitched up by alpha, by quadrature of the sky/ground
    model over its cone (cosine response); written independently of the ray bundle
    used by the renderer.

    At off-axis angle t and azimuth phi about the axis, the sine of the elevation is
    up = a + b sin(phi) with a = cos(t) sin(alpha), b = sin(t) cos(alpha). The sky
    (up > 0) covers the azimuths where sin(phi) > s0 = -a/b: an arc of length
    pi - 2 asin(s0), over which sin(phi) integrates to 2 sqrt(1 - s0^2) (s0 clipped to
    [-1, 1]: all sky or all ground). The azimuth integral is therefore closed-form and
    only t is summed, by the midpoint rule."""
    t = (np.arange(n_theta) + 0.5) * half_angle / n_theta
    w = np.cos(t) * np.sin(t)
    a, b = np.cos(t) * np.sin(alpha), np.sin(t) * np.cos(alpha)
    s0 = np.clip(-a / b, -1.0, 1.0)
    arc = np.pi - 2.0 * np.arcsin(s0)
    ring = lg * (2.0 * np.pi - arc) + lh * arc + (lz - lh) * (a * arc + 2.0 * b * np.sqrt(1.0 - s0**2))
    return (w * ring).sum() / (2.0 * np.pi * w.sum()) / lz


def _expected_rate_gain(settings, lz=1.0, lh=0.6, lg=0.2):
    """Gain c the fit should return for p (or q) in a featureless world.

    The state q = sin(wt) tilts the ocellus by alpha = -cos(wt)/w, so
    I(t) = f(-cos(wt)/w) whose fundamental is a1 cos(wt). The discrete filter
    multiplies it by H = H(exp(j w / fs)) and the least-squares fit onto
    sin(wt) picks c = -a1 Im(H).
    """
    w = settings.omega
    tau = (np.arange(32) + 0.5) * np.pi / 32  # f(-cos(tau)/w) is even in tau
    half = np.radians(settings.fov_deg) / 2
    f = np.array([_continuum_luminance(-np.cos(x) / w, lz, lh, lg, half) for x in tau])
    a1 = 2 * np.mean(f * np.cos(tau))
    fs, wc = settings.sample_rate_hz, settings.hpf_cutoff_rad_s
    wp = 2 * fs * np.tan(wc / (2 * fs))  # pre-warped corner
    z = np.exp(1j * w / fs)
    s = 2 * fs * (1 - 1 / z) / (1 + 1 / z)  # bilinear substitution
    H = wp * s / (s + wp)
    return -a1 * H.imag


@pytest.fixture(scope="module")
def featureless_result():
    settings = IdentificationSettings(n_positions=4, n_rays=256)
    return identify(FOUR_OCELLI, settings, scene=featureless_scene())


def test_featureless_rate_gains_have_analytic_signs(featureless_result):
    res = featureless_result
    lab = {s: k for k, s in enumerate(FOUR_OCELLI.labels)}
    # Signs of C4 = k [[0,1],[0,-1],[-1,0],[1,0]].
    assert res.C_bar[lab["fwd"], J["q"]] > 0
    assert res.C_bar[lab["aft"], J["q"]] < 0
    assert res.C_bar[lab["right"], J["p"]] < 0
    assert res.C_bar[lab["left"], J["p"]] > 0
    # Sky and ground are symmetric about the vertical and the four bundles are
    # rotated copies, so the four magnitudes agree to rounding (1e-9).
    mags = np.abs(
        [res.C_bar[lab["fwd"], J["q"]], res.C_bar[lab["aft"], J["q"]],
         res.C_bar[lab["right"], J["p"]], res.C_bar[lab["left"], J["p"]]]
    )
    assert_allclose(mags, mags[0], rtol=1e-9)
    # Same value at every position and heading: relative variance zero.
    assert_allclose(res.R[lab["right"], J["p"]], 0.0, atol=1e-12)


def test_featureless_gain_matches_continuum_integral(featureless_result):
    res = featureless_result
    expected = _expected_rate_gain(res.settings)
    # Tolerance 1%: the 256-ray spiral samples the horizon step with an error
    # well under 1% (the discretisation shrinks with more rays), while the
    # filter's own in-phase factor (about 0.98) would be caught.
    assert res.C_bar[0, J["q"]] == pytest.approx(expected, rel=0.01)
    k = abs(res.C_bar[0, J["q"]])
    assert_allclose(res.C_final, k * np.array([[0, 1], [0, -1], [-1, 0], [1, 0]]), atol=1e-12)
    assert_allclose(res.M, np.array([[0, 0, -1, 1], [1, -1, 0, 0]]) / (2 * k), atol=1e-9)


def test_featureless_translation_and_yaw_invisible(featureless_result):
    res = featureless_result
    scale = np.abs(res.C_bar[:, [J["p"], J["q"]]]).max()
    # A flat uniform world looks the same after any translation or yaw.
    for s in ("u", "v", "w", "r"):
        assert np.all(np.abs(res.c[:, :, J[s]]) < 1e-9 * scale)
    assert set(res.states_passing) == {"p", "q"}


# ------------------------------------------------------------ statistics by hand


def test_relative_variance_by_hand():
    # c = [1, 2, 3]: mean 2, terms (1/2 - 1)^2, 0, (3/2 - 1)^2 -> (1/4 + 1/4) / 3.
    assert relative_variance([1.0, 2.0, 3.0]) == pytest.approx(1.0 / 6.0)
    # c = [-1, 3]: mean 1, terms 4 and 4 -> 4.
    assert relative_variance([-1.0, 3.0]) == pytest.approx(4.0)
    # Along axis 0 of a 2-D array, column by column. Second column [-1, 3, -1]:
    # mean 1/3, ratios -3, 9, -3, terms 16, 64, 16 -> 96 / 3 = 32.
    assert_allclose(relative_variance(np.array([[1.0, -1.0], [2.0, 3.0], [3.0, -1.0]])), [1.0 / 6.0, 32.0])
    assert relative_variance([-1.0, 1.0]) == np.inf  # undefined for a zero mean


def test_gain_fit_error_and_f_ratio_by_hand():
    # y = 2 x + 0.5 cos over three whole periods: cos is orthogonal to x = sin,
    # so c = 2, s^2 = mean(0.25 cos^2) = 0.125 and F = c^2 / s^2 = 32.
    t = np.arange(150) / 50.0
    x = np.sin(2 * np.pi * t)
    y = 2 * x + 0.5 * np.cos(2 * np.pi * t)
    c, s2 = fit_gain(x, y)
    assert c == pytest.approx(2.0)
    assert s2 == pytest.approx(0.125)
    assert partial_f_ratio(c, s2) == pytest.approx(32.0)
    # Several outputs at once, and the limiting cases.
    c2, s22 = fit_gain(x, np.column_stack([y, -3 * x]))
    assert_allclose(c2, [2.0, -3.0])
    assert_allclose(s22, [0.125, 0.0], atol=1e-15)
    assert partial_f_ratio(-3.0, 0.0) == np.inf
    assert partial_f_ratio(0.0, 0.0) == 0.0


def test_symmetrise_three_ocellus_by_hand():
    rng = np.random.default_rng(0)
    C = rng.normal(size=(3, 8))
    got, orbit = symmetrise(C, THREE_OCELLI)
    # Left/right mirror: v, p, r, phi change sign, u, w, q, theta do not.
    odd = np.array([J[s] for s in ("v", "p", "r", "phi")])
    even = np.array([J[s] for s in ("u", "w", "q", "theta")])
    assert_allclose(got[0, odd], 0.0, atol=1e-15)
    assert_allclose(got[0, even], C[0, even])
    assert_allclose(got[1, even], (C[1, even] + C[2, even]) / 2)
    assert_allclose(got[1, odd], (C[1, odd] - C[2, odd]) / 2)
    assert_allclose(got[2, odd], -got[1, odd])
    assert orbit.all()
    # A failing element removes its mirror partner too.
    mask = np.ones((3, 8), bool)
    mask[1, J["q"]] = False
    got, orbit = symmetrise(C, THREE_OCELLI, mask)
    assert not orbit[2, J["q"]] and orbit[0, J["q"]]
    assert got[1, J["q"]] == 0.0 and got[2, J["q"]] == 0.0


# --------------------------------------------------------------- signals by hand


@pytest.mark.parametrize("wc, fs, gain", [(40.0, 50.0, None), (11.5, 50.0, None), (17.0, 50.0, 3.0), (0.3, 200.0, 1.0)])
def test_high_pass_coefficients_are_scipys_bilinear_transform(wc, fs, gain):
    from scipy import signal

    wp = 2.0 * fs * np.tan(wc / (2.0 * fs))
    k = wc if gain is None else gain
    b_ref, a_ref = signal.bilinear([k * wp / wc, 0.0], [1.0, wp], fs=fs)
    b, a = high_pass_filter(wc, fs, gain)
    assert_allclose(b, b_ref, rtol=1e-13, atol=0)
    assert_allclose(a, a_ref, rtol=1e-13, atol=1e-15)


def test_high_pass_is_a_differentiator_below_the_corner():
    fs, wc = 200.0, 40.0
    b, a = high_pass_filter(wc, fs)
    assert_allclose(apply_high_pass(np.full((50, 2), 0.37), b, a), 0.0, atol=1e-12)
    w = 2.0  # rad/s, well below wc
    t = np.arange(int(20 * fs)) / fs
    y = apply_high_pass(np.sin(w * t), b, a)
    tail = t > 10
    c_cos, _ = fit_gain(np.cos(w * t[tail]), y[tail])
    # Analogue wc s/(s+wc) at s = jw: in-phase-with-cos part wc^2 w/(w^2+wc^2).
    assert c_cos == pytest.approx(wc**2 * w / (w**2 + wc**2), rel=2e-3)


def test_body_rate_integration_and_trajectories():
    # Constant roll rate 0.3 rad/s for 2 s from level: roll = 0.6 rad.
    inc = np.tile([0.3 * 0.01, 0.0, 0.0], (200, 1))
    R = integrate_body_rates(np.eye(3), inc)
    assert_allclose(R[-1], rotation_matrix(0.6, 0.0, 0.0), atol=1e-12)
    w, heading = 2 * np.pi, 0.8
    t = np.arange(100) / 50.0
    _, _, rot = state_trajectory("q", t, w, [0, 0, -3], heading)
    pitch = -np.arcsin(rot[:, 2, 0])
    assert_allclose(pitch, -np.cos(w * t) / w, atol=1e-12)
    yaw = np.arctan2(rot[:, 1, 0], rot[:, 0, 0])
    assert_allclose(yaw, heading, atol=1e-12)
    _, pos, _ = state_trajectory("u", t, w, [1, 2, -3], heading)
    disp = -np.cos(w * t) / w
    assert_allclose(pos[:, 0], 1 + disp * np.cos(heading), atol=1e-12)
    assert_allclose(pos[:, 1], 2 + disp * np.sin(heading), atol=1e-12)
    assert_allclose(pos[:, 2], -3, atol=1e-12)


# -------------------------------------------------------------- reduced city run


@pytest.fixture(scope="module")
def city_settings():
    return IdentificationSettings(n_positions=8, n_rays=96, n_boxes=40)


def test_reduced_city_run_has_analytic_structure(city_results):
    res = city_results
    r4 = res[FOUR_OCELLI.name]
    r3 = res[THREE_OCELLI.name]
    assert r4.c.shape == (8, 4, 8)
    # The final C has the zero pattern and signs of the analytic C4 (2.5).
    pattern = np.array([[0, 1], [0, -1], [-1, 0], [1, 0]])
    assert_array_equal(np.sign(r4.C_final), pattern)
    assert_array_equal(np.sign(r3.C_final), np.array([[0, 1], [-1, 0], [1, 0]]))
    assert_allclose(r4.M @ r4.C_final, np.eye(2), atol=1e-12)
    # Shared ocelli are rendered once: identical gains in both results.
    assert_array_equal(r3.c[:, 1:], r4.c[:, 2:])
    assert_array_equal(r3.c[:, 0], r4.c[:, 0])


def test_identification_is_deterministic():
    s = IdentificationSettings(n_positions=3, n_rays=48)
    a = identify(THREE_OCELLI, s)
    b = identify(THREE_OCELLI, s)
    assert_array_equal(a.c, b.c)
    assert_array_equal(a.positions, b.positions)
    # two worker processes: the same numbers, gathered in the order of the poses
    two = identify(THREE_OCELLI, replace(s, n_workers=2))
    assert_array_equal(two.c, a.c)
    assert_array_equal(two.s2, a.s2)
    other = identify(THREE_OCELLI, IdentificationSettings(n_positions=2, n_rays=48, seed=s.seed + 1))
    assert not np.array_equal(a.positions, other.positions)


def test_poses_are_clear_of_buildings(city_settings):
    from bioflight.models.ocellar.identification import sample_poses
    from bioflight.models.scene import clear_of_boxes

    scene = make_scene(city_settings.scene_seed, city_settings.n_boxes)
    pos, head = sample_poses(scene, city_settings)
    assert pos.shape == (8, 3) and head.shape == (8,)
    assert clear_of_boxes(scene, pos, city_settings.clearance_m).all()
    lo, hi = city_settings.altitude_m
    assert np.all((-pos[:, 2] >= lo) & (-pos[:, 2] <= hi))


# ------------------------------------------------- analytic sky/ground gradient


def test_horizon_gradient_pinhole_closed_form():
    # A pinhole camera sums uniform pixels inside its circular mask, so the
    # luminance of a white sky over a black ground is the area fraction of the
    # image disc above the horizon line, which sits at f tan(alpha) from the
    # centre: dI/d alpha = 2 / (pi tan a) at alpha = 0.
    bw = featureless_scene(sky_zenith=1.0, sky_horizon=1.0, ground_radiance=0.0)
    a = np.radians(115.0) / 2
    assert horizon_gradient(bw, 115.0, -3.0) == pytest.approx(2 / (np.pi * np.tan(a)), rel=1e-9)
    # Uniform weight per solid angle (n = 0), white sky, black ground: a point
    # of the horizon at angle t from the axis moves by alpha cos(t), so the
    # swept solid angle is 2 sin(a) alpha, over the cone's 2 pi (1 - cos a).
    assert horizon_gradient(bw, 115.0, 0.0) == pytest.approx(np.sin(a) / (np.pi * (1 - np.cos(a))), rel=1e-9)


def test_horizon_gradient_matches_dense_ray_bundle():
    # The ray-cast renderer with many rays and a small swing converges to the
    # closed form. At a swing of 0.05 rad the cubic term f''' a^2 / 8 is under
    # 1e-3 of the slope (it is -0.4 % at 0.16 rad) and 20000 spiral rays leave
    # a staircase error of about 1e-3: 0.5 % bounds both.
    pose = ([[0.0, 0.0, -3.0]], [0.3])
    for scene in (featureless_scene(), featureless_scene(sky_zenith=1.0, sky_horizon=1.0, ground_radiance=0.0)):
        for n in (1.0, -3.0):
            g = luminance_gradients(scene, [[1.0, 0.0, 0.0]], *pose, 0.05, 16, ray_bundle(20000, 115.0, n))
            assert g[0, 0, 1] == pytest.approx(horizon_gradient(scene, 115.0, n), rel=5e-3)
            assert abs(g[0, 0, 0]) < 0.01 * g[0, 0, 1]  # a forward ocellus does not see roll


def test_featureless_gain_against_analytic_horizon_gradient(featureless_result):
    # Second expectation for the featureless world: the closed form times the
    # discrete filter's Im(H)/omega. The two differ by the swing's cubic term
    # (the describing function of the sky/ground model at +-9 deg) and the
    # 256-ray discretisation, each a fraction of a percent: 1.5 %.
    res = featureless_result
    expected = horizon_gradient(featureless_scene()) * linear_sensor_relations(res.settings)["rate_factor"]
    assert res.C_bar[0, J["q"]] == pytest.approx(expected, rel=0.015)


# -------------------------------------------------------- independent expectation


def test_expected_rate_gains_match_featureless_monte_carlo(featureless_result):
    res = featureless_result
    exp = expected_rate_gains(featureless_scene(), FOUR_OCELLI, res.settings)
    assert_array_equal(exp.positions, res.positions)  # same poses, drawn again
    checks = compare_rate_gains(res, exp)
    assert len(checks) == 8 and all(c.passed for c in checks)
    # Both methods see the same ray-cast luminance at the same swing; only the
    # discretisation of the swing (50 samples per period against 16 quadrature
    # nodes) and the filter start-up (exp(-wc * warmup) = exp(-20)) differ:
    # 0.2 % is ample.
    lab = {s: k for k, s in enumerate(FOUR_OCELLI.labels)}
    assert exp.C_bar[lab["fwd"], 1] == pytest.approx(res.C_bar[lab["fwd"], J["q"]], rel=2e-3)
    assert exp.C_bar[lab["right"], 0] == pytest.approx(res.C_bar[lab["right"], J["p"]], rel=2e-3)


@pytest.fixture(scope="module")
def city_results(city_settings):
    return run_identification(settings=city_settings)


def test_expectations_of_several_configurations_share_their_renders(city_settings, city_results):
    # The forward and side ocelli of the two configurations are rendered once for both:
    # the same numbers as each configuration's own expectation.
    scene = make_scene(city_settings.scene_seed, city_settings.n_boxes)
    r4 = city_results[FOUR_OCELLI.name]
    both = expected_rate_gains_of((THREE_OCELLI, FOUR_OCELLI), scene, city_settings, r4.positions, r4.headings)
    for cfg in (THREE_OCELLI, FOUR_OCELLI):
        alone = expected_rate_gains(scene, cfg, city_settings, r4.positions, r4.headings)
        assert_allclose(both[cfg.name].c, alone.c, rtol=1e-12, atol=1e-15)
        assert_allclose(both[cfg.name].R_se, alone.R_se, rtol=1e-9)


def test_expected_rate_gains_match_city_monte_carlo(city_settings, city_results):
    scene = make_scene(city_settings.scene_seed, city_settings.n_boxes)
    r4 = city_results[FOUR_OCELLI.name]
    exp = expected_rate_gains(scene, FOUR_OCELLI, city_settings)
    checks = compare_rate_gains(r4, exp)
    assert {c.quantity for c in checks} == {"mean C (2.15)", "relative variance (2.16)"}
    assert all(c.passed for c in checks), [c for c in checks if not c.passed]
    # The check has teeth: an expectation for a filter with its corner at
    # 20 instead of 40 rad/s (5 % less gain at 1 Hz) is rejected.
    wrong = expected_rate_gains(scene, FOUR_OCELLI, IdentificationSettings(
        n_positions=city_settings.n_positions, n_rays=city_settings.n_rays, hpf_cutoff_rad_s=20.0))
    means = [c for c in compare_rate_gains(r4, wrong) if c.quantity == "mean C (2.15)"]
    assert not any(c.passed for c in means)
    # Unpaired comparison (independent poses): the tolerance is the combined
    # Monte Carlo standard error, wider than the paired one.
    unpaired = compare_rate_gains(r4, exp, paired=False)
    assert all(u.tolerance >= p.tolerance for u, p in zip(unpaired, checks))


# ----------------------------------------------------------- readings of the text


def test_angle_to_rate_ratio_is_exact_for_equal_swings():
    # With the angle swing equal to the rate swing A / omega, the attitude
    # histories are the same up to a quarter period (10 samples at 40 Hz), so
    # whatever the scene and however non-linear it is, c_angle / c_rate =
    # omega Re(H) / Im(H) and the two simulations carry the same output power.
    s = IdentificationSettings(n_positions=2, n_rays=48, sample_rate_hz=40.0,
                               angle_amplitude=1.0 / (2 * np.pi))
    res = identify(THREE_OCELLI, s)
    rel = linear_sensor_relations(s)
    for i, rate, angle in ((0, "q", "theta"), (1, "p", "phi"), (2, "p", "phi")):
        assert_allclose(res.c[:, i, J[angle]] / res.c[:, i, J[rate]], rel["angle_to_rate"], rtol=1e-6)
        power_rate = res.s2[:, i, J[rate]] + (res.c[:, i, J[rate]] * s.rate_amplitude) ** 2 / 2
        power_angle = res.s2[:, i, J[angle]] + (res.c[:, i, J[angle]] * s.angle_amplitude) ** 2 / 2
        assert_allclose(power_angle, power_rate, rtol=1e-6)
        # Harmonics and clutter only add to s^2: the F-ratios stay below the
        # linear bounds and their product below 4 / (A_rate A_angle)^2.
        assert np.all(res.F[:, i, J[rate]] <= rel["F_rate"] * (1 + 1e-9))
        assert np.all(res.F[:, i, J[angle]] <= rel["F_angle"] * (1 + 1e-9))
        assert np.all(res.F[:, i, J[rate]] * res.F[:, i, J[angle]] <= rel["F_product_bound"] * (1 + 1e-9))


def test_linear_sensor_relations_by_hand():
    # Analogue wc s/(s + wc) at s = j omega: Re H = omega^2 wc / (omega^2 + wc^2),
    # Im H = omega wc^2 / (omega^2 + wc^2). The bilinear filter (pre-warped at
    # wc) differs from it by O((omega / fs)^2), ~1 % at 1 Hz and 200 Hz -> rel 2e-3 on
    # these low-frequency quantities.
    s = IdentificationSettings(sample_rate_hz=200.0, hpf_cutoff_rad_s=12.0, rate_amplitude=0.1)
    rel = linear_sensor_relations(s)
    w, wc = 2 * np.pi, 12.0
    assert rel["rate_factor"] == pytest.approx(wc**2 / (w**2 + wc**2), rel=2e-3)
    assert rel["angle_to_rate"] == pytest.approx(w**2 / wc, rel=2e-3)
    assert rel["F_angle"] == pytest.approx(2 * (w / wc) ** 2, rel=4e-3)
    assert rel["F_rate"] == pytest.approx(2 * (wc / w) ** 2 / 0.1**2, rel=4e-3)
    assert rel["F_product_bound"] == pytest.approx(400.0)
    flipped = linear_sensor_relations(IdentificationSettings(euler_sign=-1.0))
    unflipped = linear_sensor_relations(IdentificationSettings())
    assert flipped["angle_to_rate"] == pytest.approx(-unflipped["angle_to_rate"])


def test_euler_sign_flips_only_the_angle_columns():
    # -x(t) = x(t + T/2): the reversed convention is the same motion half a
    # period later, so over whole periods the angle gains change sign exactly
    # (up to the filter start-up, exp(-20)) and nothing else changes.
    base = IdentificationSettings(n_positions=2, n_rays=48)
    a = identify(THREE_OCELLI, base)
    b = identify(THREE_OCELLI, IdentificationSettings(n_positions=2, n_rays=48, euler_sign=-1.0))
    ang = [J["phi"], J["theta"]]
    other = [k for k in range(8) if k not in ang]
    assert_allclose(b.c[:, :, ang], -a.c[:, :, ang], rtol=1e-6, atol=1e-12)
    assert_allclose(b.s2[:, :, ang], a.s2[:, :, ang], rtol=1e-6, atol=1e-15)
    assert_array_equal(b.c[:, :, other], a.c[:, :, other])


def test_angle_gain_is_the_describing_function_and_f_scales_with_amplitude():
    # I(t) = f(A sin wt) has the fundamental D(A) A sin(wt), D the first
    # harmonic gradient of the static renders (luminance_gradients with swing
    # A); the filter turns it into D(A) Re(H) per unit angle, whatever the
    # non-linearity. Same tolerance as the rate expectation (0.2 %: swing
    # discretisation and filter start-up). In the featureless world the angle
    # simulations are nearly free of harmonics, so F_phi is within 10 % of
    # its bound 2 (Re H / Im H)^2 / A^2 and scales as 1 / A^2.
    scene = featureless_scene()
    right = THREE_OCELLI.directions[1:2]
    out = {}
    for amplitude in (1.0, 0.5):
        s = IdentificationSettings(n_positions=1, angle_amplitude=amplitude)
        res = identify(THREE_OCELLI, s, scene=scene)
        g = luminance_gradients(scene, right, res.positions, res.headings, amplitude, 32, ray_bundle(s.n_rays))
        rel = linear_sensor_relations(s)
        assert res.C_bar[1, J["phi"]] == pytest.approx(g[0, 0, 0] * rel["angle_factor"], rel=2e-3)
        assert res.P[1, J["phi"]] == pytest.approx(rel["F_angle"], rel=0.1)
        assert res.P[1, J["phi"]] <= rel["F_angle"]
        out[amplitude] = res.P[1, J["phi"]]
    assert out[0.5] / out[1.0] == pytest.approx(4.0, rel=0.1)


def test_luminance_scale_scales_gains_not_f_ratios():
    base = IdentificationSettings(n_positions=1, n_rays=48)
    a = identify(THREE_OCELLI, base)
    b = identify(THREE_OCELLI, IdentificationSettings(n_positions=1, n_rays=48, luminance_scale=255.0))
    assert_allclose(b.c, 255.0 * a.c, rtol=1e-9, atol=1e-12)
    assert_allclose(b.F, a.F, rtol=1e-6)


def test_dissertation_reading_reproduces_printed_angle_columns():
    # The reading found in docs/identification.md, checked against the printed
    # (2.15)/(2.20) numbers it was inferred from, on 4 poses (the full run
    # agrees to a few %): c_theta / c_q ~ -3.1 and F_theta ~ 0.49 on the
    # median row; the tolerance (25 %) covers 4 poses of our scene.
    from bioflight.models.ocellar import dissertation_reference as ref

    s = dissertation_reading(n_positions=4)
    res = identify(THREE_OCELLI, s)
    printed_ratio = ref.C_BAR_2_15[0, J["theta"]] / ref.C_BAR_2_15[0, J["q"]]
    ours_ratio = res.C_bar[0, J["theta"]] / res.C_bar[0, J["q"]]
    assert ours_ratio == pytest.approx(printed_ratio, rel=0.25)
    assert res.P[0, J["theta"]] == pytest.approx(ref.P_2_20[0, J["theta"]], rel=0.25)
    assert set(res.states_passing) >= {"p", "q"} and res.estimable


# ------------------------------------------------------------- fitted filter


def test_luminance_derivative_is_exact_for_periodic_samples():
    fs, n = 50.0, 150
    t = np.arange(n) / fs
    w = 2 * np.pi / (n / fs)  # one period of the window
    x = 0.3 + np.sin(w * t) + 0.2 * np.cos(5 * w * t)
    d = luminance_derivative(np.column_stack([x, 2 * x]), fs)
    expected = w * np.cos(w * t) - w * np.sin(5 * w * t)
    assert_allclose(d[:, 0], expected, atol=1e-10)
    assert_allclose(d[:, 1], 2 * expected, atol=1e-10)


def test_fit_high_pass_recovers_a_known_filter():
    # If the "true derivative" were the output of K0 s/(s + wc0), the output
    # error fit must return K0, wc0 (the cost is zero there).
    fs = 50.0
    t = np.arange(200) / fs
    lum = np.column_stack([0.5 + 0.1 * np.sin(2 * np.pi * t) + 0.03 * np.sin(6 * np.pi * t),
                           0.4 - 0.05 * np.cos(2 * np.pi * t)])
    win = slice(50, 200)
    b, a = high_pass_filter(17.0, fs, gain=3.0)
    target = apply_high_pass(lum, b, a)[win]
    k, wc = fit_high_pass([lum], [target], [win], fs, (0.5, 100.0))
    assert wc == pytest.approx(17.0, rel=1e-4)
    assert k == pytest.approx(3.0, rel=1e-4)
    assert all(np.isnan(fit_high_pass([np.full((20, 2), 0.4)], [np.zeros((10, 2))], [slice(10, 20)], fs, (1, 10))))


def test_fitted_filter_is_recorded_and_approaches_a_differentiator():
    # The text's per-simulation optimal filter. In a featureless world the
    # translations and yaw leave I constant (nothing to fit: NaN); for the
    # rotations the fit against dI/dt gives a corner well above the
    # excitation and a low-frequency gain K/wc near 1. With 2048 rays the
    # horizon step is fine enough that the fitted gain is within 3 % of the
    # derivative target (factor 1): the remaining shortfall is the fitted
    # filter's own phase error at the fundamental.
    s = IdentificationSettings(n_positions=1, n_rays=2048, hpf_fit="simulation")
    res = identify(FOUR_OCELLI, s, scene=featureless_scene())
    assert res.hpf_corner.shape == (1, 8)
    assert np.all(np.isnan(res.hpf_corner[:, [J[x] for x in ("u", "v", "w", "r")]]))
    rot = [J[x] for x in ("p", "q", "phi", "theta")]
    assert np.all(res.hpf_corner[:, rot] > 5 * s.omega)
    assert_allclose(res.hpf_gain[:, rot] / res.hpf_corner[:, rot], 1.0, atol=0.03)
    exp = expected_rate_gains(featureless_scene(), FOUR_OCELLI, s)
    assert exp.factor == 1.0
    assert res.C_bar[0, J["q"]] == pytest.approx(exp.C_bar[0, 1], rel=0.03)
    pooled = identify(FOUR_OCELLI, IdentificationSettings(n_positions=1, n_rays=256, hpf_fit="position"),
                      scene=featureless_scene())
    assert np.all(pooled.hpf_corner == pooled.hpf_corner[0, 0])  # one filter per position


# ---------------------------------------------------------- failure is recorded


def test_analyse_records_a_failure_instead_of_raising():
    rng = np.random.default_rng(1)
    n = 20
    c = rng.normal(0.0, 1.0, (n, 3, 8))  # zero-mean, sign-changing: R >> 1
    c[:, 0, J["q"]] = 0.3 + 0.01 * rng.normal(size=n)  # only the median sees q
    s2 = np.full((n, 3, 8), 1e-3)
    s = IdentificationSettings(n_positions=n)
    res = analyse(THREE_OCELLI, c, s2, s, np.zeros((n, 3)), np.zeros(n))
    assert "q" in res.states_passing and "p" not in res.states_passing
    assert res.final_states_passing == {"p": False, "q": True}
    assert not res.estimable and "p" in res.failure
    assert res.M.shape == (2, 3) and np.all(np.isnan(res.M))
    assert "M: none" in format_result(res)
    # A passing p makes M finite again.
    c[:, 1, J["p"]] = -0.3 + 0.01 * rng.normal(size=n)
    c[:, 2, J["p"]] = 0.3 + 0.01 * rng.normal(size=n)
    ok = analyse(THREE_OCELLI, c, s2, s, np.zeros((n, 3)), np.zeros(n))
    assert ok.estimable and ok.failure == ""
    assert_allclose(ok.M @ ok.C_final, np.eye(2), atol=1e-12)
