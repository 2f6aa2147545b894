"""Component-tolerance Monte Carlo of the 4-photodiode chain (beyond the dissertation).

Component values are drawn in Python (fixed seed; Gaussian with sigma = tolerance/3,
clipped at the tolerance; the tolerance of each part is the one its BOM line states,
``values['TOL_<ROLE>']``) and applied inside ONE ngspice process with ``alter``; each
run does a short AC sweep of the forward band-pass channel (fitted for wL, wH, wo)
and four single-frequency AC solves with light on one photodiode at a time
(superposition: the estimation matrix, the cross-axis leak p -> q_hat, and the
common-mode leak into p_hat). ngspice prints the phasors; this module parses them.
"""

import re
import sys

import numpy as np

from bioflight.models import estimator as est

from .chain import LIGHT_NODES
from .conditions import DEFAULT
from .errors import SimulationError, ValueFormatError
from .fitting import fit_bandpass
from .ngspice import ngspice_path, vector_key

__all__ = ["draw", "run", "summarise", "PERCENTILES"]

PERCENTILES = (1, 50, 99)
OMEGA = 10.0
SWEEP_W = np.logspace(0, np.log10(5e3), 25)
def tolerances_of(values, elements):
    """{value key: tolerance} of the chain's valued parts, from the TOL_<key> values."""
    missing = sorted({key for _, key in elements if f"TOL_{key}" not in values})
    if missing:
        raise ValueFormatError(f"no tolerance for {', '.join(missing)} (expected TOL_<ROLE> values, "
                               "generated from the parts' Spec field)")
    return {key: values[f"TOL_{key}"] for _, key in elements}


def draw(values, elements, runs, seed=20150101):
    """Sampled values, shape (runs, elements): nominal * (1 + clip(N(0, tol/3), +-tol))."""
    rng = np.random.default_rng(seed)
    tolerances = tolerances_of(values, elements)
    nominal = np.array([values[key] for _, key in elements])
    tol = np.array([tolerances[key] for _, key in elements])
    dev = np.clip(rng.normal(0.0, 1.0, (runs, len(elements))) * tol / 3, -tol, tol)
    return nominal * (1 + dev)


def _deck(chain, samples, elements, conditions):
    lights = [LIGHT_NODES[c] for c in chain.channels]
    lines = [f"* {chain.name}: tolerance Monte Carlo", chain.text] + chain.supply_lines()
    lines += [f"VL{k} {n} 0 DC {conditions.e0:g} AC 0" for k, n in enumerate(lights)]
    f = OMEGA / (2 * np.pi)
    outs = " ".join(f"v({chain.node(o)})" for o in ("p_hat", "q_hat", "cm"))
    bps = " ".join(f"v({chain.node('bp_' + c)})" for c in chain.channels)
    # a logarithmic sweep over SWEEP_W rad/s for the band-pass fit
    fmin, fmax = SWEEP_W[0] / (2 * np.pi), SWEEP_W[-1] / (2 * np.pi)
    per_dec = (len(SWEEP_W) - 1) / np.log10(fmax / fmin)
    sweep = f"ac dec {per_dec:.10g} {fmin:.10g} {fmax * 1.0001:.10g}"
    ctl = [".control", "set numdgt=12"]
    for run, row in enumerate(samples):
        ctl.append(f"echo RUN {run}")
        ctl += [f"alter {name} = {value:.9g}" for (name, _), value in zip(elements, row)]
        ctl += [f"alter VL{j} acmag={1 if j == 0 else 0}" for j in range(len(lights))]
        ctl.append(sweep)
        ctl += ["echo SWEEP 0", f"print v({chain.node('bp_fwd')})",
                "echo SWEEP 1", f"print v({chain.node('pd_fwd')})"]
        for k in range(len(lights)):
            ctl += [f"alter VL{j} acmag={1 if j == k else 0}" for j in range(len(lights))]
            ctl += [f"ac lin 1 {f:.10g} {f:.10g}", f"echo EXC {k}", f"print {outs} {bps}"]
        ctl.append("destroy all")
    ctl += ["quit", ".endc", ".end"]
    return "\n".join(lines + ctl)


_NUM = r"[-+0-9.eE]+"
_PHASOR = re.compile(rf"^(?:\d+\s+{_NUM}\s+)?(v\([^)]*\))\s*=\s*({_NUM}),({_NUM})\s*$")
_ROW = re.compile(rf"^(\d+)\s+({_NUM})\s+({_NUM}),\s*({_NUM})\s*$")


def _parse(stdout, runs, n_lights):
    per_run = [{"sweep": [{}, {}], "exc": [{} for _ in range(n_lights)]} for _ in range(runs)]
    run, exc, sweep = -1, None, None
    for line in stdout.splitlines():
        line = line.strip()
        if line.startswith("RUN "):
            run, exc, sweep = int(line.split()[1]), None, None
            continue
        if line.startswith("SWEEP "):
            sweep = int(line.split()[1])
            continue
        if line.startswith("EXC "):
            exc, sweep = int(line.split()[1]), None
            continue
        if run < 0:
            continue
        row = _ROW.match(line)
        if row and sweep is not None:
            index, f, a_re, a_im = row.groups()
            per_run[run]["sweep"][sweep][int(index)] = (float(f), complex(float(a_re), float(a_im)))
            continue
        m = _PHASOR.match(line)
        if m and exc is not None:
            per_run[run]["exc"][exc][vector_key(m.group(1))] = complex(float(m.group(2)), float(m.group(3)))
    return per_run


def run(chain, runs=1000, seed=20150101, conditions=DEFAULT, progress=False):
    """Run the Monte Carlo over ``chain.elements``; returns per-run arrays."""
    import subprocess
    import tempfile
    from pathlib import Path

    elements = chain.elements
    if not elements:
        raise ValueFormatError(f"{chain.name}: no valued parts listed for the tolerance Monte Carlo")
    samples = draw(chain.values, elements, runs, seed)
    deck = _deck(chain, samples, elements, conditions)
    with tempfile.TemporaryDirectory(prefix="bioflight-mc-") as tmp:
        path = Path(tmp) / "mc.cir"
        path.write_text(deck)
        if progress:
            print(f"    tolerance Monte Carlo: {runs} runs in one ngspice process ...", file=sys.stderr, flush=True)
        proc = subprocess.run([ngspice_path(), "-b", str(path)], capture_output=True, text=True, timeout=1800)
    if proc.returncode != 0:
        raise SimulationError("tolerance Monte Carlo: ngspice failed",
                              [ln for ln in proc.stderr.splitlines() if ln.strip()][:4])
    parsed = _parse(proc.stdout, runs, len(chain.channels))
    name = lambda node: vector_key(f"v({chain.node(node)})")
    w_l, w_h, w_o, e_mats, cross, cm_leak = [], [], [], [], [], []
    c_unit = est.C4_UNIT
    for k, item in enumerate(parsed):
        bp_rows, pd_rows = item["sweep"]
        if len(bp_rows) < 10 or len(bp_rows) != len(pd_rows) or any(len(e) < 5 for e in item["exc"]):
            raise SimulationError(f"tolerance Monte Carlo: run {k} returned incomplete results",
                                  proc.stdout.strip().splitlines()[-3:])
        order = sorted(bp_rows)
        f = np.array([bp_rows[i][0] for i in order])
        bpv = np.array([bp_rows[i][1] for i in order])
        pdv = np.array([pd_rows[i][1] for i in order])
        fit = fit_bandpass(2 * np.pi * f, bpv / pdv)
        lo, hi = fit["poles"]
        # name the poles as in bandpass_checks: after the nearer analytic value
        w_l.append(lo)
        w_h.append(hi)
        w_o.append(fit["wo"])
        t = np.array([[e[name(o)] for e in item["exc"]] for o in ("p_hat", "q_hat", "cm")])
        b = np.array([[e[name("bp_" + c)] for e in item["exc"]] for c in chain.channels])
        e_mats.append((t[:2] @ np.linalg.inv(b)).real)
        rate = t[:2] @ c_unit            # response to unit roll / pitch angle pattern
        cross.append(abs(rate[1, 0]) / abs(rate[0, 0]))
        cm_leak.append(abs(t[0].sum()) / abs(rate[0, 0]))
    return {"wL": np.array(w_l), "wH": np.array(w_h), "wo": np.array(w_o), "E": np.array(e_mats),
            "cross_p_to_q": np.array(cross), "cm_into_p": np.array(cm_leak), "runs": runs, "seed": seed,
            "tolerances": tolerances_of(chain.values, elements), "samples": samples, "chain": chain.name}


def summarise(result):
    """{quantity: (p1, p50, p99)} for the report."""
    out = {k: tuple(np.percentile(result[k], PERCENTILES)) for k in ("wL", "wH", "wo", "cross_p_to_q", "cm_into_p")}
    e = result["E"]
    for i, out_name in enumerate(("p_hat", "q_hat")):
        for j, ch in enumerate(("fwd", "aft", "right", "left")):
            out[f"E[{out_name},{ch}]"] = tuple(np.percentile(e[:, i, j], PERCENTILES))
    return out
