"""Static force feedback and FAFB ((4.34)-(4.41)) on the 2-DOF lateral model: the two routes to
each closed loop, the algebraic loop's prediction (FAFB with K_i M B = 1 halves an actuator
disturbance at once and passes the command; static feedback halves both), the actuator-impulse
and gust responses beside tables 4.4 and 4.5, and where the model and the flights part."""

from dataclasses import dataclass

import control as ct
import numpy as np

from bioflight.analysis.tools.checks import absolute_check, bound_check, versus_text
from bioflight.models.flight import fafb, lti
from bioflight.models.flight import lateral as lat

__all__ = ["FafbStudy", "fafb_study", "fafb_checks", "reductions", "T_END", "GUST_S", "REDUCTION_BAND", "TABLE_4_4",
           "TABLE_4_5", "percent_reduction", "gust_prediction", "detrended_gust", "TEXT_POINTS", "DELAYS_S",
           "FILTER_HZ", "largest_stable_gain", "delay_study", "delay_checks", "PULSE_WIDTHS_S", "GUST_WIDTHS_S",
           "WINDOWS_S", "shape_study", "shape_checks"]

T_END = 10.0
#: the gust: a 1 m/s lateral wind d_v for this long (the flights' source blew 15 m/s at 0.5 m; a
#: linear model's reductions do not depend on the size)
GUST_S = 0.5
#: the algebraic prediction is for the instant of the disturbance; the loop's poles move with FAFB,
#: so the peak and the norm are allowed 10 percentage points about it
REDUCTION_BAND = 10.0
#: the flights' reductions (per cent): table 4.4 actuator impulse, table 4.5 gust
TABLE_4_4 = {"Mp": 54.0, "e2": 48.0}
TABLE_4_5 = {"Mp": 81.0, "e2": 82.0}
ROUTES_AGREE = 1e-6
#: "diminishes": the command's immediate acceleration cut by more than a per cent
DIMINISHED = 0.01


@dataclass
class FafbStudy:
    model: object
    k: float                       # K_i M B
    route_err: dict                # mode -> largest relative difference of the two routes
    t: np.ndarray
    impulse: dict                  # mode -> phi(t) for a unit d_i impulse
    gust: dict                     # mode -> y(t) for the d_v pulse
    p0: dict                       # mode -> p just after a unit d_i impulse, simulated on the second route
    command: dict                  # mode -> the p-dot a phi_r step makes at once: p just after a phi_r
                                   # impulse (the step's derivative), simulated on the second route
    delays: dict = None            # (tau, filtered) -> largest stable gamma (delay_study), when computed
    shapes: dict = None            # (kind, width, window) -> reductions (shape_study), when computed


def _metrics(x, t):
    return float(np.max(np.abs(x))), float(np.sqrt(np.trapezoid(x ** 2, t)))


def percent_reduction(nominal, other):
    """{'Mp', 'e2'}: per cent reductions of ``other``'s (peak, 2-norm) against ``nominal``'s."""
    return {"Mp": 100 * (1 - other[0] / nominal[0]), "e2": 100 * (1 - other[1] / nominal[1])}


def fafb_study(model=None, routes=None):
    """``routes`` replaces (closed_loop, closed_loop_by_feedback) (tests)."""
    model = model or lat.lateral()
    first, second = routes or (fafb.closed_loop, fafb.closed_loop_by_feedback)
    k = fafb.loop_gain(model)
    t = np.linspace(0.0, T_END, 5001)
    w = np.logspace(-2, 3, 300)
    err, imp, gust, p0, cmd = {}, {}, {}, {}, {}
    for mode in fafb.MODES:
        a, b = first(model, mode), second(model, mode)
        ha, hb = a(1j * w), b(1j * w)
        err[mode] = float(np.max(np.abs(ha - hb)) / np.max(np.abs(hb)))
        imp[mode] = np.squeeze(ct.impulse_response(a, t, input=1).outputs)[2]
        u = np.zeros((4, len(t)))
        u[2] = np.where(t < GUST_S, 1.0, 0.0)
        gust[mode] = ct.forced_response(a, t, u).outputs[3]
        # the instant after an impulse, on the route that closed the algebraic loop by feedback (no
        # formula for it): the impulse response's first sample
        p0[mode] = float(np.squeeze(ct.impulse_response(b, t[:2], input=1).outputs)[1, 0])
        cmd[mode] = float(np.squeeze(ct.impulse_response(b, t[:2], input=0).outputs)[1, 0])
    return FafbStudy(model, k, err, t, imp, gust, p0, cmd)


def reductions(st):
    """Per cent reductions of FAFB against the nominal loop: {'impulse': {Mp, e2}, 'gust': {Mp, e2}}."""
    out = {}
    for name, runs in (("impulse", st.impulse), ("gust", st.gust)):
        out[name] = percent_reduction(_metrics(runs["nominal"], st.t), _metrics(runs["fafb"], st.t))
    return out


#: the flights' reductions are quoted to whole per cent: "agrees" within this many points
TEXT_POINTS = 5.0
#: the gust's position peak is the drift, the same in both loops once the lag behind the air has decayed;
#: what is left of it at the window's end is at most e^(-sigma (window - width)) of the drift per loop for
#: a lag whose slowest pole is real (-sigma; the lag starts at most at the whole drift), so the peak's
#: reduction is allowed twice that (both loops), in points; and at least GUST_OVERSHOOT_POINTS, for a loop
#: whose complex poles carry it past the air's path (which the drift argument does not cover: a point is 1 %
#: of the drift, where a loop that rejected the gust as the flights did would show tens of points)
GUST_MP_LOOPS = 2
GUST_OVERSHOOT_POINTS = 1.0


def _dc_moments(sys, channel=2):
    """H(0), -H'(0) of d_v -> v of a closed loop (the position state, which nothing reads, left out):
    -C A^-1 B and C A^-2 B; and the slowest decay rate sigma of the rest (smallest |real part|)."""
    keep = [0, 1, 2]
    a, b, c = sys.A[np.ix_(keep, keep)], sys.B[keep, channel], sys.C[0, keep]
    x = np.linalg.solve(a, b)
    sigma = float(np.min(np.abs(np.linalg.eigvals(a).real)))
    return float(-c @ x), float(c @ np.linalg.solve(a, x)), sigma


def gust_prediction(model, width=GUST_S, window=T_END):
    """FAFB's reductions of the gust's lateral position, predicted from the loops' low-frequency structure
    (no simulation): with no position loop the vehicle ends where the air took it, y -> H(0) w (H = d_v -> v,
    H(0) = 1 whatever the inner loop), so the peak is the same drift in both loops. The position is the air's
    path y_a less the vehicle's lag e behind it, with int e dt = w tau, tau = -H'(0) its mean delay; after the
    gust y_a = w, so ||y||^2 = ||y_a||^2 - 2 w^2 tau + ||e||^2 to within the lag during the gust, and a lag of
    mean delay tau (first order) has ||e||^2 = w^2 tau / 2. {'Mp', 'e2', 'tol_Mp', 'tol_e2', 'H0', 'tau'}:
    the e2 tolerance is the ||e||^2 term itself, once over, in points; the peak's is what the slowest pole
    leaves of the lag at the window's end (GUST_MP_LOOPS), or the overshoot's allowance."""
    h0, tau, norm2, sigma = {}, {}, {}, {}
    air = width ** 2 * (window - width) + width ** 3 / 3
    for mode in ("nominal", "fafb"):
        h0[mode], tau[mode], sigma[mode] = _dc_moments(fafb.closed_loop(model, mode))
        norm2[mode] = air * h0[mode] ** 2 - 2 * width ** 2 * tau[mode] + width ** 2 * tau[mode] / 2
    lag = {mode: width ** 2 * tau[mode] / 2 / norm2[mode] for mode in norm2}
    return {"Mp": 100 * (1 - h0["fafb"] / h0["nominal"]),
            "e2": 100 * (1 - np.sqrt(norm2["fafb"] / norm2["nominal"])),
            "tol_Mp": max(GUST_OVERSHOOT_POINTS,
                          100 * GUST_MP_LOOPS * float(np.exp(-min(sigma.values()) * (window - width)))),
            "tol_e2": 50 * (lag["nominal"] + lag["fafb"]), "H0": h0, "tau": tau, "sigma": sigma}


def detrended_gust(model, before=2.0, width=GUST_S, window=T_END, rate=500.0):
    """Table 4.5's measure as the text takes it: a line fitted to each loop's mean path before the gust,
    extrapolated, and the error the path after the gust makes against it. {'trend': mode -> (slope,
    intercept), 'offset': mode -> the detrended error at the window's end (m), 'reduction': {Mp, e2}}.
    In the model's hover the path before the gust is y = 0, so the trend is zero and the drift stays."""
    t = np.linspace(0.0, before + window, int(round((before + window) * rate)) + 1)
    trend, offset, met = {}, {}, {}
    for mode in ("nominal", "fafb"):
        u = np.zeros((4, len(t)))
        u[2] = np.where((t >= before) & (t < before + width), 1.0, 0.0)
        y = np.asarray(ct.forced_response(fafb.closed_loop(model, mode), t, u).outputs[3])
        fit = np.polyfit(t[t < before], y[t < before], 1)
        err = (y - np.polyval(fit, t))[t >= before]
        trend[mode], offset[mode] = (float(fit[0]), float(fit[1])), float(err[-1])
        met[mode] = _metrics(err, t[t >= before])
    return {"trend": trend, "offset": offset, "reduction": percent_reduction(met["nominal"], met["fafb"])}


def fafb_checks(st):
    stage = "flight: force feedback"
    out = [bound_check(f"flight.fafb.{mode}.two_ways", "(4.40), (4.41)", err, ROUTES_AGREE, "relative", stage=stage,
                       note="the closed loop from the algebraic loop's solution against python-control's feedback "
                            "closing the inner and the attitude loops, every channel over 0.01-1000 rad/s")
           for mode, err in st.route_err.items()]
    left = 1.0 / (1.0 + st.k)
    out.append(absolute_check("flight.fafb.instant_fraction", "(4.40)", st.p0["fafb"] / st.p0["nominal"], left, 1e-9,
                              "of nominal", stage=stage,
                              note=f"roll rate just after an actuator impulse, FAFB over nominal, simulated on the "
                                   f"loop python-control's feedback closed; expected 1/(1 + K_i M B) with K_i M B = "
                                   f"{st.k:.6g} from (4.41)'s gain: the algebraic loop removes half at once"))
    out.append(absolute_check("flight.fafb.command_passes", "(4.37)-(4.39)", st.command["fafb"] / st.command["nominal"],
                              1.0, 1e-9, "of nominal", stage=stage,
                              note="the roll acceleration a phi_r step makes at once (p just after a phi_r impulse), "
                                   "FAFB over nominal, on the feedback route: the feedforward passes the command"))
    static = st.command["static"] / st.command["nominal"]
    out.append(absolute_check("flight.fafb.static_slows_command", "(4.35)", static, left, 1e-9, "of nominal",
                              stage=stage,
                              **versus_text("force feedback alone diminishes the desired acceleration response",
                                            agreement="agrees" if static < 1 - DIMINISHED else "differs"),
                              note="the same for static force feedback (4.34): expected the command cut by "
                                   f"1/(1 + K_i M B); the text's \"diminishes\" holds when the ratio is below "
                                   f"1 - {DIMINISHED:g}"))
    red = reductions(st)
    expected = 100 * (1 - left)
    for key, text in TABLE_4_4.items():
        out.append(absolute_check(f"flight.fafb.table_4_4.{key}", "table 4.4", red["impulse"][key], expected,
                                  REDUCTION_BAND, "% reduction", stage=stage,
                                  **versus_text(text, measured=red["impulse"][key], absolute=5.0),
                                  note="roll after a unit actuator impulse, "
                                       f"{'peak' if key == 'Mp' else '2-norm (4.64)'} over {T_END:g} s, FAFB against "
                                       f"nominal; expected the algebraic loop's {expected:.0f} %"))
    for mode, y in st.gust.items():
        out.append(absolute_check(f"flight.fafb.gust_drift.{mode}", "(4.62)", float(y[-1]), GUST_S * 1.0,
                                  0.01 * GUST_S, "m", stage=stage,
                                  note=f"lateral position {T_END:g} s after a {GUST_S:g} s, 1 m/s gust: with no "
                                       "position loop the vehicle moves with the air, by the gust's integral, whatever "
                                       "the inner loop"))
    pred = gust_prediction(st.model)
    for key, text in TABLE_4_5.items():
        out.append(absolute_check(f"flight.fafb.table_4_5.{key}", "table 4.5, (4.62)", red["gust"][key], pred[key],
                                  pred[f"tol_{key}"], "% reduction", stage=stage,
                                  **versus_text(text, measured=red["gust"][key], absolute=TEXT_POINTS,
                                                explained_by="gust-rejection"),
                                  note=f"lateral position after the gust, {'peak' if key == 'Mp' else '2-norm'} over "
                                       f"{T_END:g} s, FAFB against nominal; expected the drift's prediction: "
                                       + (f"both loops end where the air took them (d_v -> v is 1 at DC, H(0) = "
                                          f"{pred['H0']['nominal']:.6g} and {pred['H0']['fafb']:.6g}), so the peak, "
                                          f"the final drift, is not reduced; allowed what the slowest pole "
                                          f"(-{min(pred['sigma'].values()):.3g} 1/s) leaves of the lag at {T_END:g} s, "
                                          f"twice, or {GUST_OVERSHOOT_POINTS:g} point for an overshoot"
                                          if key == "Mp" else
                                          f"the norm of the air's path less the vehicle's lag behind it, whose mean "
                                          f"delay -H'(0) is {pred['tau']['nominal']:.3g} s nominal and "
                                          f"{pred['tau']['fafb']:.3g} s under FAFB, {pred['e2']:.2f} % predicted; "
                                          "allowed the lag's own norm once over")))
    return out


#: the loop delays of ch. 4.2.2.2 (12-20 ms) and the sensors' filter (the ADXL335 boards' 50 Hz)
DELAYS_S = (0.012, 0.016, 0.020)
FILTER_HZ = fafb.SENSOR_POLE_HZ
GAMMA_MAX = 3.0


def largest_stable_gain(model, tau, filter_hz=None, hi=GAMMA_MAX, steps=24):
    """The FAFB gain gamma at which the loop goes unstable (bisection on [0, hi]); hi when it is
    stable all the way."""
    if not fafb.unstable(fafb.closed_loop_delayed(model, hi, tau, filter_hz=filter_hz)):
        return hi
    lo = 0.0
    for _ in range(steps):
        mid = (lo + hi) / 2
        if fafb.unstable(fafb.closed_loop_delayed(model, mid, tau, filter_hz=filter_hz)):
            hi = mid
        else:
            lo = mid
    return (lo + hi) / 2


def delay_study(model=None):
    """{(tau, filtered): largest stable gamma} for tau = 0 and the loop delays, with and without the
    sensors' 50 Hz pole in the accelerometer path."""
    model = model or lat.lateral()
    return {(tau, f): largest_stable_gain(model, tau, FILTER_HZ if f else None)
            for tau in (0.0,) + DELAYS_S for f in (False, True)}


def delay_checks(boundary, k):
    """Without the filter the delayed inner loop is all-pass at high frequency: its loop gain there is
    gamma k, so it is stable for gamma k < 1 whatever the delay (and FAFB's design gamma = 1 sits on
    the boundary); with no delay the loop is algebraic and stable for every gamma of the sweep."""
    stage = "flight: force feedback"
    out = [bound_check("flight.fafb.no_delay_gain", "(4.40)", GAMMA_MAX - boundary[(0.0, False)], 0.0, "gamma",
                       stage=stage, note=f"without delay the loop stays stable up to gamma = {GAMMA_MAX:g} (the end of "
                                         "the sweep): the algebraic loop is solved exactly")]
    for tau in DELAYS_S:
        out.append(absolute_check(f"flight.fafb.delay_boundary_{1000 * tau:.0f}ms", "(4.40), ch. 4.2.2.2",
                                  boundary[(tau, False)], 1.0 / k, 1e-3, "gamma", stage=stage,
                                  note=f"largest stable FAFB gain with {1000 * tau:.0f} ms in the accelerometer path "
                                       "(Pade, all-pass); expected 1/(K_i M B): the inner loop's gain at high "
                                       "frequency, where the delay turns its phase round"))
    return out


#: the disturbances' shapes and the metric's window: actuator pulses of unit area (0 is the impulse),
#: 1 m/s gusts of these lengths, integrated over these windows
PULSE_WIDTHS_S = (0.0, 0.05, 0.2, 0.5, 1.0, 2.0)
GUST_WIDTHS_S = (0.1, 0.5, 2.0, 5.0)
WINDOWS_S = (5.0, 10.0, 20.0)


def shape_study(model=None, loops=None, rate=500.0):
    """{('pulse' | 'gust', width, window): {'Mp': %, 'e2': %}}: FAFB's reductions against the nominal loop
    for each disturbance shape and window (roll for the actuator pulse, lateral position for the gust).
    ``loops`` replaces {mode: closed loop} (tests)."""
    model = model or lat.lateral()
    loops = loops or {mode: fafb.closed_loop(model, mode) for mode in ("nominal", "fafb")}
    out = {}
    for kind, widths, channel, output in (("pulse", PULSE_WIDTHS_S, 1, 2), ("gust", GUST_WIDTHS_S, 2, 3)):
        for width in widths:
            for window in WINDOWS_S:
                t = np.linspace(0.0, window, int(round(window * rate)) + 1)
                met = {}
                for mode, sys in loops.items():
                    if width == 0.0:
                        y = lti.impulse(sys, t, input=channel)[output]
                    else:
                        u = np.zeros((4, len(t)))
                        u[channel] = np.where(t < width, 1.0 / width if kind == "pulse" else 1.0, 0.0)
                        y = lti.response(sys, t, u)[output]
                    met[mode] = _metrics(y, t)
                out[(kind, width, window)] = percent_reduction(met["nominal"], met["fafb"])
    return out


def shape_checks(shapes, k, model=None):
    """The actuator-pulse reductions stay near the algebraic loop's share whatever the pulse and the
    window; the gust's follow the drift's prediction (and vanish as the window grows: the drift
    dominates)."""
    model = model or lat.lateral()
    stage = "flight: force feedback"
    expected = 100 * (1 - 1 / (1 + k))
    pulses = [v[key] for (kind, _, _), v in shapes.items() if kind == "pulse" for key in ("Mp", "e2")]
    worst = max(pulses, key=lambda x: abs(x - expected))
    return [absolute_check("flight.fafb.shape.pulse", "table 4.4, (4.40)", worst, expected, REDUCTION_BAND,
                           "% reduction", stage=stage,
                           note=f"the reduction farthest from {expected:.0f} % over actuator pulses of "
                                f"{', '.join(f'{w:g}' for w in PULSE_WIDTHS_S)} s (unit area; 0 = impulse) and windows "
                                f"of {', '.join(f'{w:g}' for w in WINDOWS_S)} s, peak and 2-norm"),
            bound_check("flight.fafb.shape.gust", "table 4.5, (4.62)", _worst_gust(shapes, model), 1.0, "of tolerance",
                        stage=stage,
                        note=f"gusts of {', '.join(f'{w:g}' for w in GUST_WIDTHS_S)} s over the same windows, peak and "
                             "2-norm: the largest |reduction - the drift's prediction| (gust_prediction for that width "
                             "and window) in units of its tolerance")]


def _worst_gust(shapes, model):
    worst = 0.0
    for (kind, width, window), v in shapes.items():
        if kind != "gust":
            continue
        pred = gust_prediction(model, width, window)
        for key in ("Mp", "e2"):
            worst = max(worst, abs(v[key] - pred[key]) / pred[f"tol_{key}"]) if np.isfinite(v[key]) else np.inf
    return float(worst)
