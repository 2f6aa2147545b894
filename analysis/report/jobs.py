"""The report's long studies as :class:`pipeline.Study` jobs, and the small module-level wrappers a
worker process calls (a study's own entry point takes a progress callable, which cannot cross
into another process). Each wrapper's cache key is built from the code of the study it wraps
(``code``), not from this module's imports."""

import sys
from pathlib import Path

from bioflight.analysis.report.pipeline import Study

__all__ = ["identification", "characterisation", "accelerometers", "flight_models", "flight_board", "FLIGHT_MODELS",
           "run_accelerometers", "run_flight_models", "run_flight_board"]

_HERE = Path(__file__)


def _printer(progress):
    return (lambda text: print(text, file=sys.stderr, flush=True)) if progress else None


def run_accelerometers(progress=False):
    """``accel_study`` with its progress lines on stderr."""
    from bioflight.analysis.accel.verification import accel_study
    return accel_study(_printer(progress))


def run_flight_models(progress=False):
    """``board_free_studies``: the flight studies that read no board; returns (studies, seconds per study)."""
    from bioflight.analysis.flight.all import board_free_studies
    timings = {}
    return board_free_studies(say=_printer(progress), timings=timings), timings


def run_flight_board(chain, progress=False, models=None):
    """``board_studies`` on the ocellar board's ``chain``, given ``models`` (what
    :func:`run_flight_models` returned); returns (studies, seconds per study)."""
    from bioflight.analysis.flight.all import board_studies
    timings = {}
    return board_studies(chain, models[0], say=_printer(progress), timings=timings), timings


def identification(progress, n_workers):
    from bioflight.analysis.ocellar.identification import study as _
    return Study("Monte Carlo identification (ch. 2.1.2)", _.__name__, "run_study",
                 options=(("n_workers", n_workers), ("progress", progress)))


def characterisation(chain, progress):
    from bioflight.analysis.ocellar.characterisation import study as _
    return Study("sensor in the loop: characterisation of ch. 3.2", _.__name__, "characterise",
                 options=(("chain", chain), ("progress", progress)), inputs=(chain,))


def accelerometers(progress, board_folder):
    """``board_folder``: the daughterboard's KiCad project (its ERC, DRC and netlist are in the study)."""
    return Study("accelerometer array: model, figs. 2.9-2.11, calibration, subsets (ch. 2.2, 3.3, 3.4)",
                 __name__, "run_accelerometers", options=(("progress", progress),),
                 inputs=(Path(board_folder), _HERE), code=("bioflight.analysis.accel.verification",))


FLIGHT_MODELS = "flight control: the 6-DOF model, the loops of ch. 4.2, the loops in ngspice (ch. 4)"


def flight_models(progress):
    """The flight studies that read no board (they stay cached across edits of the ocellar board)."""
    return Study(FLIGHT_MODELS, __name__, "run_flight_models", options=(("progress", progress),),
                 inputs=(_HERE,), code=("bioflight.analysis.flight.all",))


def flight_board(chain, progress):
    """The ocellar board in the roll loop, and sampled: after :func:`flight_models`, whose gyro trials it takes."""
    return Study("flight control: the ocellar board in the roll loop, analog and sampled (ch. 4, table 4.1)",
                 __name__, "run_flight_board", args=(chain,), options=(("progress", progress),),
                 inputs=(_HERE,), code=("bioflight.analysis.flight.all",), needs=(("models", FLIGHT_MODELS),))
