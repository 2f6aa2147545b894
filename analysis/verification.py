"""Every check of the ocellar chain, run in order: compute only (no plots, no files).

:func:`run` returns a :class:`Verification` holding the verdicts and the data the
plots need. The command line (``cli.py``) turns it into the report.
"""

import sys
import time
from dataclasses import dataclass, field

from . import bandpass_checks, beyond_checks, board_checks, device_isl28208, device_tsl14s, estimator_checks
from .chain import stage_chain3, stage_chain4
from .values import ensure_values_file, read_values

__all__ = ["Verification", "run", "STEPS"]


@dataclass
class Verification:
    """Checks and plot data of one run."""
    checks: list = field(default_factory=list)
    data: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def passed(self):
        return all(c.passed for c in self.checks)


def _devices(v, ctx):
    v.checks += device_tsl14s.checks()
    v.checks += device_isl28208.checks()


def _bandpass(v, ctx):
    cs, data = bandpass_checks.checks(bandpass_checks.measure_stage(ctx["values"], ctx["values_file"]))
    v.checks += cs
    v.data["bandpass"] = data


def _diffamp(v, ctx):
    v.checks += estimator_checks.diffamp_checks(ctx["values"],
                                                estimator_checks.measure_diffamp(ctx["values_file"]))


def _estimator4(v, ctx):
    chain = stage_chain4(ctx["values_file"])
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


def _beyond(v, ctx):
    # on the real board when it has been checked, else on the stage netlists
    chain = ctx.get("board_chain") or stage_chain4(ctx["values_file"])
    e2e = (v.data["board"]["estimator"] if "board" in v.data else v.data["estimator4"])["ac"]
    for name, (cs, data) in (("noise", beyond_checks.noise_checks(chain, e2e)),
                             ("flicker", beyond_checks.flicker_checks(chain)),
                             ("tolerance", beyond_checks.tolerance_checks(chain, ctx["mc_runs"],
                                                                          progress=ctx["progress"]))):
        v.checks += cs
        v.data[name] = data


STEPS = [("device models", _devices), ("band-pass stage", _bandpass), ("difference amplifier", _diffamp),
         ("4-photodiode chain", _estimator4), ("3-photodiode chain", _estimator3),
         ("KiCad board: ERC, DRC, exported netlist", board_checks.board_step),
         ("noise, flicker, tolerances", _beyond)]


def run(values_file=None, progress=True, extra_steps=(), mc_runs=1000):
    """Run every step; ``extra_steps`` are (label, function(verification, context)) pairs.

    ``mc_runs`` sets the size of the tolerance Monte Carlo (1000 for the report).
    """
    v = Verification()
    values_file = ensure_values_file(values_file)
    ctx = {"values_file": values_file, "values": read_values(values_file), "mc_runs": mc_runs,
           "progress": progress}
    steps = list(STEPS) + list(extra_steps)
    for k, (label, step) in enumerate(steps, start=1):
        if progress:
            print(f"[{k}/{len(steps)}] {label} ...", file=sys.stderr, flush=True)
        start = time.perf_counter()
        step(v, ctx)
        v.timings[label] = time.perf_counter() - start
    v.data["values"] = ctx["values"]
    v.data["values_file"] = values_file
    return v
