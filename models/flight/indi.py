"""Incremental nonlinear dynamic inversion (INDI) in its linear form on the 2-DOF lateral model, beside
FAFB (4.40) and static force feedback (4.34), with the loop delay of ch. 4.2.2.2 and the sensors' pole.

The law. With nu the virtual control (the wanted M xdot) and u_0 the actuator's current output,

    u = u_0 + lambda K_i (nu - M xdot_meas),     K_i = pinv(M B) (4.41),  k = K_i M B = 1.

nu = M B u_r: the acceleration the attitude law's command u_r (4.56) would give the vehicle without its
own dynamics and disturbances -- (4.32)'s x_r-dot less A x, and what (4.39) says FAFB drives xdot to.
For roll it is pdot_r = L_R u_r, a double integrator with omega_n^2 = L_R K3 K1 = 56 s^-2 and
2 zeta omega_n = L_R K3 K2 = 15.6 s^-1 (zeta = 1.04): (4.56) re-read as an acceleration command.
u_0 is *modelled*: the controller's own command passed through the actuator model (here the 2-DOF
model has none: identity) and the same delay and filter as the acceleration estimate -- the
synchronisation of Smeur, Chu and de Croon (adaptive INDI for micro air vehicles, JGCD 2016), after
Sieberling, Chu and Mulder (INDI with angular acceleration prediction, JGCD 2010) on the delay. A
measured actuator output (rotor speed) would include the actuator disturbance d_i, which then cancels
against the accelerometers' view of it, and INDI would not reject it: the flights injected d_i into
the motor commands, so the modelled u_0 is the form that can answer table 4.4.

How it relates to FAFB. FAFB (4.40) with gain gamma, u = u_r - gamma K_i (M xdot - M B u_r), is the
law above with u_0 := u_r (the attitude law's command instead of the actuator's output) and
lambda = gamma: u_r + gamma K_i (M B u_r - M xdot). So FAFB with gamma = 1 is INDI that trusts the
command to be what the actuator does. Where they part: with the true u_0 = u and no delay, the
accelerometers read M xdot = M (A x + B (u + d_i) + G d) and u cancels from both sides,

    0 = lambda K_i (M B u_r - M A x - M B (u + d_i) - M G d)  =>  u = u_r - (K_i M (A x + G d))/k - d_i,

for every lambda != 0: an exact inversion that removes all of d_i at once (FAFB leaves 1/(1 + gamma k)
of it). K_i enters only as K_i/k: its size does not matter, only its direction (how vdot is weighed
against pdot). It is FAFB's limit gamma -> infinity: FAFB's solution
(1 + gamma k) u = (1 + gamma k) u_r - gamma K_i M (A x + B d_i + G d) tends to it with an error O(1/gamma).

The delay. H(s) = e^(-s tau) F(s) (F the sensors' 50 Hz pole, or 1) acts on the accelerometer estimate
and, synchronised, on u_0. Then with k = 1

    u = lambda k u_r + H (u - lambda (K_i M xdot)) = u_r - H (K_i M (A x + G d) + d_i)   (lambda = 1):

the inner loop is gone (u's own paths cancel, H u - H k u = 0), and the delay only postpones the
cancellation; for lambda != 1 what is left is 1 - (1 - lambda k) H, stable for 0 < lambda k < 2 with a
pure delay. FAFB's inner loop is 1 + gamma k H: stable only for gamma k < 1 (analysis/flight/fafb.py).
Unsynchronised (u_0 filtered but not delayed) it becomes s + w_f e^(-s tau) = 0 for lambda = 1, stable
only while w_f tau < pi/2 (5 ms at 50 Hz).

Construction. :func:`cut_loop` builds everything but the delay with python-control's ``interconnect``
(no algebraic loop is left once the delay is cut: the delay's output r is an input, its input s an
output); :func:`closed_loop` closes s -> r through a Pade approximation with ``feedback``, which
handles the Pade's feedthrough (``interconnect`` would refuse the algebraic loop). The delay channel
is scalar: K_i H (M xdot) = H (K_i M xdot), and INDI's two delayed signals enter as one,
s = u - lambda K_i (M xdot + n). Inputs (phi_r, d_i, d_v, d_p) and outputs (v, p, phi, y) as in
models/flight/fafb.py; with ``full`` also the noise inputs (w_v, w_p) and the command u as an output.

Noise. w_v, w_p are white; the estimate's noise is n = F_50(w) (one pole at the sensors' 50 Hz: the
accelerometer work's sd figures are for that bandwidth). When the path has the pole the path shapes
the noise; without it a separate pole does, so the noise reaching K_i is the same in both.
"""

import control as ct
import numpy as np
from scipy import linalg

from bioflight.models.flight import roll
from bioflight.models.flight.fafb import gain as fafb_gain
from bioflight.models.flight.lateral import M

__all__ = ["LAWS", "NOISE_HZ", "INPUTS", "OUTPUTS", "coefficients", "cut_loop", "delay_path", "closed_loop",
           "inversion", "delay_channel", "plant_input_loop", "plant_input_response", "input_sensitivity",
           "delay_margin", "response", "unstable", "stable"]

LAWS = ("nominal", "static", "fafb", "indi")
#: the acceleration estimate's bandwidth (the ADXL335 boards' RC, and the ADXL345 at 100 Hz output rate)
NOISE_HZ = 50.0
INPUTS = ["phi_r", "d_i", "d_v", "d_p"]
OUTPUTS = ["v", "p", "phi", "y"]


def coefficients(law, gain, k, u0="model"):
    """(c_r, e, g) of u = c_r u_r + F r, s = e u - g K_i (M xdot + n), r = e^(-s tau) s.

    nominal (1, 0, 0); static (1, 0, gamma); FAFB (1 + gamma k, 0, gamma); INDI with the modelled
    u_0 (lambda k, 1, lambda); INDI with u_0 := u_r is FAFB's row."""
    if law == "nominal":
        return 1.0, 0.0, 0.0
    if law == "static":
        return 1.0, 0.0, gain
    if law == "fafb":
        return 1.0 + gain * k, 0.0, gain
    if law == "indi" and u0 == "command":             # u_0 = u_r is added by cut_loop as its own term
        return gain * k, 0.0, gain
    if law == "indi" and u0 == "model":
        return gain * k, 1.0, gain
    raise ValueError(f"unknown law {law!r} / u0 {u0!r}")


def _plant4(model):
    """The lateral model with y = integral of v as a fourth state: A, B, G."""
    a4 = np.zeros((4, 4))
    a4[:3, :3] = model.A
    a4[3, 0] = 1.0
    return a4, np.vstack([model.B, [[0.0]]]), np.vstack([model.G, [[0.0, 0.0]]])


def _static(d, inputs, outputs, name):
    d = np.atleast_2d(np.asarray(d, dtype=float))
    return ct.ss(np.zeros((0, 0)), np.zeros((0, d.shape[1])), np.zeros((d.shape[0], 0)), d, inputs=inputs,
                 outputs=outputs, name=name)


def _pole(hz, inp, out, name):
    w = 2 * np.pi * hz
    return ct.ss([[-w]], [[w]], [[1.0]], [[0.0]], inputs=inp, outputs=out, name=name)


#: cut loops already built, by their arguments (a sweep over delays rebuilds the same cut); each entry
#: holds its model, so the model's id in the key cannot be reused while the entry lives
_CUTS = {}
_CUTS_MAX = 512


def cut_loop(model, law="indi", gain=1.0, filter_hz=None, sync=True, u0="model", cut_input=False,
             k1=roll.K1, k2=roll.K2, k3=roll.K3, ki=None):
    """Everything but the delay: inputs (phi_r, d_i, d_v, d_p, w_v, w_p, r) -- or (u_in, ...) with
    ``cut_input``, the plant input an external signal -- outputs (v, p, phi, y, u, s).

    ``sync=False`` (INDI only): u_0 = F(u) enters undelayed; needs the filter (u_0 = u with no filter
    is the non-causal law u = u + ...). The result is shared between calls with the same arguments
    (and the same model object): do not modify it."""
    key = (id(model), law, float(gain), filter_hz, sync, u0, cut_input, k1, k2, k3,
           None if ki is None else tuple(np.ravel(ki)))
    hit = _CUTS.get(key)
    if hit is not None and hit[0] is model:
        return hit[1]
    built = _cut_loop(model, law, gain, filter_hz, sync, u0, cut_input, k1, k2, k3, ki)
    if len(_CUTS) >= _CUTS_MAX:
        _CUTS.clear()
    _CUTS[key] = (model, built)
    return built


def _cut_loop(model, law, gain, filter_hz, sync, u0, cut_input, k1, k2, k3, ki):
    ki = fafb_gain(model) if ki is None else np.atleast_2d(ki)
    k = (ki @ M @ model.B).item()
    c_r, e, g = coefficients(law, gain, k, u0)
    desync = law == "indi" and u0 == "model" and not sync
    if desync and not filter_hz:
        raise ValueError("unsynchronised INDI needs the filter: u_0 = u undelayed is u = u + ...")
    a4, b4, g4 = _plant4(model)
    km = ki @ np.hstack([M, np.zeros((2, 1))])              # K_i M on the 4-state
    bb = np.hstack([b4, g4])
    blocks = [ct.ss(a4, bb, np.vstack([np.eye(4), km @ a4]), np.vstack([np.zeros((4, 3)), km @ bb]),
                    inputs=["u_in" if cut_input else "u_tot", "d_v", "d_p"], outputs=OUTPUTS + ["acc"], name="plant")]
    if not cut_input:
        blocks.append(ct.summing_junction(["u", "d_i"], "u_tot", name="actuator"))
    # the estimate's noise, K_i n: shaped here unless the path's own pole shapes it
    blocks.append(_static(ki, ["w_v", "w_p"], ["kw"], "noise gain"))
    if filter_hz:
        blocks.append(_static([[1.0]], ["kw"], ["kn"], "noise"))
    else:
        blocks.append(_pole(NOISE_HZ, "kw", "kn", "noise pole"))
    blocks.append(ct.summing_junction(["acc", "kn"], "q", name="estimate"))
    blocks.append(_static([[k3 * k1, -k3 * k2, -k3 * k1]], ["phi_r", "p", "phi"], ["u_r"], "attitude law"))
    if filter_hz:
        blocks.append(_pole(filter_hz, "r", "fr", "path pole"))
    else:
        blocks.append(_static([[1.0]], ["r"], ["fr"], "path"))
    terms = [(c_r, "u_r"), (1.0, "fr")]
    if law == "indi" and u0 == "command":
        blocks.append(_static([[1.0]], ["u_r"], ["u_0"], "u_0 = u_r"))
        terms.append((1.0, "u_0"))
    if desync:
        blocks.append(_pole(filter_hz, "u", "fu", "u_0 pole"))
        terms.append((1.0, "fu"))
    names = [n for _, n in terms]
    blocks.append(_static([[c for c, _ in terms]], names, ["u"], "law"))
    s_terms = [] if desync else [(e, "u")]
    s_terms.append((-g, "q"))
    blocks.append(_static([[c for c, _ in s_terms]], [n for _, n in s_terms], ["s"], "delay input"))
    first = ["u_in"] if cut_input else ["phi_r", "d_i"]
    return ct.interconnect(blocks, inputs=first + ["d_v", "d_p", "w_v", "w_p", "r"], outputs=OUTPUTS + ["u", "s"],
                           name=f"{law} cut", check_unused=False)


def delay_path(tau, order=6):
    """e^(-s tau) as a Pade approximation of ``order`` (all-pass; unit gain with tau = 0)."""
    if tau <= 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]])
    d = ct.ss(ct.tf(*ct.pade(tau, order)))
    # the companion form carries coefficients up to tau^-order: balance it (a diagonal similarity)
    _, (scale, _) = linalg.matrix_balance(d.A, permute=False, separate=True)
    return ct.ss(d.A * scale[None, :] / scale[:, None], d.B / scale[:, None], d.C * scale[None, :], d.D)


def _close_delay(cut, tau, order):
    """Close s -> r (the last input and the last output) through the delay, positive feedback, with
    python-control's ``feedback``. The external inputs are scaled first so that their feedthrough to s
    is at most 1 (the reference's reaches 1e8 at high gains, and ``feedback``'s rank test on
    I - D2 D1 would then call a regular loop singular); the feedback enters r only, so the scaling
    commutes with it and is undone after."""
    d = delay_path(tau, order)
    ni, no = cut.ninputs, cut.noutputs
    sc = 1.0 / np.maximum(1.0, np.abs(cut.D[-1]))
    sc[-1] = 1.0
    scaled = ct.ss(cut.A, cut.B * sc, cut.C, cut.D * sc)
    sel_in = np.zeros((1, no))
    sel_in[0, -1] = 1.0
    sel_out = np.zeros((ni, 1))
    sel_out[-1, 0] = 1.0
    back = ct.ss(d.A, d.B @ sel_in, sel_out @ d.C, sel_out @ d.D @ sel_in)
    closed = ct.feedback(scaled, back, sign=+1)
    return ct.ss(closed.A, closed.B[:, :-1] / sc[:-1], closed.C[:-1], closed.D[:-1, :-1] / sc[:-1])


def closed_loop(model, law="indi", gain=1.0, tau=0.0, filter_hz=None, order=6, sync=True, u0="model", full=False,
                **kw):
    """The closed loop; inputs (phi_r, d_i, d_v, d_p) and outputs (v, p, phi, y), with ``full`` also
    the noise inputs (w_v, w_p) and the command u. The nominal law reads no accelerometer: no delay."""
    if law == "nominal":
        tau, filter_hz = 0.0, None
    closed = _close_delay(cut_loop(model, law, gain, filter_hz, sync, u0, **kw), tau, order)
    name = f"lateral {law}"
    if full:
        return ct.ss(closed.A, closed.B, closed.C, closed.D, inputs=INPUTS + ["w_v", "w_p"],
                     outputs=OUTPUTS + ["u"], name=name)
    return ct.ss(closed.A, closed.B[:, :4], closed.C[:4], closed.D[:4, :4], inputs=INPUTS, outputs=OUTPUTS,
                 name=name)


def inversion(model, k1=roll.K1, k2=roll.K2, k3=roll.K3):
    """INDI with the modelled u_0 and no delay, written from the module's solution (no feedback
    call): u = u_r - K_i M (A x + G d) / k - d_i. d_i's column is zero: it is cancelled at once."""
    ki = fafb_gain(model)
    k = (ki @ M @ model.B).item()
    a4, b4, g4 = _plant4(model)
    km = ki @ np.hstack([M, np.zeros((2, 1))])
    ky = np.array([[0.0, k3 * k2, k3 * k1, 0.0]])
    a = a4 + b4 @ (-ky - km @ a4 / k)
    b = np.hstack([b4 * k3 * k1, b4 - b4, g4 - b4 @ (km @ g4) / k])
    return ct.ss(a, b, np.eye(4), np.zeros((4, 4)), inputs=INPUTS, outputs=OUTPUTS, name="lateral inversion")


def delay_channel(model, law="indi", gain=1.0, filter_hz=None, sync=True, u0="model"):
    """G(s) from the delay's output r to its input s, every other loop closed: the characteristic
    equation of the delayed loop is 1 - e^(-s tau) G(s) = 0 (SISO)."""
    cut = cut_loop(model, law, gain, filter_hz, sync, u0)
    return ct.ss(cut.A, cut.B[:, -1:], cut.C[-1:], cut.D[-1:, -1:])


def plant_input_loop(model, law="indi", gain=1.0, tau=0.0, filter_hz=None, order=6, sync=True, u0="model"):
    """L(s) at the actuator input: the plant's input cut, every loop of the controller closed
    (INDI's modelled u_0 is inside the controller); L = -(u_in -> u). None when the controller alone
    is singular (INDI with no delay and no filter: its u = u + ... is an integrator of infinite gain)."""
    if law == "nominal":
        tau, filter_hz = 0.0, None
    try:
        closed = _close_delay(cut_loop(model, law, gain, filter_hz, sync, u0, cut_input=True), tau, order)
    except ValueError:
        return None
    u = len(OUTPUTS)                                  # outputs (v, p, phi, y, u)
    return -ct.ss(closed.A, closed.B[:, :1], closed.C[u:u + 1], closed.D[u:u + 1, :1])


def plant_input_response(model, law="indi", gain=1.0, tau=0.0, filter_hz=None, omega=None, order=6, sync=True,
                         u0="model", exact=False):
    """L(j omega) at the actuator input from the frequency responses of the delay-open cut: with G the
    cut's response from (u_in, r) to (u, s) and H the delay's (the Pade's, or e^(-j w tau) with
    ``exact``), u = (G_u,in + G_u,r H G_s,in / (1 - G_s,r H)) u_in and L = -u/u_in. Exists where the
    state-space route does not (INDI's modelled u_0 through a Pade with unit feedthrough)."""
    if law == "nominal":
        tau, filter_hz = 0.0, None
    g = response(cut_loop(model, law, gain, filter_hz, sync, u0, cut_input=True), omega)
    iu, i_s = len(OUTPUTS), len(OUTPUTS) + 1
    h = np.exp(-1j * np.asarray(omega) * tau) if exact else response(delay_path(tau, order), omega)[:, 0, 0]
    u = g[:, iu, 0] + g[:, iu, -1] * h * g[:, i_s, 0] / (1.0 - g[:, i_s, -1] * h)
    return -u


def input_sensitivity(system_full):
    """S_u = 1 + (d_i -> u): the plant input's response to a disturbance added there (return
    difference route: L = 1/S_u - 1), from a ``full`` closed loop; SISO state space."""
    iu, idi = system_full.noutputs - 1, 1
    return ct.ss(system_full.A, system_full.B[:, idi:idi + 1], system_full.C[iu:iu + 1],
                 system_full.D[iu:iu + 1, idi:idi + 1] + 1.0)


def response(system, omega):
    """The frequency response at s = j omega, (len(omega), outputs, inputs): one batched LU solve of
    (sI - A) X = B (python-control's call solves point by point)."""
    a, b, c, d = (np.atleast_2d(np.asarray(m, dtype=float)) for m in (system.A, system.B, system.C, system.D))
    s = 1j * np.atleast_1d(np.asarray(omega, dtype=float))
    if system.nstates == 0:
        return np.broadcast_to(d, (len(s),) + d.shape).astype(complex)
    x = np.linalg.solve(s[:, None, None] * np.eye(a.shape[0]) - a, np.broadcast_to(b, (len(s),) + b.shape))
    return c @ x + d


def delay_margin(channel, omega):
    """The smallest delay at which a root of 1 - e^(-s tau) G(s) = 0 reaches the imaginary axis, with
    the exact delay: at a crossing |G(j w)| = 1 the root is on the axis when w tau = arg G(j w)
    (mod 2 pi). Assumes the loop is stable at tau = 0. 0 when |G| >= 1 at the top of ``omega`` (a
    neutral loop: unstable for any delay); inf when |G| never reaches 1."""
    def gain(w):
        return response(channel, w)[:, 0, 0]
    mag = np.abs(gain(omega)) - 1.0
    if mag[-1] >= 0:
        return 0.0
    best = np.inf
    for i in np.nonzero(np.sign(mag[:-1]) != np.sign(mag[1:]))[0]:
        lo, hi = omega[i], omega[i + 1]
        for _ in range(4):                          # |G| = 1 between the grid points: 4 x 64 log-spaced points
            w = np.geomspace(lo, hi, 64)
            m = np.abs(gain(w)) - 1.0
            j = int(np.nonzero(np.sign(m[:-1]) != np.sign(m[1:]))[0][0])
            lo, hi = w[j], w[j + 1]
        w = float(np.sqrt(lo * hi))
        best = min(best, float(np.mod(np.angle(gain(w)[0]), 2 * np.pi) / w))
    return best


def unstable(system, tol=1e-6):
    """True when a pole lies right of tol (the position integrator's pole at 0 is not unstable)."""
    return bool(np.any(np.real(ct.poles(system)) > tol))


def stable(system, margin=1e-6):
    """True when every pole but the position integrator's lies left of -margin: a loop on the
    boundary (FAFB with gamma k = 1 and a pure delay, neutral) is not stable. The position y is the
    fourth state and nothing reads it (its column of A is zero)."""
    a = np.asarray(system.A)
    keep = [j for j in range(a.shape[0]) if j != 3] if np.allclose(a[:, 3], 0.0) else list(range(a.shape[0]))
    return bool(np.all(np.real(np.linalg.eigvals(a[np.ix_(keep, keep)])) < -margin))
