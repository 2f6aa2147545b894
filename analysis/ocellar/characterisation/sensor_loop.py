"""Open-loop sensor simulation: motion -> photodiode irradiance -> SPICE -> (p_hat, q_hat).

The chain of ch. 3.2 with the stepper motor replaced by a motion profile
(``bioflight.models.motion``), the laboratory by the procedural scene
(``bioflight.models.scene``) and the MPU-6000 by ``bioflight.models.gyro``:

1-2. **Viewpoint and rendering** are ``viewpoint``'s: the sensor in the most open clearing of
   ``make_scene(seed)``, each photodiode a ray bundle, and each single-axis motion's irradiance a
   function of one angle beta, rendered once on a
   fine beta grid per axis (:class:`AxisTable`, 0.05 deg by default) and read by
   linear interpolation at the 1 kHz samples; a rotation about the opposite axis
   (azimuth + 180 deg) reuses the table with beta -> -beta. Motions that are not
   single-axis are rendered sample by sample (``method="direct"``). A finite ray
   bundle makes the irradiance step slightly whenever a ray crosses an edge (horizon,
   wall, texture); a real photodiode would not. The table's linear interpolation
   turns each step into a ramp one grid cell wide; what is left is a small, fixed
   irregularity of the luminance-angle map (about 0.05 uW/cm^2 rms with 4096 rays)
   that the band-pass differentiates into noise-like ripple at low rates.
3. **SPICE.** The irradiance samples drive the chain's global light nodes through
   one XSPICE ``filesource`` (a table file, linear interpolation between samples).
   An inline PWL source was tried first: ngspice 46 took 28 s to read and run a
   30 s record at 1 kHz, because every PWL corner is a forced time point; the file
   source ran the same record in 2.7 s. (LTspice's ``PWL file=`` form is not
   ngspice syntax: ngspice 46 stops with "parameter value out of range or the
   wrong type".) The operating point is solved with the
   file's first row (the file source's value at t = 0), so the circuit starts in
   the steady state of the initial irradiance. ``tran`` steps one sample at a time
   (:data:`STEP_OPTIONS`, see there for why and for the error of that step); the slow
   sines of a stepped-sine sequence run as pieces of their own that step, and read the
   table, every few samples (:func:`pieces`).
4. **Outputs.** v(p_hat) - v(vref) and v(q_hat) - v(vref) are resampled by a cubic
   spline onto the uniform sample grid, beside the true body rates and the gyro
   model's output.

Steps 1 and 2 live in ``viewpoint`` (their renders are cached on that module's text, so
an edit here keeps them); its names are re-exported here.
"""

from __future__ import annotations

import math
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline

from bioflight.analysis.ocellar.chain import LIGHT_NODES, stage_chain4
from bioflight.analysis.ocellar.characterisation.viewpoint import (
    CHANNEL_DIRECTIONS,
    RENDER_SOURCES,
    TABLE_STEP,
    AxisTable,
    Viewpoint,
    motion_irradiance,
    open_position,
    open_viewpoint,
)
from bioflight.analysis.tools.ngspice import Analysis, run_deck, vector
from bioflight.models.gyro import MPU6000_DLPF3

__all__ = ["CHANNEL_DIRECTIONS", "TABLE_STEP", "RENDER_SOURCES", "STEP_OPTIONS", "Viewpoint", "AxisTable",
           "open_position", "open_viewpoint", "motion_irradiance", "spice_transient", "Piece", "stride_for",
           "pieces", "piece_transient", "join_pieces", "LoopResult", "prepare_inputs", "finish_loop",
           "run_loop", "uniform_times"]

#: The transient's step control. ngspice's truncation-error estimate (on the capacitor
#: charges) reads every slope break of the linearly interpolated 1 kHz irradiance as
#: curvature: with it the step fell to 0.2-0.4 ms and a quarter of the steps were rejected,
#: about 3.8 solved points per sample, for breaks that are an artefact of the table and
#: carry no signal. A charge tolerance far above any charge in the circuit turns that
#: estimate off, and the step is the maximum step, one sample (``spice_transient``'s
#: ``tmax``). Its error is the trapezoidal rule's frequency warp, w -> (2/h) tan(w h / 2):
#: a relative (w h)^2 / 12, 1.3e-3 at 125 rad/s with h = 1 ms, which moves the rate
#: response by that times |d ln H / d ln w| <= 0.65 (under 0.1 % in gain, 0.05 deg in phase);
#: ``tests/test_characterisation.py`` bounds the difference to a run at half the step.
STEP_OPTIONS = ".options chgtol=1e3"


def uniform_times(duration, fs):
    """Sample instants 0, 1/fs, ... up to ``duration`` inclusive."""
    n = int(round(duration * fs)) + 1
    return np.arange(n) / fs


def spice_transient(chain, times, irradiance, extra_nodes=(), tmax=None, name="sensor_loop", timeout=600,
                    out_times=None):
    """Transient of ``chain`` with the light nodes driven by ``irradiance`` samples.

    Parameters
    ----------
    chain : Chain
    times : array_like, shape (K,)
        Sample times starting at 0 (s), uniform but for a shorter last interval.
    irradiance : array_like, shape (K, n_channels)
        uW/cm^2, columns in ``chain.channels`` order.
    extra_nodes : sequence of str
        Chain node roles (``'pd_right'``, ``'bp_left'``...) to return as well.
    tmax : float, optional
        The internal time step (default one sample; :data:`STEP_OPTIONS`).
    out_times : array_like, optional
        Where the outputs are resampled (default ``times``).

    Returns
    -------
    dict
        'p_hat', 'q_hat' (V about vref) and each extra node (V, absolute) on ``out_times``;
        'extremes': {role: (min, max)} over ngspice's own time points; 'seconds'.
    """
    times = np.asarray(times, dtype=float)
    e = np.asarray(irradiance, dtype=float)
    if e.shape != (times.size, len(chain.channels)):
        raise ValueError(f"irradiance has shape {e.shape}, expected {(times.size, len(chain.channels))}")
    dt = float(times[1] - times[0])
    tmax = dt if tmax is None else tmax
    lights = [LIGHT_NODES[c] for c in chain.channels]
    roles = ["p_hat", "q_hat", "vref"] + [r for r in extra_nodes if r in chain.nodes]
    vectors = [f"v({chain.node(r)})" for r in roles]
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bioflight-loop-") as work:
        table = Path(work) / "light.txt"
        np.savetxt(table, np.column_stack([times, e]), fmt="%.9g")
        ports = " ".join(f"{n} 0" for n in lights)
        zeros = " ".join("0" for _ in lights)
        ones = " ".join("1" for _ in lights)
        lines = chain.supply_lines() + [
            f"ALIGHT %vd([{ports}]) light_table",
            f'.model light_table filesource (file="{table}" amploffset=[{zeros}] amplscale=[{ones}] '
            "timeoffset=0 timescale=1 timerelative=false amplstep=false)",
            STEP_OPTIONS,
            ".save " + " ".join(vectors),     # only what is read back: less to store per point
        ]
        deck = f"* {chain.name}: sensor loop, {times[-1]:g} s\n" + chain.text + "\n".join(lines)
        run = run_deck(deck, [Analysis(f"tran {dt:.9g} {times[-1]:.9g} 0 {tmax:.9g}", vectors)],
                       name=name, keep_dir=work, timeout=timeout)[0]
    t_sim = np.asarray(run["time"]).real
    t_sim, first = np.unique(t_sim, return_index=True)
    raw = {r: np.asarray(vector(run, v)).real[first] for r, v in zip(roles, vectors)}
    out = {"extremes": {r: (float(np.min(x)), float(np.max(x))) for r, x in raw.items()}}
    grid = times if out_times is None else np.asarray(out_times, dtype=float)
    resampled = {r: CubicSpline(t_sim, x)(grid) for r, x in raw.items()}
    out["p_hat"] = resampled["p_hat"] - resampled["vref"]
    out["q_hat"] = resampled["q_hat"] - resampled["vref"]
    for r in roles[3:]:
        out[r] = resampled[r]
    out["vref"] = resampled["vref"]
    out["seconds"] = time.perf_counter() - t0
    out["points"] = int(t_sim.size)
    return out


#: A slow piece of a stepped-sine sequence steps (and reads its table) every ``stride``
#: samples, chosen so that w h <= WARP_WH for the fastest sine of the piece: its
#: trapezoidal warp (w h)^2 / 12 and the extra interpolation loss of the thinned table,
#: about as much, stay below 2.1e-4 each (one sample at 125 rad/s: 1.3e-3).
WARP_WH = 0.05
#: ... and at most this many samples: the ray bundle's ripple that thinning aliases moved
#: the fitted p_hat of 1-3 deg sines at 2.4-6 rad/s by up to 5e-4 at 8 samples per step,
#: by at most 1.1e-4 at 4.
MAX_STRIDE = 4


@dataclass(frozen=True)
class Piece:
    """Samples ``first`` .. ``stop - 1`` of a run, simulated as one transient that steps
    ``stride`` samples (see :func:`pieces`)."""
    first: int
    stop: int
    stride: int


def stride_for(omega, fs):
    """Samples per step for a sine of ``omega`` rad/s: w h <= WARP_WH, at most MAX_STRIDE."""
    return int(max(1, min(MAX_STRIDE, math.floor(WARP_WH * fs / omega + 1e-9))))


def pieces(motion, n, fs):
    """How the ``n`` samples of a run are simulated: a list of :class:`Piece`.

    A stepped-sine :class:`~bioflight.models.motion.Sequence` is cut at the segment starts
    where the stride (:func:`stride_for` of the segment's frequency) changes, and each
    piece starts from the operating point of its first sample. That is the segments' own
    design (``motion.sine_segment``): each starts at beta = 0 and settles for at least
    0.1 s, ten of the circuit's slowest time constants (1/wL, about 10 ms; the reference
    divider does not see the signal), before its fit window, so what came before is
    forgotten either way. A slow sine's table is thinned to every ``stride``-th sample:
    the signal is a few harmonics of w, and what the thinning leaves out is the ripple of
    the finite ray bundle crossing edges, which a real photodiode would not make.
    Anything else (the chirp) is one piece at one sample per step.
    """
    segs = getattr(motion, "segments", None)
    if not segs or not all(hasattr(getattr(sg.motion, "waveform", None), "omega") for sg in segs):
        return [Piece(0, n, 1)]
    cuts = []
    for sg in sorted(segs, key=lambda sg: sg.start):
        first = min(n, max(0, math.ceil(sg.start * fs - 1e-9)))
        stride = stride_for(sg.motion.waveform.omega, fs)
        if not cuts:
            cuts.append([0, stride])
        elif stride != cuts[-1][1] and first > cuts[-1][0]:
            cuts.append([first, stride])
    bounds = [c[0] for c in cuts] + [n]
    return [Piece(a, b, c[1]) for a, b, c in zip(bounds[:-1], bounds[1:], cuts) if b > a]


def piece_transient(chain, times, irradiance, piece, extra_nodes=(), name="sensor_loop"):
    """:func:`spice_transient` of one :class:`Piece`, on its own clock from 0, the table
    thinned to every ``stride``-th sample (and the piece's last), the outputs on the
    piece's full sample grid."""
    t = np.asarray(times, dtype=float)[piece.first:piece.stop]
    e = np.asarray(irradiance, dtype=float)[piece.first:piece.stop]
    rows = np.arange(0, t.size, piece.stride)
    if rows[-1] != t.size - 1:
        rows = np.append(rows, t.size - 1)
    local = t - t[0]
    dt = float(times[1] - times[0])
    return spice_transient(chain, local[rows], e[rows], extra_nodes, piece.stride * dt, name, out_times=local)


def join_pieces(parts):
    """One :func:`spice_transient` answer from the answers of consecutive pieces."""
    if len(parts) == 1:
        return parts[0]
    out = {k: np.concatenate([p[k] for p in parts]) for k, v in parts[0].items() if isinstance(v, np.ndarray)}
    out["extremes"] = {r: (min(p["extremes"][r][0] for p in parts), max(p["extremes"][r][1] for p in parts))
                       for r in parts[0]["extremes"]}
    out["seconds"] = sum(p["seconds"] for p in parts)
    out["points"] = sum(p["points"] for p in parts)
    return out


@dataclass
class LoopResult:
    """One simulated run of the open-loop rig.

    Arrays are on the uniform grid ``t`` (s). Rates in rad/s, angles in rad,
    irradiance in uW/cm^2, p_hat and q_hat in volts about vref.
    """
    t: np.ndarray
    motion: object
    channels: tuple
    angle: np.ndarray
    rate: np.ndarray
    p: np.ndarray
    q: np.ndarray
    irradiance: np.ndarray
    p_hat: np.ndarray
    q_hat: np.ndarray
    gyro_p: np.ndarray
    gyro_q: np.ndarray
    nodes: dict = field(default_factory=dict)
    extremes: dict = field(default_factory=dict)
    spice_seconds: float = 0.0
    render_seconds: float = 0.0
    spice_points: int = 0

    @property
    def fs(self):
        """Sample rate (Hz)."""
        return 1.0 / (self.t[1] - self.t[0])


def prepare_inputs(motion, duration, viewpoint, channels, fs=1000.0, method="table"):
    """Times, stimulus and irradiance of a run (the part that needs no SPICE)."""
    t = uniform_times(duration, fs)
    r0 = viewpoint.render_seconds
    e = motion_irradiance(viewpoint, motion, t, channels, method)
    return t, e, viewpoint.render_seconds - r0


def finish_loop(motion, t, e, spice, channels, gyro, render_seconds, keep_nodes=True):
    """Assemble a :class:`LoopResult` from the inputs and a :func:`spice_transient` answer."""
    p, q, _ = motion.body_rates(t)
    gp = gyro.simulate(lambda x: motion.body_rates(x)[0], t)
    gq = gyro.simulate(lambda x: motion.body_rates(x)[1], t)
    extra = {k: v for k, v in spice.items() if k.startswith(("pd_", "bp_", "cm"))} if keep_nodes else {}
    return LoopResult(t, motion, tuple(channels), motion.angle(t), motion.rate(t), p, q, e,
                      spice["p_hat"], spice["q_hat"], gp, gq, extra, spice["extremes"],
                      spice["seconds"], render_seconds, spice["points"])


def run_loop(motion, duration, chain=None, viewpoint=None, fs=1000.0, gyro=None, method="table",
             extra_nodes=(), tmax=None, name="sensor_loop"):
    """Simulate the rig for ``duration`` seconds of ``motion``.

    Parameters
    ----------
    motion : AxisMotion or Sequence (bioflight.models.motion), or anything with
        ``rotations(t)``, ``body_rates(t)``, ``angle(t)``, ``rate(t)``.
    duration : float
        Record length (s).
    chain : Chain, optional
        Default :func:`stage_chain4`; any Chain (e.g. the board's exported netlist) works.
    viewpoint : Viewpoint, optional
        Default :func:`open_viewpoint` (seed 0).
    fs : float
        Sample rate of the irradiance table and of the outputs (Hz).
    gyro : Gyro, optional
        Default MPU-6000 at DLPF_CFG = 3.
    method : 'table' or 'direct'
        Rendering (see module docstring).
    extra_nodes : sequence of str
        Chain node roles to keep (``'pd_right'``, ``'bp_right'``).
    tmax : float, optional
        One transient at this step; default the :func:`pieces` of ``motion``.

    Returns
    -------
    LoopResult
    """
    chain = stage_chain4() if chain is None else chain
    viewpoint = open_viewpoint() if viewpoint is None else viewpoint
    gyro = MPU6000_DLPF3 if gyro is None else gyro
    t, e, rs = prepare_inputs(motion, duration, viewpoint, chain.channels, fs, method)
    if tmax is None:
        spice = join_pieces([piece_transient(chain, t, e, pc, extra_nodes, f"{name}_{k}")
                             for k, pc in enumerate(pieces(motion, t.size, fs))])
    else:
        spice = spice_transient(chain, t, e, extra_nodes, tmax, name)
    return finish_loop(motion, t, e, spice, chain.channels, gyro, rs)
