"""Which states of (2.30) a recording excites.

A state is excited when the part of it that no other state explains (the residual of its
least-squares fit on the other eleven and a constant, which the bias absorbs) varies enough
to move a reading: its rms, with the angular states multiplied by a nominal arm length
(their effect on a reading is alpha r or omega^2 r), must reach ``floor`` m/s^2.

The default floor, 0.05 m/s^2 at a 0.1 m arm, is about one ADXL345 LSB at +-4 g; below it a
recording of a minute pins a position to no better than a few millimetres
(docs/accelerometers.md).
"""

import numpy as np

from bioflight.models.accel.kinematics import STATES

__all__ = ["partial_rms", "unexcited", "EXCITATION_FLOOR", "ARM_M"]

EXCITATION_FLOOR = 0.05
ARM_M = 0.1


def partial_rms(x):
    """rms of each column of x (K, 12) after removing its least-squares fit on the others and a constant."""
    x = np.asarray(x, dtype=float)
    x = x - x.mean(0)
    out = np.empty(x.shape[1])
    for j in range(x.shape[1]):
        others = np.delete(x, j, axis=1)
        coef, *_ = np.linalg.lstsq(others, x[:, j], rcond=None)
        out[j] = np.sqrt(np.mean((x[:, j] - others @ coef) ** 2))
    return out


def unexcited(x, floor=EXCITATION_FLOOR, arm_m=ARM_M, states=STATES):
    """(names, partial rms in reading units m/s^2) of the states below ``floor``."""
    scale = np.array([1.0] * 3 + [arm_m] * 9)
    level = partial_rms(x) * scale
    return [s for s, v in zip(states, level) if not v >= floor], level
