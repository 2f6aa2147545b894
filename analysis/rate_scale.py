"""Scale of the rate outputs: volts of p_hat (q_hat) per rad/s of roll (pitch) rate.

A rotation by angles [phi, theta] changes the irradiance of photodiode i by
k_e (C_unit [phi, theta])_i, with C_unit the rows of C4 (or C3). In the differentiator
band the band-pass gives -(s/wo) RE E, so the circuit's matrix E = sigma (2k M4) turns
it into a rate: p_hat = 2 RE k_e (R2/R1) / wo * p for the 4-photodiode board.
"""

import numpy as np

from bioflight.models import bandpass as bp
from bioflight.models import estimator as est

__all__ = ["analytic_scale", "scale_from_T"]


def analytic_scale(values, re, k_e):
    """Low-frequency scale (V per rad/s) of p_hat and q_hat: 2 RE k_e (R2/R1) / wo."""
    wo = bp.characteristic_frequencies(bp.BandPass.from_values(values))["wo"]
    roll = 2 * re * k_e * values["RC2"] / values["RC1"] / wo
    pitch = 2 * re * k_e * values["RP2"] / values["RP1"] / wo
    return roll, pitch


def scale_from_T(t_matrix, omega, k_e, channels):
    """Complex rate gain (V per rad/s) from a measured end-to-end matrix T at omega.

    Irradiance E = k_e C_unit angle and angle = rate / (j omega), so
    outputs / rates = T C_unit k_e / (j omega): a 2x2 matrix, rows (p_hat, q_hat).
    """
    c_unit = est.C4_UNIT if len(channels) == 4 else est.C3_UNIT
    return np.asarray(t_matrix) @ c_unit * k_e / (1j * omega)
