"""The sensor's pose in the scene and the irradiance of its photodiodes (ch. 3.2's rig):
steps 1 and 2 of ``sensor_loop``.

1. **Viewpoint.** The sensor sits at a fixed position, a few metres above the ground
   in the most open clearing of ``make_scene(seed)`` (the point of a grid farthest
   from every building footprint), heading north. Each photodiode is a ray bundle
   (``ray_bundle(n_rays)``, 115 deg field, cosine response); its irradiance is
   ``E = e_full * I`` (``analysis.conditions``), uW/cm^2.
2. **Rendering.** Every motion of the characterisation turns the sensor about one fixed
   horizontal axis, so the attitude, and with it each photodiode's irradiance, is a
   function of a single angle beta, rendered once on a fine grid per axis
   (:class:`AxisTable`) and read by linear interpolation; see ``sensor_loop``.

The renders are cached (``tools.cache``) on a digest of the scene's arguments, the
viewpoint and :data:`RENDER_SOURCES`: this module, not the SPICE code beside it, so an
edit of the transient does not throw the renders away.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bioflight.analysis.ocellar.conditions import DEFAULT as CONDITIONS
from bioflight.analysis.tools import cache
from bioflight.analysis.tools.paths import ROOT
from bioflight.models import scene as sc
from bioflight.models.motion import axis_rotation

__all__ = ["CHANNEL_DIRECTIONS", "TABLE_STEP", "Viewpoint", "AxisTable", "open_position", "open_viewpoint",
           "motion_irradiance", "RENDER_SOURCES"]

#: Body-axis pointing direction of each photodiode role (x forward, y right, z down).
CHANNEL_DIRECTIONS = {"fwd": (1.0, 0.0, 0.0), "aft": (-1.0, 0.0, 0.0), "right": (0.0, 1.0, 0.0),
                      "left": (0.0, -1.0, 0.0), "median": (1.0, 0.0, 0.0)}
TABLE_STEP = math.radians(0.05)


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
