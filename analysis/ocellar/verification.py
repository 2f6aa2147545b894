"""Every check of the ocellar chain, run in order: compute only (no plots, no files).

:func:`run` returns a :class:`Verification` holding the verdicts and the data the
plots need; ``bioflight.analysis.report`` turns it into the report.

Where the values come from decides what runs. By default they are the KiCad
schematic's: the stage netlists read them through build/values.inc, and the board's
own exported netlist is simulated too (ERC, DRC, every channel, noise, flicker,
tolerances). With a hand-written values file (a what-if study) everything runs on the
stage netlists with that file's values and tolerances; the board steps, which can only
simulate the schematic as drawn, are left out, and the report says so.
"""

import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bioflight.analysis.devices import isl28208, tsl14s
from bioflight.analysis.ocellar import bandpass_checks, board_checks, estimator_checks, rate_scale
from bioflight.analysis.ocellar.chain import stage_chain3, stage_chain4
from bioflight.analysis.ocellar.conditions import DEFAULT
from bioflight.analysis.ocellar.robustness import checks as robustness
from bioflight.analysis.ocellar.values import ensure_values_file, read_values, require, required_keys

__all__ = ["Verification", "run", "STEPS"]


@dataclass
class Verification:
    """Checks and plot data of one run; ``what_if`` names a hand-written values file."""
    checks: list = field(default_factory=list)
    data: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)
    what_if: object = None

    @property
    def passed(self):
        return all(c.passed for c in self.checks)


def _devices(v, ctx):
    v.checks += tsl14s.checks()
    v.checks += isl28208.checks()


def _bandpass(v, ctx):
    cs, data = bandpass_checks.checks(bandpass_checks.measure_stage(ctx["values"], ctx["values_file"]))
    v.checks += cs
    v.data["bandpass"] = data


def _diffamp(v, ctx):
    v.checks += estimator_checks.diffamp_checks(ctx["values"], estimator_checks.measure_diffamp(ctx["values_file"]))


def _estimator4(v, ctx):
    chain = stage_chain4(ctx["values_file"])
    ctx["stage_chain"] = chain
    dc = estimator_checks.measure_estimator_dc(ctx["values_file"])
    cs, data = estimator_checks.matrix_checks(chain, dc, estimator_checks.measure_chain_matrices(chain))
    v.checks += cs
    v.data["estimator4"] = data
    cs, data = bandpass_checks.checks(bandpass_checks.measure_in_chain(chain, "right"), "chain4_bandpass")
    v.checks += cs
    v.data["chain4_bandpass"] = data


def _estimator3(v, ctx):
    chain = stage_chain3(ctx["values_file"])
    cs, data = estimator_checks.matrix_checks(chain, None, estimator_checks.measure_chain_matrices(chain))
    v.checks += cs
    v.data["estimator3"] = data


def _robustness(v, ctx):
    # on the real board when it has been checked, else on the stage netlists
    chain = ctx.get("board_chain") or ctx["stage_chain"]
    e2e = (v.data["board"]["estimator"] if "board" in v.data else v.data["estimator4"])["ac"]
    cs, data = robustness.noise_checks(chain, e2e)
    v.checks += cs
    v.data["noise"] = data
    cs, data = robustness.flicker_checks(chain)
    v.checks += cs
    v.data["flicker"] = data
    # V per rad/s of p_hat and q_hat at the stated scene contrast, from the measured end-to-end matrix
    scale = np.abs(np.diag(rate_scale.scale_from_T(e2e["T"], e2e["omega"], DEFAULT.k_e, chain.channels)))
    cs, data = robustness.tolerance_checks(chain, ctx["mc_runs"], progress=ctx["progress"], scale=scale)
    v.checks += cs
    v.data["tolerance"] = data
    v.data["robustness_chain"] = chain


STEPS = [("device models", _devices), ("band-pass stage", _bandpass), ("difference amplifier", _diffamp),
         ("4-photodiode chain", _estimator4), ("3-photodiode chain", _estimator3),
         ("KiCad board: ERC, DRC, exported netlist", board_checks.board_step),
         ("noise, flicker, tolerances", _robustness)]


def run(values_file=None, progress=True, extra_steps=(), mc_runs=1000, before_robustness=()):
    """Run every step; ``extra_steps`` are (label, function(verification, context)) pairs run
    last, ``before_robustness`` pairs run once the circuit is known (the board exported) and
    before noise, flicker and tolerances (the report starts its studies of the circuit there).

    ``values_file`` None: the schematic's values and the board steps; a path: a what-if
    study on the stage netlists only. ``mc_runs`` sets the size of the tolerance Monte Carlo.
    """
    v = Verification(what_if=Path(values_file) if values_file is not None else None)
    values_file = ensure_values_file(values_file)
    ctx = {"values_file": values_file, "values": read_values(values_file), "mc_runs": mc_runs,
           "progress": progress}
    require(ctx["values"], required_keys(), str(values_file))     # before any simulation
    steps = [s for s in STEPS if not (v.what_if and s[1] is board_checks.board_step)]
    at = [fn for _, fn in steps].index(_robustness)
    steps = steps[:at] + list(before_robustness) + steps[at:] + list(extra_steps)
    for k, (label, step) in enumerate(steps, start=1):
        if progress:
            print(f"[{k}/{len(steps)}] {label} ...", file=sys.stderr, flush=True)
        start = time.perf_counter()
        step(v, ctx)
        v.timings[label] = time.perf_counter() - start
    v.data["values"] = ctx["values"]
    v.data["values_file"] = values_file
    v.data["context"] = {k: ctx[k] for k in ("board_chain", "stage_chain") if k in ctx}
    return v
