"""A simulated calibration recording with known truth (no I/O: the CSV is written by
``bioflight.analysis.accel.recording``).

The vehicle follows an analytic motion (``trajectory``); motion capture sees its
position and attitude with white noise (``mocap_mm`` rms per coordinate, ``mocap_deg`` rms
per axis of a small rotation); every axis reads its specific force through its own gain
and bias, with white noise of ``noise_lsb`` rms, rounded to an integer and clipped to the
part's range. The true per-axis gains scatter by ``gain_spread`` (relative sd) about the
nominal, the biases by ``bias_lsb`` (sd).
"""

from dataclasses import dataclass

import numpy as np

from bioflight.models.accel.array import SensorArray
from bioflight.models.accel.kinematics import specific_state
from bioflight.models.accel.rotation import quat_multiply, rotation_vector_to_quat

__all__ = ["Recording", "simulate", "true_array"]


@dataclass
class Recording:
    t: np.ndarray            # (K,) s
    position: np.ndarray     # (K, 3) m, world NED, as motion capture saw it
    quaternion: np.ndarray   # (K, 4) body -> world, scalar first, as motion capture saw it
    readings: np.ndarray     # (K, n) integer LSB
    truth: SensorArray       # the true parameters of every axis
    states: object           # trajectory.BodyStates at the samples (the truth)
    clipped: int             # readings that hit the range


def true_array(nominal, rng, gain_spread=0.025, bias_lsb=6.0):
    """The nominal array with gains and biases scattered as real parts are."""
    n = nominal.n
    return SensorArray(nominal.kappa * (1 + gain_spread * rng.standard_normal(n)),
                       nominal.bias + bias_lsb * rng.standard_normal(n), nominal.azimuth, nominal.elevation,
                       nominal.positions, nominal.labels)


def simulate(array, motion, duration_s, rate_hz, rng, mocap_mm=0.1, mocap_deg=0.05, noise_lsb=0.75,
             full_scale=(-512, 511)):
    """Sample ``motion`` for ``duration_s`` at ``rate_hz`` and read ``array`` (the truth)."""
    t = np.arange(int(round(duration_s * rate_hz))) / rate_hz
    states = motion.states(t)
    pos, quat = motion.poses(t)
    x_f = specific_state(states.a, states.omega, states.alpha, states.g_body)
    z = array.readings(x_f) + noise_lsb * rng.standard_normal((len(t), array.n))
    z = np.rint(z)
    clipped = int(np.sum((z < full_scale[0]) | (z > full_scale[1])))
    z = np.clip(z, *full_scale)
    pos = pos + 1e-3 * mocap_mm * rng.standard_normal(pos.shape)
    quat = quat_multiply(quat, rotation_vector_to_quat(np.radians(mocap_deg) * rng.standard_normal((len(t), 3))))
    return Recording(t, pos, quat, z.astype(np.int32), array, states, clipped)
