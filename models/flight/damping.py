"""The rate sensors that give the roll loop its D term in table 4.1's flights (ch. 4.1.1), as
python-control systems from roll angle phi to the rate estimate (rad/s), and the two that are not the
ocellar board as SPICE subcircuits from native elements.

* **Gyro** -- ``models.gyro.MPU6000_DLPF3``: its second-order 42 Hz filter and its half-sample read
  delay (here a first-order Pade approximation, exp(-s T) ~ (1 - s T/2)/(1 + s T/2); at 0.5 ms its
  phase error is below 0.01 deg up to 100 rad/s).
* **Optic flow** -- the text gives no model; fig. 3.10 shows its estimate matching the gyro at low
  frequency and lagging it by roughly 70 deg at high frequency. Assumed: a first-order low-pass of unit
  DC gain (the text normalises it by its low-frequency gain ratio to the gyro) whose lag reaches
  :data:`OF_LAG_DEG` at :data:`OF_LAG_OMEGA`, corner OF_LAG_OMEGA / tan(OF_LAG_DEG).
* **Ocelli** -- the board itself in SPICE. Its linear model, for the python loop and the checks: the
  roll row of the estimator matrix over each channel's TSL14S pole and band-pass stage (3.3), times
  the scene's small-signal gain per channel (uW/cm^2 per rad of roll), divided by the board's rate
  scale (V per rad/s) -- "normalised by the high frequency gain ratio" to the gyro, which in the
  ocelli's differentiator band is that scale.
* **Complementary** (4.1): p_hat = f_c p_ocelli + (1 - f_c) p_OF, f_c = 0.89.
"""

import math

import control as ct

from bioflight.models.gyro import MPU6000_DLPF3
from bioflight.models.ocellar import bandpass as bp

__all__ = ["FC", "OF_LAG_DEG", "OF_LAG_OMEGA", "of_corner", "gyro_rate_tf", "gyro_tf", "optic_flow_rate_tf",
           "optic_flow_tf", "ocelli_channel", "ocelli_tf",
           "gyro_subckt", "optic_flow_subckt"]

#: (4.1)
FC = 0.89
#: the optic-flow sensor's lag at high frequency read off fig. 3.10 (an assumption, see the module)
OF_LAG_DEG = 70.0
OF_LAG_OMEGA = 100.0


def of_corner(lag_deg=OF_LAG_DEG, omega=OF_LAG_OMEGA):
    """Corner (rad/s) of the first-order optic-flow model lagging ``lag_deg`` at ``omega``."""
    return omega / math.tan(math.radians(lag_deg))


def _pade(delay):
    return ct.tf([-delay / 2, 1.0], [delay / 2, 1.0])


def gyro_rate_tf(gyro=MPU6000_DLPF3):
    """p -> gyro reading: G_f(s) Pade(read delay)."""
    wn, z = gyro.wn, gyro.zeta
    return ct.tf([wn * wn], [1.0, 2 * z * wn, wn * wn]) * _pade(gyro.read_delay)


def gyro_tf(gyro=MPU6000_DLPF3):
    """The same as a function of phi: s G_f(s) Pade(read delay)."""
    return ct.tf([1.0, 0.0], [1.0]) * gyro_rate_tf(gyro)


def optic_flow_rate_tf(corner=None):
    """p -> optic-flow rate estimate: wc / (s + wc)."""
    wc = of_corner() if corner is None else corner
    return ct.tf([wc], [1.0, wc])


def optic_flow_tf(corner=None):
    """The same as a function of phi: s wc / (s + wc)."""
    return ct.tf([1.0, 0.0], [1.0]) * optic_flow_rate_tf(corner)


def ocelli_channel(prediction, i):
    """Channel i of a CircuitPrediction-like ``prediction`` (``matrix``, ``stages``, ``sensor`` with ``re``
    and ``fp``): irradiance (uW/cm^2) -> its share of p_hat (V), m_i RE / (1 + s / (2 pi fp)) H_bp,i(s), in
    state space (a product of the polynomials would span twenty decades and lose the response)."""
    wp = 2 * math.pi * prediction.sensor.fp
    pole = ct.ss(ct.tf([wp], [1.0, wp]))
    return ct.series(pole, ct.ss(bp.transfer_function(prediction.stages[i]))) * (
        float(prediction.matrix[0, i]) * prediction.sensor.re)


def ocelli_tf(prediction, gains, scale):
    """phi -> p_hat / scale: the sum over the channels of :func:`ocelli_channel` times the scene's gain g_i
    (uW/cm^2 per rad), over the rate scale (V per rad/s)."""
    total = None
    for i in range(len(prediction.stages)):
        if float(prediction.matrix[0, i]) * float(gains[i]) != 0.0:
            channel = ocelli_channel(prediction, i) * (float(gains[i]) / scale)
            total = channel if total is None else ct.parallel(total, channel)
    return total if total is not None else ct.ss([], [], [], [[0.0]])


def _num(x):
    return f"{float(x):.12g}"


def gyro_subckt(gyro=MPU6000_DLPF3):
    """The gyro on the plant's rate node: pins p, out. x1' = x2, x2' = wn^2 (p - x1) - 2 z wn x2 (the
    filter, out x1), then the Pade delay: y = 2 x1' ... written as y = -x1 + 2 w, w' = (x1 - w) 2/T."""
    wn, z, t = gyro.wn, gyro.zeta, gyro.read_delay
    k = 2.0 / t
    return "\n".join([
        f"* MPU-6000, DLPF 42 Hz (wn {wn:.6g} rad/s, zeta {z:.4g}), read delay {t * 1e3:g} ms (first-order Pade)",
        ".subckt gyro_rate p out",
        "Cf1 f1 0 1", "Rf1 f1 0 1e12", "Gf1 0 f1 f2 0 1",
        "Cf2 f2 0 1", "Rf2 f2 0 1e12", f"Gf2_p 0 f2 p 0 {_num(wn * wn)}", f"Gf2_f1 0 f2 f1 0 {_num(-wn * wn)}",
        f"Gf2_f2 0 f2 f2 0 {_num(-2 * z * wn)}",
        "Cw w 0 1", "Rw w 0 1e12", f"Gw_f1 0 w f1 0 {_num(k)}", f"Gw_w 0 w w 0 {_num(-k)}",
        "Bout out 0 V=2*V(w)-V(f1)",
        ".ends gyro_rate"])


def optic_flow_subckt(corner=None):
    """The optic-flow model on the plant's rate node: pins p, out; out' = wc (p - out)."""
    wc = of_corner() if corner is None else corner
    return "\n".join([
        f"* optic flow: first-order low-pass at {wc:.6g} rad/s (lags {OF_LAG_DEG:g} deg at {OF_LAG_OMEGA:g} rad/s)",
        ".subckt optic_flow p out",
        "Co o 0 1", "Ro o 0 1e12", f"Go_p 0 o p 0 {_num(wc)}", f"Go_o 0 o o 0 {_num(-wc)}",
        "Bout out 0 V=V(o)",
        ".ends optic_flow"])
