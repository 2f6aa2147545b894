"""``bioflight accel calibrate``: a recording in, ``calibration.json`` and figures out.

Steps (docs/accelerometers.md):

1. read and check the recording (``recording``); the cutoff, unless fixed, from the readings'
   band (``models.accel.calibration.cutoff``); a mocap export's common mistakes (positions in
   millimetres, quaternions scalar-last or world to body) found from the data and refused;
2. body states: from poses smoothed at twice the cutoff and differentiated by five-point
   differences (``models.accel.calibration.body_states``), the regressors (3.9) formed from
   them and then low-passed at the cutoff, the readings through the same two low-passes; in
   the states form, as given (filtered only when a cutoff is asked for). After the first
   smoothing everything is thinned to no less than 20 samples per cutoff period (so an hour at
   1 kHz stays small) and three cutoff periods are dropped at each end;
3. the linear phase (3.8)-(3.16), the output-error refinement, the refusal of parameters whose
   standard deviation is too large to be useful, and of a calibrated C that cannot be
   inverted (``models.accel.calibration.fit``); all of it on one BLAS thread;
4. the estimator M = pinv(C) (2.50) and E M (2.51) with the mass and inertia given.
"""

import platform
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from threadpoolctl import threadpool_limits

from bioflight.analysis.accel.recording import RecordingError
from bioflight.analysis.tools.checks import records_json
from bioflight.analysis.tools.versions import package_versions
from bioflight.models.accel.calibration.body_states import (
    PRE_FACTOR,
    edge_samples,
    filtered_regressors,
    from_poses,
    smooth_columns,
)
from bioflight.models.accel.calibration.cutoff import cutoff_for, readings_band
from bioflight.models.accel.calibration.errors_in_variables import noisy_poses, pose_noise
from bioflight.models.accel.calibration.fit import USEFUL_SD, ExcitationError, UnresponsiveAxisError, calibrate
from bioflight.models.accel.estimator import GeometryError, geometry_figures
from bioflight.models.accel.inertia import INERTIA_2_32, MASS_KG, force_torque_matrix
from bioflight.models.accel.kinematics import G0, STATES, regressors
from bioflight.models.accel.trajectory import BodyStates

__all__ = ["Settings", "CalibrationRun", "run_calibration", "calibration_record", "write_outputs"]

#: Samples kept per cutoff period after thinning.
SAMPLES_PER_PERIOD = 20
#: Cutoff periods dropped at each end (the differences are one-sided there and the filter's
#: start-up lasts about that long).
EDGE_PERIODS = 3


@dataclass
class Settings:
    cutoff_hz: object = "auto"                 # Hz; "auto": from the readings' band (states form: none);
                                               # None: states form taken as given
    kappa_prior: float = None                  # LSB per m/s^2; None: no prior
    prior_sd: float = 0.05                     # relative
    useful_sd: dict = field(default_factory=lambda: dict(USEFUL_SD))   # refuse parameters less certain
    mass_kg: float = MASS_KG
    inertia: np.ndarray = field(default_factory=lambda: INERTIA_2_32.copy())
    gravity: float = G0


@dataclass
class CalibrationRun:
    recording: object
    settings: Settings
    t: np.ndarray                 # thinned time base (s)
    states: BodyStates            # at t
    readings: np.ndarray          # filtered readings at t (K, n)
    calibration: object           # models.accel.calibration.fit.Calibration
    E: np.ndarray
    processing: dict
    runtime_s: float
    warnings: list = field(default_factory=list)   # one line each: what the user should know


#: The cutoff ``Settings.cutoff_hz`` takes by default: chosen from the readings' band.
AUTO = "auto"


def _cutoff(rec, settings):
    """(cutoff Hz or None, readings' band Hz, warnings) for the recording and the settings."""
    rate = rec.rate_hz
    ceiling = 0.5 * rate / (PRE_FACTOR * 1.25)
    edge = readings_band(rec.readings, rate)[0]
    band = round(edge, 6)
    asked = settings.cutoff_hz
    warnings = []
    if asked == AUTO:
        if rec.form == "states":
            return None, band, warnings
        cutoff = cutoff_for(edge, ceiling)
        if band > cutoff + 1e-6:
            warnings.append(f"the readings carry motion up to {band:.3g} Hz, above the highest cutoff "
                            f"{cutoff:.3g} Hz this rate allows ({rate:g} Hz): record at a higher rate")
        return cutoff, band, warnings
    if asked is not None and band > asked + 1e-6:
        warnings.append(f"the readings carry motion up to {band:.3g} Hz, above the cutoff {asked:g} Hz: "
                        "the part above it is lost (let the cutoff be chosen, or raise --cutoff-hz)")
    return asked, band, warnings


def _states_from(rec, cutoff, step, gravity):
    """Body states and the regressors xi, low-passed at ``cutoff`` (None: as given), thinned by ``step``."""
    rate = rec.rate_hz
    if rec.form == "mocap":
        if cutoff is None:
            raise RecordingError(f"{rec.path}: poses must be smoothed before they are differentiated; "
                                 "give a cutoff (--cutoff-hz) or let it be chosen (auto)")
        pre = min(PRE_FACTOR * cutoff, 0.4 * rate)
        pos, quat = rec.block("x", "y", "z"), rec.block("qw", "qx", "qy", "qz")
        states, xi = filtered_regressors(from_poses(pos, quat, rate, pre, gravity, step), rate / step, cutoff)
        s_x, s_q = pose_noise(pos, quat, rate)          # the regressors' noise: one more realisation through
        pos, quat = noisy_poses(pos, quat, s_x, s_q)     # the same chain (errors_in_variables)
        noise = filtered_regressors(from_poses(pos, quat, rate, pre, gravity, step), rate / step, cutoff)[1] - xi
        del pos, quat
        how = (f"poses smoothed by a zero-phase Butterworth low-pass (order 4 forwards and backwards) at {pre:g} Hz "
               "and differentiated by five-point central differences (velocity, acceleration, quaternion rate, "
               f"angular acceleration); the regressors (3.9) formed from these states and then low-passed at the "
               f"cutoff {cutoff:g} Hz (-6 dB) like the readings; the bias the motion capture's noise "
               f"(estimated {1e3 * s_x:.3g} mm, {np.degrees(s_q):.3g} deg) leaves in the fit removed")
        return states, xi, how, pre, (noise, s_x, s_q)
    names = (("ax", "ay", "az"), ("p", "q", "r"), ("pdot", "qdot", "rdot"), ("gx", "gy", "gz"))
    given = BodyStates(*(rec.block(*n) for n in names))
    states, xi = filtered_regressors(given, rate, cutoff)
    states = BodyStates(*(v[::step] for v in (states.a, states.omega, states.alpha, states.g_body)))
    filtered = (f"; the regressors (3.9) formed from them, then low-passed like the readings (zero-phase "
                f"Butterworth, order 4 forwards and backwards, cutoff {cutoff:g} Hz)" if cutoff else
                "; neither states nor readings filtered")
    how = "body states as recorded" + filtered
    return states, xi[::step], how, None, None


#: Seconds of a recording the reading of its columns is tried on (from the start).
TRIAL_S = 20.0
#: An alternative reading of the columns that fits the readings this much better is taken as
#: the file's meaning (a mistake), since a right reading leaves only noise and a wrong one the motion.
MISTAKE_RATIO = 0.5


def _fit_rms(position, quaternion, readings, rate, cutoff, gravity):
    """Mean rms residual (LSB) of the linear phase (3.8) on poses read one way."""
    step = max(1, int(rate // (SAMPLES_PER_PERIOD * cutoff)))
    states = from_poses(position, quaternion, rate, cutoff, gravity, step)
    xi = regressors(states.a - states.g_body, states.omega, states.alpha)
    z = smooth_columns(readings, rate, cutoff, step)
    edge = EDGE_PERIODS * edge_samples(rate / step, cutoff)
    xi, z = xi[edge:-edge], z[edge:-edge]
    design = np.column_stack([xi, np.ones(len(xi))])
    coef, *_ = np.linalg.lstsq(design, z, rcond=None)
    return float(np.mean(np.sqrt(np.mean((z - design @ coef) ** 2, axis=0))))


def _check_meaning(rec, cutoff, gravity):
    """Refuse the common mistakes of a mocap export, found from the data: positions in
    millimetres, quaternions scalar-last, quaternions world to body. Each alternative is read
    and the linear phase fitted on the first TRIAL_S; one that fits far better names the mistake."""
    k = min(rec.samples, int(TRIAL_S * rec.rate_hz))
    if k < 2 * EDGE_PERIODS * edge_samples(rec.rate_hz, cutoff) + 50:
        return
    pos = rec.block("x", "y", "z")[:k]
    q = rec.block("qw", "qx", "qy", "qz")[:k]
    z = rec.readings[:k]
    given = _fit_rms(pos, q, z, rec.rate_hz, cutoff, gravity)
    span = float(np.max(np.ptp(pos, axis=0)))
    share = np.mean(np.abs(q), axis=0)
    tries = {"mm": (pos / 1000.0, q), "scalar-last": (pos, q[:, [3, 0, 1, 2]]),
             "conjugate": (pos, q * np.array([1.0, -1.0, -1.0, -1.0]))}
    fits = {name: _fit_rms(p, qq, z, rec.rate_hz, cutoff, gravity) for name, (p, qq) in tries.items()}
    name = min(fits, key=fits.get)
    alt = fits[name]
    if not alt < MISTAKE_RATIO * given:
        return
    fit = f"the readings fit to {alt:.3g} LSB rms read so, {given:.3g} LSB as given"
    if name == "mm":
        raise RecordingError(f"{rec.path}: positions look like millimetres (they span {span:.4g}, and divided by "
                             f"1000 {fit}); the recording format expects metres")
    if name == "scalar-last":
        raise RecordingError(f"{rec.path}: quaternions look scalar-last (x, y, z, w: the last column holds the "
                             f"largest mean magnitude, |qw| |qx| |qy| |qz| = {' '.join(f'{v:.2f}' for v in share)}, "
                             f"and {fit}); "
                             "the recording format expects qw, qx, qy, qz, scalar first")
    raise RecordingError(f"{rec.path}: quaternions look conjugated (world to body: with qx, qy, qz negated {fit}); "
                         "the recording format expects body-to-world quaternions")


def _too_short(rec, cutoff):
    need = 2 * EDGE_PERIODS * edge_samples(rec.rate_hz, cutoff) + 50 if cutoff else 50
    if rec.samples < need:
        raise RecordingError(f"{rec.path}: {rec.samples} samples at {rec.rate_hz:g} Hz; the smoothing drops "
                             f"{EDGE_PERIODS} cutoff periods at each end, so at least {need} are needed "
                             "(record longer)")


def _prepare(rec, settings):
    rate = rec.rate_hz
    _too_short(rec, 0.5 * rate / (PRE_FACTOR * 1.25))       # the least any cutoff needs
    try:
        cutoff, band, warnings = _cutoff(rec, settings)
    except ValueError as exc:
        raise RecordingError(f"{rec.path}: {exc}") from None
    _too_short(rec, cutoff)
    step = max(1, int(rate // (SAMPLES_PER_PERIOD * cutoff))) if cutoff else 1
    try:
        if rec.form == "mocap" and cutoff:
            _check_meaning(rec, cutoff, settings.gravity)
        states, xi, how, pre, mocap = _states_from(rec, cutoff, step, settings.gravity)
    except ValueError as exc:                   # a cutoff at or above Nyquist
        raise RecordingError(f"{rec.path}: {exc}") from None
    kept_rate = rate / step
    edge = EDGE_PERIODS * edge_samples(kept_rate, cutoff) if cutoff else 0
    total = len(states.a)
    keep = slice(edge, total - edge)
    states = BodyStates(*(np.ascontiguousarray(v[keep]) for v in (states.a, states.omega, states.alpha,
                                                                  states.g_body)))
    xi = np.ascontiguousarray(xi[keep])
    noise = None if mocap is None else np.ascontiguousarray(mocap[0][keep])
    z = rec.readings                            # filtered a block of columns at a time (small temporaries)
    if pre is not None:                         # the poses' first low-pass, then the cutoff's, as the regressors
        z = smooth_columns(smooth_columns(z, rate, pre, step), kept_rate, cutoff)
    elif cutoff:
        z = smooth_columns(z, rate, cutoff, step)
    z = np.ascontiguousarray(z[keep], dtype=float)
    chosen = ("the readings' band (10 dB over their noise floor), rounded up" if settings.cutoff_hz == AUTO and cutoff
              else "none: the states form taken as given" if cutoff is None else "given (--cutoff-hz)")
    processing = {"rate_hz": rate, "states": how, "cutoff_hz": cutoff, "cutoff_from": chosen, "readings_band_hz": band,
                  "pre_smoothing_hz": pre, "thinning": step, "edge_samples_dropped": edge, "samples_used": len(z),
                  "max_lag": int(np.ceil(2 * kept_rate / cutoff)) if cutoff else 0,
                  "mocap_noise": None if mocap is None else {"position_mm": 1e3 * mocap[1],
                                                              "attitude_deg": float(np.degrees(mocap[2]))}}
    return rec.t[::step][keep], states, xi, noise, z, processing, warnings


def run_calibration(rec, settings=None):
    """Calibrate the array of a :class:`recording.Recording`. Problems are RecordingErrors."""
    settings = settings or Settings()
    started = time.perf_counter()
    with threadpool_limits(1):                  # small matrices: threads only contend on a busy machine
        t, states, xi, noise, z, processing, warnings = _prepare(rec, settings)
        try:
            cal = calibrate(states, z, rec.labels, processing["max_lag"], settings.kappa_prior, settings.prior_sd,
                            xi=xi, limits=settings.useful_sd, noise=noise)
        except (ExcitationError, UnresponsiveAxisError) as exc:
            raise RecordingError(f"{rec.path}: {exc}") from None
        except GeometryError as exc:
            raise RecordingError(f"{rec.path}: after calibration, {exc}") from None
    e = force_torque_matrix(settings.mass_kg, settings.inertia)
    used = replace(settings, cutoff_hz=processing["cutoff_hz"])
    return CalibrationRun(rec, used, t, states, z, cal, e, processing, time.perf_counter() - started, warnings)


def _sd_text(p):
    text = (f"sandwich covariance of the output-error fit with Newey-West weights over {p['max_lag']} lags "
            "(coloured residuals)")
    if p.get("mocap_noise") is None:
        return text + ": the reading noise (the states taken as given)"
    return (text + ": the residuals hold the reading noise and the motion capture's noise carried into the "
            "regressors; the regressors are filtered after their products are formed, so the smoothing leaves no "
            "bias of its own, and the bias the motion capture's noise leaves (errors in the variables) is removed "
            "before the sds are stated")


def calibration_record(run):
    """The content of calibration.json (see docs/accelerometers.md for every field)."""
    cal, s = run.calibration, run.settings
    arr, sd = cal.array, cal.sd
    axes = []
    for i, label in enumerate(arr.labels):
        axes.append({"axis": label,
                     "kappa": arr.kappa[i], "kappa_sd": sd[i, 0],
                     "bias": arr.bias[i], "bias_sd": sd[i, 1],
                     "azimuth_deg": float(np.degrees(arr.azimuth[i])), "azimuth_deg_sd": float(np.degrees(sd[i, 2])),
                     "elevation_deg": float(np.degrees(arr.elevation[i])),
                     "elevation_deg_sd": float(np.degrees(sd[i, 3])),
                     "x": arr.positions[i, 0], "x_sd": sd[i, 4], "y": arr.positions[i, 1], "y_sd": sd[i, 5],
                     "z": arr.positions[i, 2], "z_sd": sd[i, 6], "residual_rms": cal.residual_rms[i]})
    lin = cal.linear
    linear = [{"axis": label, "kappa": lin.kappa[i], "bias": lin.bias[i],
               "azimuth_deg": float(np.degrees(lin.azimuth[i])), "elevation_deg": float(np.degrees(lin.elevation[i])),
               "x": lin.positions[i, 0], "y": lin.positions[i, 1], "z": lin.positions[i, 2]}
              for i, label in enumerate(lin.labels)]
    geo = geometry_figures(arr)
    rec = run.recording
    return {
        "tool": "bioflight accel calibrate",
        "versions": {"Python": platform.python_version(),
                     **package_versions(("numpy", "scipy", "matplotlib", "bioflight"))},
        "recording": {"file": str(rec.path), "form": rec.form, "samples": rec.samples,
                      "duration_s": float(rec.t[-1] - rec.t[0]), "axes": len(rec.labels)},
        "processing": {**run.processing, "cutoff_hz": s.cutoff_hz, "gravity_m_s2": s.gravity,
                       "useful_sd_limits": s.useful_sd,
                       "kappa_prior": None if s.kappa_prior is None else {"kappa": s.kappa_prior,
                                                                          "relative_sd": s.prior_sd},
                       "standard_deviations": _sd_text(run.processing)},
        "units": {"kappa": "reading units (LSB) per m/s^2", "bias": "reading units (LSB)", "angles": "deg",
                  "x, y, z": "m, body frame (front-right-down), about the pose's reference point"},
        "axes": axes,
        "linear_phase": linear,
        "excitation_m_s2": dict(zip(STATES, cal.excitation.tolist())),
        "geometry": {"condition_number": geo.condition, "rms_radius_m": geo.radius_m,
                     "states_worst_first": geo.worst},
        "states": list(STATES),
        "M": cal.M.tolist(),
        "mass_kg": s.mass_kg, "inertia_kg_m2": np.asarray(s.inertia).tolist(),
        "E": run.E.tolist(),
        "EM": (run.E @ cal.M).tolist(),
        "EM_outputs": ["Fx", "Fy", "Fz", "tau_x", "tau_y", "tau_z"],
        "EM_note": "EM (z - b) is the non-gravitational force m (a - g) and the torque about the reference point",
        "warnings": list(run.warnings),
        "runtime_s": run.runtime_s,
    }


def write_outputs(run, out_dir, truth=None):
    """calibration.json and the figures into ``out_dir``; returns their paths."""
    from bioflight.analysis.accel import plots
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(f"--out {out_dir}: cannot create the folder ({exc.strerror})") from None
    paths = {"calibration": out / "calibration.json"}
    paths["calibration"].write_text(records_json(calibration_record(run)))
    for name, fig in (("positions", plots.positions_figure(run, truth)), ("output", plots.output_figure(run)),
                      ("roll_acceleration", plots.rate_figure(run))):
        paths[name] = out / f"{name}.png"
        fig.savefig(paths[name], dpi=110)
    return paths
