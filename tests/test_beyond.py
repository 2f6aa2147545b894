"""Noise, flicker and tolerances: the simulated figures against analytic or
statistical expectations, and the common-mode formula against its limits."""

import numpy as np
import pytest

from bioflight.models import diffamp as da

from conftest import by_prefix


@pytest.mark.parametrize("prefix", ["noise.", "scale.", "flicker.", "tolerance."])
def test_checks_pass(verification, prefix):
    for c in by_prefix(verification, prefix):
        assert c.passed, f"{c.name}: measured {c.measured:.6g}, expected {c.expected:.6g} +- {c.tolerance:.3g}"


def test_common_mode_gain_limits():
    amp = da.DiffAmp(1e3, 1e3, 1e3, 1.02e3)
    # ideal op-amp: only the resistor imbalance of (3.6) remains
    assert da.common_mode_gain(amp, 1e12) == pytest.approx(da.balance_error(amp), rel=1e-6)
    matched = da.DiffAmp(1e3, 1e3, 1e3, 1e3)
    # input-referred error e on v+ = 1/2: out = noise gain (2) * e / 2
    assert da.common_mode_gain(matched, 1e12, cmrr=1e-5) == pytest.approx(1e-5, rel=1e-6)
    # output resistance against finite gain: rout / (R2 a) for R1 = R2
    a = -4000j
    assert da.common_mode_gain(matched, a, rout=60) == pytest.approx(60 / (1e3 * a), rel=1e-3)


def test_noise_is_dominated_by_shot_noise(verification):
    """For 60 uW/cm^2 the photocurrent shot noise (sqrt(2 q I) * 5 MOhm = 1.24 uV/rtHz at
    the TSL14S output) exceeds the 5 MOhm thermal noise (0.29 uV/rtHz) by sqrt(2 q I R / 4kT)."""
    ranked = dict(verification.data["noise"]["contributions"])
    top = verification.data["noise"]["contributions"][0][0]
    assert top.endswith("photocurrent shot noise")
    sensor = top.split(":")[0]
    shot = ranked[f"{sensor}: photocurrent shot noise"]
    thermal = ranked[f"{sensor}: 5 MOhm transimpedance resistor"]
    q, kt4 = 1.602176634e-19, 4 * 1.380649e-23 * 300.15
    expected = np.sqrt(2 * q * 3.2e-9 * 60 * 5e6 / kt4)
    assert shot / thermal == pytest.approx(expected, rel=0.01)


def test_tolerance_percentiles_are_ordered(verification):
    tol = verification.data["tolerance"]
    assert tol["runs"] == 300 and tol["samples"].shape[0] == 300
    lo, mid, hi = np.percentile(tol["wo"], [1, 50, 99])
    assert lo < mid < hi
