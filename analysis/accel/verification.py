"""Every accelerometer study and its check records, in one call (for the report and ``bioflight check``)."""

import time
from dataclasses import dataclass, field

from threadpoolctl import threadpool_limits

from bioflight.analysis.accel import checks, studies
from bioflight.analysis.accel.board_study import board_study
from bioflight.analysis.accel.estimator_network import network_design
from bioflight.analysis.devices import adxl335

__all__ = ["AccelResults", "accel_study"]


@dataclass
class AccelResults:
    crb: dict
    noise: object
    position: object
    position_first_order: object
    position_exact: object
    calibration: dict
    subsets: object
    fig_2_9: tuple
    adxl335: list
    network: dict
    checks: list
    timings: dict = field(default_factory=dict)
    unequal: object = None             # studies.UnequalNoiseStudy


def accel_study(progress=None, quick=False):
    """Run the studies (about half a minute) and build the checks. ``progress`` prints a line per
    study; ``quick`` (for tests) runs smaller grids, fewer subsets and no cutoff sweep, with the
    statistical tolerances following the sizes. BLAS runs on one thread throughout: every matrix
    here is small (36 x 12 at most, or K x 12 products), so a second thread only spins, and the
    numbers do not depend on the machine's thread count."""
    with threadpool_limits(1):
        return _accel_study(progress, quick)


def _accel_study(progress, quick):
    timings = {}
    size = dict(n_geometries=4, samples=1000) if quick else {}

    def timed(label, fn):
        if progress:
            progress(f"    accelerometers: {label}")
        start = time.perf_counter()
        out = fn()
        timings[label] = time.perf_counter() - start
        return out

    crb = timed("Cramer-Rao check (2.50)", lambda: studies.crb_study(samples=20000 if quick else 200_000))
    unequal = timed("unequal noise (ADXL335 z axis), (2.50)",
                    lambda: studies.unequal_noise_study(samples=20000 if quick else 200_000))
    noise = timed("fig. 2.10 grid", lambda: studies.noise_study(**size))
    position, first, exact = timed("fig. 2.11 grid", lambda: studies.position_study(**size))
    cal = timed("calibration of four simulated recordings",
                lambda: studies.calibration_study(cutoffs=() if quick else (4.0, 6.0, 8.0, 10.0, 14.0)))
    subsets = timed("subset study (3.17)/(3.18)",
                    lambda: studies.subset_study(cal["own"], subsets=60 if quick else 500))
    device = timed("ADXL335 model bench", adxl335.checks)
    design = timed("estimator network for the motor pods", lambda: network_design(runs=100 if quick else 1000))
    board = board_study(timed, quick)
    network = {"design": design, "board": board}
    found = (checks.model_checks() + device + board.checks + checks.crb_checks(crb)
             + checks.unequal_noise_checks(unequal) + checks.noise_checks(noise)
             + checks.position_checks(position, first, exact) + checks.calibration_checks(cal)
             + checks.subset_checks(subsets, subsets.expected_fit))
    return AccelResults(crb, noise, position, first, exact, cal, subsets, studies.fig_2_9_traces(), device, network,
                        found, timings, unequal)
