"""The whole calibration of an array from body states and readings (already on the same
time base and through the same low-pass): excitation check, linear phase, output-error
refinement, and the refusal of a calibrated C that cannot be inverted."""

from dataclasses import dataclass

import numpy as np

from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.calibration.excitation import EXCITATION_FLOOR, unexcited
from bioflight.models.accel.calibration.linear import linear_phase
from bioflight.models.accel.calibration.output_error import apply_prior, predict, refine_axis
from bioflight.models.accel.estimator import estimator
from bioflight.models.accel.kinematics import STATES, regressors, specific_state

__all__ = ["Calibration", "ExcitationError", "UnresponsiveAxisError", "calibrate", "matrix_uncertainty",
           "RESPONSE_RATIO"]


#: An axis whose gain is not this many standard deviations above zero does not respond.
RESPONSE_RATIO = 10.0


class UnresponsiveAxisError(ValueError):
    """An axis whose reading does not follow the motion (dead, disconnected, or noise only)."""


class ExcitationError(ValueError):
    """The motion leaves states unexcited; ``states`` names them."""

    def __init__(self, states, levels, floor):
        self.states = list(states)
        super().__init__("motion leaves unexcited: " + ", ".join(
            f"{s} ({lv:.2g} m/s^2 at the reading)" for s, lv in zip(states, levels))
            + f"; each needs >= {floor:g} m/s^2 of variation no other state explains")


@dataclass
class Calibration:
    array: SensorArray           # the refined parameters
    sd: np.ndarray               # (n, 7) their standard deviations
    linear: SensorArray          # the linear-phase estimate (the refinement's start)
    residual_rms: np.ndarray     # (n,) reading units, after refinement
    excitation: np.ndarray       # (12,) partial rms of each state at the reading, m/s^2
    samples: int
    M: np.ndarray                # (12, n) pinv(C) of the calibrated array
    fitted: np.ndarray           # (K, n) the model's readings with the refined parameters


def matrix_uncertainty(array, sd):
    """Standard deviation of every entry of C (n x 12) from the parameters' (n x 7), to first
    order and without their correlations (differences of C over each parameter's sd)."""
    rho = array.parameters()
    out = np.zeros((array.n, 12))
    for p in range(7):
        step = np.where(sd[:, p] > 0, sd[:, p], 0.0)
        up, down = rho.copy(), rho.copy()
        up[:, p] += 0.5 * step
        down[:, p] -= 0.5 * step
        diff = SensorArray.from_parameters(up).measurement_matrix() - SensorArray.from_parameters(down).measurement_matrix()
        out += diff ** 2
    return np.sqrt(out)


def calibrate(states, readings, labels=None, max_lag=0, kappa_prior=None, prior_sd=0.05,
              floor=EXCITATION_FLOOR):
    """Calibrate every axis. ``states``: BodyStates (kinematic a, omega, alpha, g_body) at the
    readings' samples (K, n). Raises ExcitationError or estimator.GeometryError."""
    readings = np.asarray(readings, dtype=float)
    x_f = specific_state(states.a, states.omega, states.alpha, states.g_body)
    missing, level = unexcited(x_f, floor)
    if missing:
        raise ExcitationError(missing, [level[STATES.index(s)] for s in missing], floor)
    xi = regressors(states.a - states.g_body, states.omega, states.alpha)
    lin, _, _ = linear_phase(xi, readings, labels=labels)
    fits = []
    for i, start in enumerate(lin.parameters()):
        fit = refine_axis(readings[:, i], xi, start, max_lag)
        fits.append(apply_prior(fit, kappa_prior, prior_sd) if kappa_prior is not None else fit)
    refined = SensorArray.from_parameters(np.array([f.rho for f in fits]), lin.labels)
    sd = np.array([f.sd for f in fits])
    for label, kappa, kappa_sd in zip(lin.labels, refined.kappa, sd[:, 0]):
        if not kappa > RESPONSE_RATIO * kappa_sd:
            raise UnresponsiveAxisError(f"axis {label} does not follow the motion: gain {kappa:.3g} +- "
                                        f"{kappa_sd:.2g} (needs more than {RESPONSE_RATIO:g} sd)")
    m = estimator(refined.measurement_matrix(), "calibrated array", uncertainty=matrix_uncertainty(refined, sd))
    fitted = np.column_stack([predict(f.rho, xi) for f in fits])
    return Calibration(refined, sd, lin, np.array([f.residual_rms for f in fits]),
                       level, len(readings), m, fitted)
