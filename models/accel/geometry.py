"""Array geometries used by the studies and the simulated recordings.

:func:`quadrotor_chips` is this project's stand-in for the array of fig. 3.15, whose
positions the dissertation does not list: eight triaxial chips (24 axes) on a DJI
FlameWheel 330 sized frame (arms at 45 deg, motors 0.165 m from the centre) -- four under
or on the arms, four on the central stack at different heights, two of them on vertical
boards, every chip turned about at least one axis. :func:`second_chips` is a different
arrangement for testing the calibration on a geometry it was not developed on.
"""

import numpy as np

from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.rotation import euler_to_matrix

__all__ = ["ADXL345_KAPPA", "chip_array", "quadrotor_chips", "second_chips", "QUADROTOR_CHIPS", "SECOND_CHIPS"]

#: ADXL345 at 10 bit, +-4 g: 1024 LSB over 8 g = 128 LSB/g = 13.05 LSB per m/s^2 (the text's
#: "256 LSB/g" beside it is the slip, docs/inconsistencies.md).
ADXL345_KAPPA = 128.0 / 9.80665

# chip: position (m) and mounting angles (roll, pitch, yaw in deg; body from chip)
QUADROTOR_CHIPS = (
    ((0.120 * np.cos(np.pi / 4), 0.120 * np.sin(np.pi / 4), 0.012), (180, 0, 45)),
    ((0.100 * np.cos(3 * np.pi / 4), 0.100 * np.sin(3 * np.pi / 4), -0.010), (0, 0, 135)),
    ((0.130 * np.cos(5 * np.pi / 4), 0.130 * np.sin(5 * np.pi / 4), 0.012), (180, 0, 225)),
    ((0.110 * np.cos(7 * np.pi / 4), 0.110 * np.sin(7 * np.pi / 4), -0.010), (0, 0, -45)),
    ((0.030, 0.020, -0.045), (0, 20, 10)),
    ((-0.035, -0.015, 0.035), (-25, 0, 100)),
    ((0.070, 0.000, -0.025), (0, 90, 0)),
    ((-0.060, 0.040, 0.020), (90, 0, -120)),
)

SECOND_CHIPS = (
    ((0.150, 0.020, 0.000), (0, 0, 0)),
    ((-0.020, 0.150, 0.015), (0, 180, 90)),
    ((-0.150, -0.030, -0.005), (30, 0, 180)),
    ((0.010, -0.140, 0.010), (0, -15, 270)),
    ((0.050, 0.050, -0.060), (45, 45, 0)),
    ((-0.050, 0.030, 0.050), (0, 90, 60)),
    ((0.000, -0.060, -0.030), (90, 0, 30)),
    ((0.080, -0.080, 0.030), (-60, 10, -30)),
)


def chip_array(chips, kappa=ADXL345_KAPPA, bias=0.0):
    pos = np.array([c[0] for c in chips])
    rot = np.array([euler_to_matrix(*np.radians(c[1])) for c in chips])
    return SensorArray.from_chips(pos, rot, kappa, bias)


def quadrotor_chips(kappa=ADXL345_KAPPA, bias=0.0):
    """The 24-axis array of this project's simulated vehicle (nominal gains, no bias)."""
    return chip_array(QUADROTOR_CHIPS, kappa, bias)


def second_chips(kappa=ADXL345_KAPPA, bias=0.0):
    return chip_array(SECOND_CHIPS, kappa, bias)
