"""The mixed-sign summing network: the design's resistors make the weights asked for, the
general formula agrees with ngspice solving the same network, E96 rounding stays within half
a step, and the pods' estimator rows keep the rounding error small against full scale."""

import numpy as np
import pytest
from numpy.testing import assert_allclose

from bioflight.analysis.accel import estimator_network
from bioflight.analysis.tools.ngspice import Analysis, run_deck
from bioflight.models.accel import summing


def _spice_output(net, v):
    """ngspice's DC solution of the network with a near-ideal op-amp (gain 1e9)."""
    lines = ["* summing network", "Eop out 0 p n 1e9", f"Rf out n {net.rf:.12g}"]
    if np.isfinite(net.rg_p):
        lines.append(f"Rgp p 0 {net.rg_p:.12g}")
    if np.isfinite(net.rg_n):
        lines.append(f"Rgn n 0 {net.rg_n:.12g}")
    for i, (r, pos, vi) in enumerate(zip(net.r_in, net.positive, v)):
        lines.append(f"V{i} in{i} 0 DC {vi:.12g}")
        if np.isfinite(r):
            lines.append(f"R{i} in{i} {'p' if pos else 'n'} {r:.12g}")
    if not any(net.positive[np.isfinite(net.r_in)]) and not np.isfinite(net.rg_p):
        lines.append("Rpz p 0 1")
    result, = run_deck("\n".join(lines), [Analysis("op", ["v(out)"])], name="summing")
    return float(result["v(out)"][0])


@pytest.mark.parametrize("seed", range(4))
def test_design_and_formula_against_ngspice(seed):
    rng = np.random.default_rng(seed)
    w = rng.normal(0, 1.5, 7)
    net = summing.design(w, 47e3)
    assert_allclose(summing.weights_of(net), w, rtol=1e-12)
    rounded = net.rounded()
    v = rng.uniform(-1, 1, 7)
    assert _spice_output(rounded, v) == pytest.approx(float(summing.weights_of(rounded) @ v), rel=1e-6, abs=1e-9)


def test_e96_rounding_is_within_half_a_step():
    r = np.geomspace(10, 10e6, 5000)
    series = np.append(summing.E96, 10.0)
    half = 0.5 * np.log(series[1:] / series[:-1]).max()            # the widest gap of the series
    assert np.all(np.abs(np.log(summing.nearest_e96(r) / r)) <= half + 1e-12)
    assert half < 0.015                                            # 1.5 % (between 1.33 and 1.37)


def test_pods_rows_keep_the_rounding_small():
    d = estimator_network.network_design(runs=50)
    assert len(d.rows) == 6 and d.em.shape == (6, 18)
    assert np.all(d.error_e96 < 0.01)               # each output within 1 % of full scale
    for r in d.rows:
        kept = np.isfinite(r.e96.r_in)
        assert np.all(np.abs(r.realised[kept] / r.weights[kept] - 1) < 0.05)


def test_many_drawn_networks_at_once_are_each_network_alone():
    rng = np.random.default_rng(3)
    nets = [summing.design(rng.normal(0, 1.5, 7), 47e3, r_max=5e5).rounded() for _ in range(2)]
    for net in nets:                              # one row, its resistors drawn 1 % about their values
        d = 1 + 0.01 * rng.uniform(-1, 1, (20, 10))
        many = summing.weights_of_many(net.r_in * d[:, :7], net.positive, net.rf * d[:, 7], net.rg_p * d[:, 8],
                                       net.rg_n * d[:, 9])
        alone = [summing.weights_of(summing.Network(net.r_in * e[:7], net.positive, net.rf * e[7], net.rg_p * e[8],
                                                    net.rg_n * e[9])) for e in d]
        assert_allclose(many, alone, rtol=1e-12, atol=0)
