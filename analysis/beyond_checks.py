"""Checks for what the dissertation did not analyse: noise, mains flicker and
component tolerances of the 4-photodiode chain. Each verdict compares a simulated
figure with an independent analytic or statistical expectation."""

import numpy as np

from bioflight.models import bandpass as bp
from bioflight.models import diffamp as da

from . import flicker, noise, rate_scale, tolerance
from .checks import relative_check
from .conditions import DEFAULT
from .device_isl28208 import params as opamp_params
from .estimator_checks import photoreceptor, roll_amp

__all__ = ["noise_checks", "flicker_checks", "tolerance_checks"]

Q_E = 1.602176634e-19


def noise_checks(chain, e2e, conditions=DEFAULT):
    """Noise of p_hat: the shot-noise generator against sqrt(2 q I) through the
    measured end-to-end gain; returns (checks, data)."""
    result = noise.measure(chain, "p_hat", conditions)
    sensor = photoreceptor()
    i_ph = sensor.re / sensor.rf * conditions.e0
    f10 = e2e["omega"] / (2 * np.pi)
    key = f"onoise_r.{chain.sensors['right']}.x1.rsn"
    shot = float(np.exp(np.interp(np.log(f10), np.log(result["f"]), np.log(result["raw"][key]))))
    k_right = chain.channels.index("right")
    expected = np.sqrt(2 * Q_E * i_ph) * sensor.rf * abs(e2e["T"][0, k_right]) / sensor.re
    scale = abs(rate_scale.scale_from_T(e2e["T"], e2e["omega"], conditions.k_e, chain.channels)[0, 0])
    analytic_scale = rate_scale.analytic_scale(chain.values, sensor.re, conditions.k_e)[0]
    stage = "noise (beyond the dissertation)"
    checks = [
        relative_check("noise.shot_density_p_hat", "sqrt(2 q I) through T", shot, expected, 0.01, "V/rtHz",
                       stage=stage, note=f"right photodiode's shot noise at p_hat, {e2e['omega']:g} rad/s"),
        relative_check("scale.p_hat_per_rate", "(2.22) with k, (3.3)", scale, analytic_scale, 0.02, "V/(rad/s)",
                       stage=stage, note=f"|T C4 k/(j w)| at {e2e['omega']:g} rad/s vs 2 RE k (R2/R1)/wo; "
                       f"k = {conditions.k_e:g} uW/cm^2 per rad"),
    ]
    data = dict(result, scale=scale, analytic_scale=analytic_scale, equivalent_rate=result["rms"] / scale,
                labels=chain.labels)
    return checks, data


def flicker_checks(chain, conditions=DEFAULT):
    """Flicker leakage: in phase (limited by the op-amp CMRR) and with the right
    channel shifted by 120 deg (|1 - exp(j 120 deg)| = sqrt 3 times a channel)."""
    result = flicker.measure(chain, conditions=conditions)
    sensor = photoreceptor()
    stage_bp = bp.BandPass.from_values(chain.values)
    amp = roll_amp(chain.values)
    op = opamp_params()
    checks = []
    for f in (100.0, 120.0):
        w = 2 * np.pi * f
        a = op["AOL"] / (1 + 1j * w * op["AOL"] / (2 * np.pi * op["GBW"]))
        acm = abs(da.common_mode_gain(amp, a, op["ROUT"], 10 ** (-op["CMRRDB"] / 20)))
        channel = abs(bp.response(stage_bp, w)) * abs(sensor.re / (1 + 1j * f / sensor.fp)) * result["ripple_uw"]
        checks.append(relative_check(f"flicker.in_phase_{f:.0f}Hz", "(3.6), op-amp CMRR, gain, ROUT",
                                     result["amplitudes"][("in phase", f)]["p_hat"], acm * channel, 0.05, "V",
                                     stage="flicker (beyond the dissertation)",
                                     note="equal ripple on all four photodiodes; expected from "
                                     "models.diffamp.common_mode_gain"))
        checks.append(relative_check(f"flicker.right_shifted_{f:.0f}Hz", "(3.3), (3.5)",
                                     result["amplitudes"][("right channel +120 deg", f)]["p_hat"],
                                     np.sqrt(3) * channel, 0.01, "V", stage="flicker (beyond the dissertation)",
                                     note="right photodiode's ripple 120 deg late"))
    return checks, result


def tolerance_checks(chain, runs=1000, seed=20150101, progress=False):
    """Monte Carlo over component tolerances; the median and spread of wo against the
    nominal value and first-order propagation (sigma = tol/3 per part)."""
    result = tolerance.run(chain, runs, seed, progress=progress)
    nominal = bp.characteristic_frequencies(bp.BandPass.from_values(chain.values))
    sigma_rel = np.hypot(chain.values["TOL_RF"], chain.values["TOL_CS"]) / 3       # wo = 1/(Rf Cs)
    wo = result["wo"]
    stage = "tolerances (beyond the dissertation)"
    se_median = 1.2533 * sigma_rel / np.sqrt(runs)
    checks = [
        relative_check("tolerance.wo_median", "(3.4), statistics", np.median(wo), nominal["wo"], 4 * se_median,
                       "rad/s", stage=stage, note=f"{runs} runs; tolerance = 4 standard errors of the median"),
        relative_check("tolerance.wo_spread", "(3.4), first-order propagation", np.std(wo) / nominal["wo"],
                       sigma_rel, 4 / np.sqrt(2 * runs), "", stage=stage,
                       note="relative std of wo vs sqrt(tol_RF^2 + tol_CS^2)/3"),
    ]
    return checks, result
