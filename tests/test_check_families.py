"""Every family of checks can fail: each is fed the measurement it normally gets, then a
copy broken the way the thing it checks could break, and must say FAIL for the broken
copy (and pass for the real one, so the test is not vacuous either way)."""

import copy
import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from bioflight.analysis.devices import isl28208, tsl14s
from bioflight.analysis.ocellar import bandpass_checks, estimator_checks
from bioflight.analysis.ocellar.board_checks import count_checks
from bioflight.analysis.ocellar.characterisation import study
from bioflight.analysis.ocellar.identification import checks as id_checks
from bioflight.analysis.ocellar.robustness import checks as robustness
from bioflight.analysis.ocellar.robustness import flicker, noise, tolerance
from bioflight.analysis.ocellar.values import read_values
from bioflight.models.ocellar import estimator as est
from bioflight.models.ocellar.identification import IdentificationSettings, expected_rate_gains, identify
from bioflight.models.ocellar.ocellus import FOUR_OCELLI
from bioflight.models.scene import make_scene


def verdicts(checks):
    return {c.name: c.passed for c in checks}


def failed(checks):
    return {c.name for c in checks if not c.passed}


# --------------------------------------------------------------------------- device models

def test_tsl14s_checks_fail_on_a_wrong_slope_or_clamp():
    data = tsl14s.measure()
    assert all(verdicts(tsl14s.checks(data)).values())
    broken = dict(data, vout=data["vout"] * 1.2)                 # a sensor 20 % too sensitive
    assert {"tsl14s.responsivity", "tsl14s.clamp_high"} <= failed(tsl14s.checks(broken))


def test_isl28208_checks_fail_on_a_slow_amplifier():
    data = isl28208.measure()
    assert all(verdicts(isl28208.checks(data)).values())
    broken = dict(data, f=data["f"] / 2, slew=data["slew"] / 2)   # half the bandwidth and slew rate
    assert {"isl28208.gbw", "isl28208.slew"} <= failed(isl28208.checks(broken))


# --------------------------------------------------------------------------- chain

def test_bandpass_checks_fail_on_a_moved_pole(values_file):
    m = bandpass_checks.measure_stage(read_values(values_file), values_file)
    assert all(verdicts(bandpass_checks.checks(m)[0]).values())
    broken = copy.copy(m)
    broken.h = m.h / (1 + 1j * m.w / 2000.0)                      # an extra pole at 2000 rad/s
    assert {"bandpass.max_magnitude_error", "bandpass.max_phase_error"} <= failed(bandpass_checks.checks(broken)[0])
    scaled = copy.copy(m)
    scaled.h = m.h * 1.05                                          # 5 % gain error
    assert {"bandpass.peak_gain", "bandpass.gain_at_10rad_s"} <= failed(bandpass_checks.checks(scaled)[0])


def test_diffamp_checks_fail_on_an_unbalanced_amplifier(values_file):
    values = read_values(values_file)
    data = estimator_checks.measure_diffamp(values_file)
    assert all(verdicts(estimator_checks.diffamp_checks(values, data)).values())
    broken = dict(data, a2=data["a2"] * 1.01, acm=data["acm"] + 0.01)
    found = failed(estimator_checks.diffamp_checks(values, broken))
    assert {"diffamp.gain_v2", "diffamp.balance", "diffamp.cmrr"} <= found


def test_matrix_checks_fail_on_a_wrong_or_leaking_matrix(board_chain):
    ac = estimator_checks.measure_chain_matrices(board_chain)
    assert all(verdicts(estimator_checks.matrix_checks(board_chain, ac=ac)[0]).values())
    broken = dict(ac, E=ac["E"] + np.array([[0.0, 0.05, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]]))
    assert {"estimator4.matrix_vs_circuit", "estimator4.zero_entries"} <= failed(
        estimator_checks.matrix_checks(board_chain, ac=broken)[0])
    leaking = dict(ac, T=ac["T"] * np.array([1.0, 1.0, 1.1, 1.0]))  # right channel 10 % hot
    assert {"estimator4.cm_into_p_leak", "estimator4.end_to_end"} <= failed(
        estimator_checks.matrix_checks(board_chain, ac=leaking)[0])


def test_kicad_count_checks_fail_on_any_marker():
    erc = {"errors": 0, "warnings": 0, "exclusions": 0}
    drc = {"violations": 0, "unconnected": 0, "parity": 0}
    assert all(verdicts(count_checks(erc, drc)).values())
    assert failed(count_checks(dict(erc, warnings=1), dict(drc, parity=2))) == {"board.erc_warnings",
                                                                                "board.schematic_parity"}


# --------------------------------------------------------------------------- robustness

def test_noise_checks_fail_on_a_wrong_shot_noise(board_chain):
    ac = estimator_checks.measure_chain_matrices(board_chain)
    result = noise.measure(board_chain, "p_hat")
    assert all(verdicts(robustness.noise_checks(board_chain, ac, result=result)[0]).values())
    key = f"onoise_r.{board_chain.sensors['right']}.x1.rsn"
    broken = dict(result, raw=dict(result["raw"], **{key: result["raw"][key] * 2}))
    assert "noise.shot_density_p_hat" in failed(robustness.noise_checks(board_chain, ac, result=broken)[0])


def test_flicker_checks_fail_when_the_leak_is_not_the_circuits(board_chain):
    result = flicker.measure(board_chain)
    assert all(verdicts(robustness.flicker_checks(board_chain, result=result)[0]).values())
    broken = copy.deepcopy(result)
    broken["amplitudes"][("in phase", 100.0)]["p_hat"] *= 1000     # a leak the circuit does not have
    broken["amplitudes"][("right channel +120 deg", 120.0)]["p_hat"] *= 0.5
    assert {"flicker.in_phase_100Hz", "flicker.right_shifted_120Hz"} <= failed(
        robustness.flicker_checks(board_chain, result=broken)[0])


def test_tolerance_checks_fail_on_a_biased_or_unmodelled_result(board_chain):
    result = tolerance.run(board_chain, runs=tolerance.MIN_RUNS)
    checks = robustness.tolerance_checks(board_chain, result=result)[0]
    assert all(verdicts(checks).values())
    broken = copy.deepcopy(result)
    broken["wo"] = broken["wo"] * 1.05                             # every board's wo 5 % high
    broken["flicker"][100.0]["p_hat"] = broken["flicker"][100.0]["p_hat"] * 1.1
    assert {"tolerance.wo_median", "tolerance.flicker_100Hz_p_hat_vs_model"} <= failed(
        robustness.tolerance_checks(board_chain, result=broken)[0])


def test_tolerance_monte_carlo_refuses_too_few_runs(board_chain):
    from bioflight.analysis.tools.errors import ValueFormatError
    for runs in (-1, 0, 1, tolerance.MIN_RUNS - 1):
        with pytest.raises(ValueFormatError, match=f"at least {tolerance.MIN_RUNS} runs"):
            tolerance.run(board_chain, runs=runs)


# --------------------------------------------------------------------------- characterisation

TOL = study.Tolerances()


def test_headroom_fails_for_a_clamped_sensor_and_a_clipped_loaded_stage(board_chain):
    from bioflight.analysis.devices.tsl14s import photoreceptor
    values, sensor, op = board_chain.values, photoreceptor(), isl28208.params()
    clamp = values["VSUP"] - sensor.vdrop
    vref = values["VSUP"] / 2
    inside = {"pd_right": (0.5, 1.5), "bp_right": (vref - 0.5, vref + 0.5), "p_hat": (vref - 1, vref + 1)}
    assert all(verdicts(study.headroom_checks(study.headroom([inside], values, op, sensor), "t")).values())
    # a saturated TSL14S sits exactly on its clamp; the old `<=` let it pass
    clamped = dict(inside, pd_right=(0.5, clamp))
    headroom = study.headroom([clamped], values, op, sensor)
    assert "surface.tsl14s_clamp_margin" in failed(study.headroom_checks(headroom, "t"))
    # a band-pass output at the zero-load swing limit is beyond what it can reach into its load
    zero_load = values["VSUP"] - op["VSAT"]
    clipped = dict(inside, bp_right=(vref - 0.5, zero_load - 1e-3))
    hd = study.headroom([clipped], values, op, sensor)
    assert hd["amp_worst"] == "bp_right" and "surface.opamp_headroom" in failed(study.headroom_checks(hd, "t"))


def _sine_row(w, gain, phase_deg, gyro_ratio=1.0):
    return {"omega": w, "amplitude": math.radians(3), "gain_true": gain, "pred_gain_true": 1.0,
            "phase_true": phase_deg, "pred_phase_true": -6.0, "fidelity": 1.0 + 0j,
            "gyro_ratio": gyro_ratio, "phase_gyro": phase_deg + 20.0, "pred_phase_gyro": -6.0 + 20.0}


def test_sine_checks_fail_on_a_wrong_circuit_or_a_wrong_gyro():
    good = [_sine_row(10.0, 1.0, -6.0), _sine_row(100.0, 1.0, -6.0)]
    assert all(verdicts(study.sine_checks(good, TOL, "t")).values())
    bad_gyro = [_sine_row(10.0, 1.0, -6.0), _sine_row(100.0, 1.0, -6.0, gyro_ratio=np.exp(0.05j))]
    assert {"gyro.sine100.simulation_vs_model", "fig3_10.ocelli_vs_gyro_phase_100rad_s"} <= failed(
        study.sine_checks(bad_gyro, TOL, "t"))
    bad_circuit = [_sine_row(10.0, 0.9, -6.0), _sine_row(100.0, 1.0, -5.0)]
    assert {"sine10.gain_vs_true", "sine100.phase_vs_true", "fig3_10.ocelli_vs_gyro_phase_100rad_s"} <= failed(
        study.sine_checks(bad_circuit, TOL, "t"))


def test_surface_chirp_axis_and_scale_checks_fail_on_broken_results():
    amps, omegas = np.radians([3.0, 45.0]), np.array([1.0, 10.0])
    sf = {"amplitudes": amps, "omegas": omegas, "gain_err": np.zeros((2, 2)), "phase_err_deg": np.zeros((2, 2)),
          "x_true": np.array([[1.0, 1.0], [0.8, 0.8]]), "k_describing": np.array([1.0, 0.8])}
    assert all(verdicts(study.surface_checks(sf, TOL, "t")).values())
    assert {"surface.gain_error", "surface.large_amplitude_gain"} <= failed(study.surface_checks(
        dict(sf, gain_err=np.full((2, 2), 0.02), x_true=np.ones((2, 2))), TOL, "t"))
    cmp = {"n": 10, "gain_err": 0.001, "phase_err": 0.1}
    assert all(verdicts(study.chirp_checks(cmp, 0.99, TOL, "t")).values())
    assert failed(study.chirp_checks(dict(cmp, gain_err=0.2, phase_err=10.0), 0.99, TOL, "t")) == {
        "chirp.true_p.gain_error", "chirp.true_p.phase_error"}
    pa = {"p_hat": {"PA": math.radians(0.1), "PA_pred": math.radians(0.1)},
          "q_hat": {"PA": math.radians(90.1), "PA_pred": math.radians(90.1)}}
    assert all(verdicts(study.preferred_axis_checks(pa, TOL, "t")).values())
    swapped = {"p_hat": pa["q_hat"], "q_hat": pa["p_hat"]}           # axes exchanged
    assert {"pa.p_hat_vs_design", "pa.q_hat_vs_design"} <= failed(study.preferred_axis_checks(swapped, TOL, "t"))
    sc = {"measured": 1.0, "expected": 1.0, "amplitude_deg": 3, "omega": 2.8, "k_scene": 40.0, "rolloff": 1.0}
    assert all(verdicts(study.scale_checks(sc, TOL, "t")).values())
    assert failed(study.scale_checks(dict(sc, measured=1.02), TOL, "t")) == {"scale.p_hat"}


# --------------------------------------------------------------------------- identification

def _identified(c_final, passing):
    return SimpleNamespace(C_final=np.asarray(c_final, dtype=float), states_passing=tuple(passing),
                           final_states=("p", "q"))


def test_pattern_checks_fail_when_p_or_q_did_not_pass():
    k = 0.3
    good = _identified(k * est.C4_UNIT, ("p", "q", "w"))
    assert all(verdicts(id_checks.pattern_checks({"four": good})).values())
    # the final matrix always has the columns [p, q]; what matters is whether they passed
    no_q = _identified(k * est.C4_UNIT * np.array([1.0, 0.0]), ("p",))
    found = failed(id_checks.pattern_checks({"four": no_q}))
    assert {"egomotion.four_p_q_encoded", "egomotion.four_C_pattern"} <= found
    nothing = _identified(np.full((4, 2), np.nan), ())
    assert {"egomotion.four_p_q_encoded", "egomotion.four_C_pattern"} <= failed(
        id_checks.pattern_checks({"four": nothing}))


@pytest.fixture(scope="module")
def small_identification():
    settings = IdentificationSettings(n_positions=6, n_rays=128)
    scene = make_scene(settings.scene_seed, settings.n_boxes)
    res = identify(FOUR_OCELLI, settings, scene=scene)
    return settings, res, expected_rate_gains(scene, FOUR_OCELLI, settings, res.positions, res.headings)


def test_rate_gain_and_f_checks_fail_on_a_broken_identification(small_identification):
    settings, res, expectation = small_identification
    checks = id_checks.rate_gain_checks({"four": res}, {"four": expectation})
    checks += id_checks.f_bound_checks({"four": res}, settings)
    assert checks and all(verdicts(checks).values())
    # a filter 5 % too strong scales every gain; a spread twice the scene's (same mean)
    biased = dataclasses.replace(res, c=res.c * 1.05, C_bar=res.C_bar * 1.05)
    noisy = dataclasses.replace(res, c=res.C_bar + 2 * (res.c - res.C_bar))
    assert any(n.startswith("egomotion.four.C_bar_") for n in failed(
        id_checks.rate_gain_checks({"four": biased}, {"four": expectation})))
    assert "egomotion.four.rate_gain_per_pose" in failed(
        id_checks.rate_gain_checks({"four": noisy}, {"four": expectation}))
    # F-ratios beyond what any linear sensor behind one filter can give
    assert "egomotion.four.F_rate_angle_bound" in failed(
        id_checks.f_bound_checks({"four": dataclasses.replace(res, F=res.F * 2)}, settings))
