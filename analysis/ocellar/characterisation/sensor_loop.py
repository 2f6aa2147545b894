"""Open-loop sensor simulation: motion -> photodiode irradiance -> SPICE -> (p_hat, q_hat).

The chain of ch. 3.2 with the stepper motor replaced by a motion profile
(``bioflight.models.motion``), the laboratory by the procedural scene
(``bioflight.models.scene``) and the MPU-6000 by ``bioflight.models.gyro``:

1. **Viewpoint.** The sensor sits at a fixed position, a few metres above the ground
   in the most open clearing of ``make_scene(seed)`` (the point of a grid farthest
   from every building footprint), heading north. Each photodiode is a ray bundle
   (``ray_bundle(n_rays)``, 115 deg field, cosine response); its irradiance is
   ``E = e_full * I`` (``analysis.conditions``), uW/cm^2.
2. **Rendering.** Every motion of this study turns the sensor about one fixed
   horizontal axis, so the attitude, and with it each photodiode's irradiance, is a
   function of a single angle beta. The irradiance is therefore rendered once on a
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
   (:data:`STEP_OPTIONS`, see there for why and for the error of that step).
4. **Outputs.** v(p_hat) - v(vref) and v(q_hat) - v(vref) are resampled by a cubic
   spline onto the uniform sample grid, beside the true body rates and the gyro
   model's output.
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
from bioflight.analysis.ocellar.conditions import DEFAULT as CONDITIONS
from bioflight.analysis.tools import cache
from bioflight.analysis.tools.ngspice import Analysis, run_deck, vector
from bioflight.analysis.tools.paths import ROOT
from bioflight.models import scene as sc
from bioflight.models.gyro import MPU6000_DLPF3
from bioflight.models.motion import axis_rotation

__all__ = ["CHANNEL_DIRECTIONS", "STEP_OPTIONS", "Viewpoint", "AxisTable", "open_position", "open_viewpoint",
           "motion_irradiance", "spice_transient", "LoopResult", "prepare_inputs", "finish_loop",
           "run_loop", "uniform_times"]

#: Body-axis pointing direction of each photodiode role (x forward, y right, z down).
CHANNEL_DIRECTIONS = {"fwd": (1.0, 0.0, 0.0), "aft": (-1.0, 0.0, 0.0), "right": (0.0, 1.0, 0.0),
                      "left": (0.0, -1.0, 0.0), "median": (1.0, 0.0, 0.0)}
TABLE_STEP = math.radians(0.05)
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


def _heading_matrix(heading):
    return sc.rotation_matrix(0.0, 0.0, heading)


def open_position(scene, altitude=3.0, radius=45.0, step=0.5):
    """The grid point within ``radius`` of the origin farthest from every box footprint.

    Returns (position NED with z = -altitude, clearance in metres).
    """
    g = np.arange(-radius, radius + 1e-9, step)
    x, y = np.meshgrid(g, g)
    pts = np.column_stack([x.ravel(), y.ravel()])
    pts = pts[np.hypot(pts[:, 0], pts[:, 1]) <= radius]
    if scene.n_boxes == 0:
        return np.array([0.0, 0.0, -altitude]), math.inf
    lo, hi = scene.box_min[:, :2], scene.box_max[:, :2]
    gap = np.maximum(np.maximum(lo[None] - pts[:, None], pts[:, None] - hi[None]), 0.0)
    clearance = np.linalg.norm(gap, axis=2).min(axis=1)
    best = int(np.argmax(clearance))
    return np.array([pts[best, 0], pts[best, 1], -altitude]), float(clearance[best])


@dataclass
class AxisTable:
    """Irradiance of each channel against the angle beta about one horizontal axis.

    Attributes
    ----------
    azimuth : float
        Axis azimuth (rad), in [0, pi).
    beta : numpy.ndarray
        Increasing, uniform angle grid (rad).
    irradiance : numpy.ndarray, shape (len(beta), n_channels)
        uW/cm^2.
    channels : tuple of str
    """
    azimuth: float
    beta: np.ndarray
    irradiance: np.ndarray
    channels: tuple

    @property
    def beta_max(self):
        """Largest |beta| the table covers."""
        return float(min(-self.beta[0], self.beta[-1]))

    def __call__(self, beta, sign=1.0):
        """Irradiance (K, n_channels) at angles ``sign * beta`` (linear interpolation)."""
        b = sign * np.asarray(beta, dtype=float)
        if np.any(np.abs(b) > self.beta_max + 1e-12):
            raise ValueError(f"angle {np.degrees(np.max(np.abs(b))):.2f} deg outside the table "
                             f"(+-{np.degrees(self.beta_max):.2f} deg)")
        return np.column_stack([np.interp(b, self.beta, self.irradiance[:, k])
                                for k in range(self.irradiance.shape[1])])

    def describing_gain(self, amplitude, n=4096):
        """First-harmonic gain of each channel for beta = A sin(u) (uW/cm^2 per rad).

        b1 / A with b1 = (1/pi) integral of E(A sin u) sin u du: what a sine of
        amplitude A puts into the fundamental of the irradiance, per radian.
        """
        u = (np.arange(n) + 0.5) * (2 * math.pi / n)
        e = self(amplitude * np.sin(u))
        return 2.0 * np.mean(e * np.sin(u)[:, None], axis=0) / amplitude


@dataclass
class Viewpoint:
    """A sensor pose in a scene: position, heading, ray bundle and irradiance scale."""
    scene: sc.Scene
    position: np.ndarray
    heading: float = 0.0
    bundle: sc.RayBundle = field(default_factory=lambda: sc.ray_bundle(4096))
    e_full: float = CONDITIONS.e_full
    seed: int | None = None
    clearance: float = math.nan
    tables: dict = field(default_factory=dict)
    render_seconds: float = 0.0
    cache_key: str | None = None
    cached_tables: int = 0

    def describe(self):
        """One line for the report."""
        x, y, z = self.position
        return (f"make_scene({self.seed}), position ({x:.1f}, {y:.1f}) m at {-z:.1f} m altitude "
                f"({self.clearance:.1f} m from the nearest building), heading {math.degrees(self.heading):.0f} deg, "
                f"{self.bundle.n_rays} rays per photodiode, E = {self.e_full:g} uW/cm^2 x I")

    def irradiance(self, body_rotations, channels):
        """E (K, n) for body-to-level rotations (K, 3, 3), rendered pose by pose."""
        rot = np.asarray(body_rotations, dtype=float).reshape(-1, 3, 3)
        world = _heading_matrix(self.heading) @ rot
        pos = np.broadcast_to(self.position, (rot.shape[0], 3))
        dirs = np.array([CHANNEL_DIRECTIONS[c] for c in channels])
        t0 = time.perf_counter()
        lum = sc.render_luminances(self.scene, pos, world, dirs, self.bundle)
        self.render_seconds += time.perf_counter() - t0
        return self.e_full * lum

    def table(self, azimuth, beta_max, channels, step=TABLE_STEP):
        """The cached :class:`AxisTable` for ``azimuth`` (rendered if missing or too small).

        Returns (table, sign): azimuths in [pi, 2 pi) use the table of azimuth - pi
        with beta mirrored (sign = -1).
        """
        a = math.fmod(float(azimuth), 2 * math.pi)
        a += 2 * math.pi if a < 0 else 0.0
        sign = 1.0
        if a >= math.pi - 1e-12:
            a, sign = a - math.pi, -1.0
        key = (round(a, 9), tuple(channels), round(step, 12))
        have = self.tables.get(key)
        if have is None or have.beta_max < beta_max:
            n = int(math.ceil(beta_max / step)) + 2
            beta = np.arange(-n, n + 1) * step

            def render():
                return AxisTable(a, beta, self.irradiance(axis_rotation(a, beta), channels), tuple(channels))

            if self.cache_key is None:
                have = render()
            else:       # a render depends on the scene and the viewpoint only, never on the circuit
                have, hit = cache.cached("axis-table", cache.digest(self.cache_key, key, n), render)
                self.cached_tables += hit
            self.tables[key] = have
        return have, sign


#: Source files an axis table depends on (its cache key includes their text).
RENDER_SOURCES = [ROOT / "models" / "scene.py", ROOT / "models" / "motion.py", Path(__file__)]


def open_viewpoint(seed=0, altitude=3.0, n_rays=4096, heading=0.0, e_full=None, **scene_kwargs):
    """A :class:`Viewpoint` in the most open clearing of ``make_scene(seed)``.

    Its axis tables are cached (``tools.cache``) on a digest of the scene's arguments,
    the viewpoint, the rendering code and numpy's version."""
    scene = sc.make_scene(seed, **scene_kwargs)
    pos, clearance = open_position(scene, altitude)
    e_full = CONDITIONS.e_full if e_full is None else e_full
    key = cache.digest("viewpoint", seed, sorted(scene_kwargs.items()), altitude, n_rays, heading, e_full,
                       *RENDER_SOURCES, np.__version__)
    return Viewpoint(scene, pos, heading, sc.ray_bundle(n_rays), e_full, seed, clearance, cache_key=key)


def _segments_of(motion):
    """(start, stop, AxisMotion) pieces of an AxisMotion or a Sequence, else None."""
    if hasattr(motion, "segments"):
        return [(s.start, s.stop, s.motion) for s in motion.segments]
    if hasattr(motion, "waveform") and hasattr(motion, "azimuth"):
        return [(-math.inf, math.inf, motion)]
    return None


def motion_irradiance(viewpoint, motion, times, channels, method="table", step=TABLE_STEP):
    """Irradiance (K, n) of each channel along ``motion`` at ``times``.

    ``method="table"`` (single-axis motions and sequences of them) interpolates
    :class:`AxisTable` renders; ``"direct"`` renders every sample.
    """
    times = np.asarray(times, dtype=float)
    pieces = _segments_of(motion)
    if method == "direct" or pieces is None:
        return viewpoint.irradiance(motion.rotations(times), channels)
    out = None
    covered = np.zeros(times.shape, dtype=bool)
    for start, stop, piece in pieces:
        m = (times >= start) & (times < stop)
        if not np.any(m):
            continue
        local = times[m] - (0.0 if math.isinf(start) else start)
        beta = piece.angle(local)
        table, sign = viewpoint.table(piece.azimuth, float(np.max(np.abs(beta))) + step, channels, step)
        e = table(beta, sign)
        if out is None:
            out = np.empty((times.size, e.shape[1]))
        out[m] = e
        covered |= m
    if out is None or not np.all(covered):
        rest_table, _ = viewpoint.table(0.0, step, channels, step)
        level = rest_table(np.zeros(1))[0]
        if out is None:
            out = np.empty((times.size, level.size))
        out[~covered] = level
    return out


def spice_transient(chain, times, irradiance, extra_nodes=(), tmax=None, name="sensor_loop", timeout=600):
    """Transient of ``chain`` with the light nodes driven by ``irradiance`` samples.

    Parameters
    ----------
    chain : Chain
    times : array_like, shape (K,)
        Uniform sample times starting at 0 (s).
    irradiance : array_like, shape (K, n_channels)
        uW/cm^2, columns in ``chain.channels`` order.
    extra_nodes : sequence of str
        Chain node roles (``'pd_right'``, ``'bp_left'``...) to return as well.
    tmax : float, optional
        The internal time step (default one sample; :data:`STEP_OPTIONS`).

    Returns
    -------
    dict
        'p_hat', 'q_hat' (V about vref) and each extra node (V, absolute) on ``times``;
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
    resampled = {r: CubicSpline(t_sim, x)(times) for r, x in raw.items()}
    out["p_hat"] = resampled["p_hat"] - resampled["vref"]
    out["q_hat"] = resampled["q_hat"] - resampled["vref"]
    for r in roles[3:]:
        out[r] = resampled[r]
    out["vref"] = resampled["vref"]
    out["seconds"] = time.perf_counter() - t0
    out["points"] = int(t_sim.size)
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

    Returns
    -------
    LoopResult
    """
    chain = stage_chain4() if chain is None else chain
    viewpoint = open_viewpoint() if viewpoint is None else viewpoint
    gyro = MPU6000_DLPF3 if gyro is None else gyro
    t, e, rs = prepare_inputs(motion, duration, viewpoint, chain.channels, fs, method)
    spice = spice_transient(chain, t, e, extra_nodes, tmax, name)
    return finish_loop(motion, t, e, spice, chain.channels, gyro, rs)
