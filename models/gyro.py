"""A MEMS rate gyro like the MPU-6000 of the characterisation rig (ch. 3.2).

The MPU-6000 datasheet gives, for its digital low-pass filter set to DLPF_CFG = 3,
a gyro bandwidth of 42 Hz and a delay of 4.8 ms at an output rate of 1 kHz. It does
not give the filter's structure, so this module chooses one and states it:

* **Filter**: a second-order low-pass (unity DC gain)

      G_f(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2),

  whose two free parameters are fixed by the datasheet's two numbers: the -3 dB
  bandwidth is 42 Hz, and the low-frequency group delay ``2 zeta / wn`` is 4.8 ms.
  Two second-order filters meet both: an over-damped one (zeta = 1.04, two real
  poles near 330 and 580 rad/s, a magnitude that falls monotonically) and an
  under-damped one (zeta = 0.496, peaking 1.3 dB near 23 Hz). The default is the
  over-damped one, a filter with no resonance; ``branch="underdamped"`` selects the
  other (its phase at 100 rad/s is 5 deg more negative). A first-order 42 Hz low-pass
  would delay only 3.8 ms and a Butterworth 5.4 ms, so no textbook shape fits.
* **Sampling**: the register is refreshed at 1 kHz and read by the avionics on its own
  clock, so on average the value read is half a sample old: a pure delay
  ``tau_read = 0.5 ms`` (parameter ``read_delay``; set it larger to model a reader
  that uses an older sample, e.g. one control-loop period).

  Total: ``G(s) = G_f(s) exp(-s tau_read)``.

The gyro is taken as ideal otherwise (unit scale, no bias, no noise, no cross-axis
sensitivity): it is the reference the ocellar output is compared with.

What belongs here: the model, its analytic transfer function and a time-domain
simulation (first-order-hold discretisation with ``scipy.signal.cont2discrete`` and
``lfilter``, the same result as ``scipy.signal.lsim``). No I/O.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy import optimize, signal

__all__ = ["Gyro", "MPU6000_DLPF3", "second_order_from_bandwidth_delay"]


def _bandwidth_ratio(zeta):
    """w_-3dB / wn of a unity-gain second-order low-pass with damping ``zeta``."""
    a = 1.0 - 2.0 * zeta**2
    return math.sqrt(a + math.sqrt(a * a + 1.0))


def second_order_from_bandwidth_delay(bandwidth_hz, delay_s, branch="overdamped"):
    """(zeta, wn) of ``wn^2 / (s^2 + 2 zeta wn s + wn^2)`` with the given -3 dB bandwidth
    and low-frequency group delay ``2 zeta / wn``.

    At fixed bandwidth the delay rises with zeta up to zeta = 1/sqrt(2) (Butterworth,
    sqrt(2)/w_-3dB) and falls again toward the first-order value 1/w_-3dB, so a delay
    between those two has one solution on each side: ``branch`` picks the
    ``"overdamped"`` (zeta > 1/sqrt(2)) or the ``"underdamped"`` one.

    Raises ValueError when the branch has no solution.
    """
    wb = 2.0 * math.pi * bandwidth_hz

    def mismatch(zeta):
        return 2.0 * zeta * _bandwidth_ratio(zeta) / wb - delay_s

    butterworth = 1.0 / math.sqrt(2.0)
    lo, hi = {"overdamped": (butterworth, 50.0), "underdamped": (1e-3, butterworth)}[branch]
    if mismatch(lo) * mismatch(hi) > 0:
        raise ValueError(f"no {branch} second-order low-pass has bandwidth {bandwidth_hz} Hz "
                         f"and delay {delay_s} s")
    zeta = optimize.brentq(mismatch, lo, hi, xtol=1e-14)
    return zeta, wb / _bandwidth_ratio(zeta)


@dataclass(frozen=True)
class Gyro:
    """Rate-gyro model: second-order low-pass plus a read delay.

    Parameters
    ----------
    bandwidth_hz : float
        -3 dB bandwidth of the filter (42 Hz for DLPF_CFG = 3).
    delay_s : float
        Low-frequency group delay of the filter (4.8 ms for DLPF_CFG = 3).
    sample_rate_hz : float
        Output data rate (1 kHz with the DLPF on).
    read_delay_s : float or None
        Mean age of the value read (default half a sample period).
    branch : str
        ``"overdamped"`` (default) or ``"underdamped"``: which of the two second-order
        filters with this bandwidth and delay.
    """

    bandwidth_hz: float = 42.0
    delay_s: float = 4.8e-3
    sample_rate_hz: float = 1000.0
    read_delay_s: float | None = None
    branch: str = "overdamped"

    @cached_property
    def _zeta_wn(self):
        return second_order_from_bandwidth_delay(self.bandwidth_hz, self.delay_s, self.branch)

    @property
    def zeta(self) -> float:
        """Damping ratio of the filter."""
        return self._zeta_wn[0]

    @property
    def wn(self) -> float:
        """Natural frequency of the filter (rad/s)."""
        return self._zeta_wn[1]

    @property
    def read_delay(self) -> float:
        """Pure delay added after the filter (s)."""
        return 0.5 / self.sample_rate_hz if self.read_delay_s is None else float(self.read_delay_s)

    @property
    def total_delay(self) -> float:
        """Low-frequency group delay of the whole model (s)."""
        return 2.0 * self.zeta / self.wn + self.read_delay

    def filter_tf(self) -> signal.TransferFunction:
        """G_f(s) as a scipy TransferFunction (the delay is not rational; see :meth:`response`)."""
        wn, z = self.wn, self.zeta
        return signal.TransferFunction([wn * wn], [1.0, 2.0 * z * wn, wn * wn])

    def response(self, w):
        """G(j w) = G_f(j w) exp(-j w tau_read) at angular frequencies ``w`` (rad/s)."""
        s = 1j * np.asarray(w, dtype=float)
        wn, z = self.wn, self.zeta
        return wn * wn / (s * s + 2.0 * z * wn * s + wn * wn) * np.exp(-s * self.read_delay)

    def sample_times(self, t_end, t_start=0.0):
        """Output sample instants on the 1 kHz grid from t_start to t_end inclusive."""
        n = int(math.floor((t_end - t_start) * self.sample_rate_hz + 1e-9)) + 1
        return t_start + np.arange(n) / self.sample_rate_hz

    def simulate(self, rate, times, oversample=8):
        """Gyro output at ``times`` for the input body rate ``rate``.

        Parameters
        ----------
        rate : callable or array_like
            The true rate: a function of time (evaluated exactly on a grid
            ``oversample`` times finer than ``times``), or samples at ``times``
            (then linearly interpolated onto that grid, and held at the first
            sample for the read delay before ``times[0]``).
        times : array_like
            Increasing, uniformly spaced output times (s).
        oversample : int, optional
            Sub-steps per output interval of the simulation.

        Returns
        -------
        numpy.ndarray
            The filtered rate, read ``read_delay`` late: y(t_k) = (G_f * rate)(t_k - tau_read).
            The filter starts in the steady state of the first input value.
        """
        times = np.asarray(times, dtype=float)
        if times.size < 2:
            raise ValueError("need at least two output times")
        dt = (times[-1] - times[0]) / (times.size - 1)
        tau = self.read_delay
        fine = times[0] - tau + np.arange((times.size - 1) * oversample + 1) * (dt / oversample)
        if callable(rate):
            u = np.asarray(rate(fine), dtype=float)
        else:
            u = np.interp(fine, times, np.asarray(rate, dtype=float))
        # first-order-hold discretisation: exact for the piecewise-linear input that
        # lsim(interp=True) assumes, but vectorised (lfilter) instead of a Python loop
        tf = self.filter_tf()
        num, den, _ = signal.cont2discrete((tf.num, tf.den), dt / oversample, method="foh")
        b, a = np.ravel(num), np.ravel(den)
        zi = signal.lfilter_zi(b, a) * u[0]          # steady state of the first input value
        y, _ = signal.lfilter(b, a, u, zi=zi)
        return np.asarray(y)[::oversample]


#: The rig's gyro: MPU-6000, DLPF_CFG = 3 (42 Hz, 4.8 ms), 1 kHz, read half a sample late.
MPU6000_DLPF3 = Gyro()
