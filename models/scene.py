"""Procedural 3-D environment and the luminance one ocellus sees in it.

The world frame is north-east-down (z down, ground plane z = 0, altitude h is
z = -h). The environment is built from a seed and holds

* a sky whose radiance falls linearly in the sine of the elevation, from
  ``sky_zenith`` overhead to ``sky_horizon`` at the horizon;
* a darker, flat, infinite ground with an optional mild sinusoidal texture
  whose contrast fades with distance from the camera (a crude aerial
  perspective that also keeps grazing rays from aliasing);
* axis-aligned box buildings standing on the ground, placed uniformly in a
  disc around the origin; each has an albedo, roofs are brighter than walls
  and walls facing the (fixed) sun azimuth are brighter than the others.

Every radiance is at most ``sky_zenith``, the maximum radiance of the scene.

An ocellus is modelled as a fixed, deterministic bundle of rays filling a
circular field of view (115 deg full angle by default) on an equal-area
Fibonacci spiral, each ray weighted by the cosine of its off-axis angle (a
photodiode-like angular response). Its normalised luminance is

    I = sum_j w_j L(ray_j) / (sum_j w_j * max radiance)  in [0, 1].

(The dissertation sums the pixels of a 115 x 115 deg pinhole camera inside a
circular mask. A pixel of a flat image plane subtends a solid angle proportional to
cos^3 of its off-axis angle, so uniform pixels weight directions by 1/cos^3 per
unit solid angle: its response is wider than the cosine used here, and
``ray_bundle(..., response_exponent=-3)`` models it.)

What belongs here: scene construction, Euler-angle rotations, ray bundles,
vectorised ray casting and the luminance integral, and the grouping of repeated
poses so each is rendered once. No dynamics, no filtering, no I/O.

Ray casting keeps, for each ray, the boxes whose bounding sphere it passes through
(one product of the rays with the spheres' directions; under one box per ray in the
generated city) and runs the single-precision slab test on those pairs alone, which
gives the result of the slab test against every box. Gathers use ``np.take``, several
times faster than numpy's fancy indexing. The values of a render never pass through BLAS
(its one product, the cull's, only picks the pairs to test, with margins far above its
rounding), so renders do not depend on the BLAS build or its threads.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

__all__ = [
    "Scene",
    "RayBundle",
    "make_scene",
    "featureless_scene",
    "rotation_matrix",
    "ray_bundle",
    "clear_of_boxes",
    "distinct_poses",
    "radiance",
    "render_luminances",
    "render_luminance",
]

_GOLDEN_ANGLE = np.pi * (3.0 - np.sqrt(5.0))


@dataclass(frozen=True, eq=False)
class Scene:
    """Radiance model of the environment.

    Parameters
    ----------
    box_min, box_max : numpy.ndarray, shape (n_boxes, 3)
        Opposite corners of the axis-aligned boxes (world NED, metres).
    box_albedo : numpy.ndarray, shape (n_boxes,)
        Albedo of each box in [0, 1].
    sky_zenith, sky_horizon : float
        Sky radiance at the zenith and at the horizon.
    ground_radiance : float
        Mean ground radiance.
    texture_amplitude : float
        Relative contrast of the ground texture (0 disables it).
    texture_wavevectors : numpy.ndarray, shape (m, 2)
        Horizontal wave vectors of the texture sinusoids (rad/m).
    texture_phases : numpy.ndarray, shape (m,)
        Phases of the texture sinusoids.
    texture_fade_m : float
        e-folding distance of the texture contrast from the camera.
    sun_azimuth : float
        Azimuth (rad, from north toward east) of the sun lighting the walls.
    roof_shade, wall_shade, sun_shade : float
        Box radiance is ``albedo * roof_shade`` on roofs and
        ``albedo * (wall_shade + sun_shade * max(0, n . s))`` on a wall with
        outward normal ``n`` (``s``: horizontal unit vector toward the sun).
    """

    box_min: np.ndarray
    box_max: np.ndarray
    box_albedo: np.ndarray
    sky_zenith: float = 1.0
    sky_horizon: float = 0.6
    ground_radiance: float = 0.2
    texture_amplitude: float = 0.0
    texture_wavevectors: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    texture_phases: np.ndarray = field(default_factory=lambda: np.zeros(0))
    texture_fade_m: float = 25.0
    sun_azimuth: float = 0.0
    roof_shade: float = 0.55
    wall_shade: float = 0.22
    sun_shade: float = 0.18

    def __post_init__(self):
        brightest_box = max(self.roof_shade, self.wall_shade + self.sun_shade)
        if self.box_albedo.size:
            brightest_box *= float(np.max(self.box_albedo))
        others = (self.sky_horizon, self.ground_radiance, brightest_box)
        if min(others + (self.sky_zenith,)) < 0.0 or max(others) > self.sky_zenith:
            raise ValueError(
                "radiances must be non-negative and at most sky_zenith (the normalising maximum)"
            )

    @property
    def n_boxes(self) -> int:
        """Number of boxes."""
        return int(np.shape(self.box_min)[0])

    @property
    def max_radiance(self) -> float:
        """Largest radiance anything in the scene can have (the zenith sky)."""
        return float(self.sky_zenith)


@dataclass(frozen=True, eq=False)
class RayBundle:
    """Fixed set of rays filling a circular field of view around a local axis.

    Attributes
    ----------
    cos_theta : numpy.ndarray, shape (R,)
        Cosine of each ray's off-axis angle.
    azimuth : numpy.ndarray, shape (R,)
        Azimuth of each ray about the axis (rad).
    weights : numpy.ndarray, shape (R,)
        Angular-response weights, normalised to sum to 1.
    half_angle : float
        Half of the full field-of-view angle (rad).
    """

    cos_theta: np.ndarray
    azimuth: np.ndarray
    weights: np.ndarray
    half_angle: float

    @property
    def n_rays(self) -> int:
        """Number of rays."""
        return int(self.cos_theta.size)

    def directions(self, axis) -> np.ndarray:
        """Ray directions for an ocellus pointing along ``axis``.

        The local basis is ``(a, b, axis)`` with ``a = normalise(zenith x
        axis)`` and ``b = axis x a`` (zenith = body -z; body +x is used as the
        reference if ``axis`` is vertical). Bundles of horizontal ocelli are
        therefore rotated copies of each other about the vertical axis.

        Parameters
        ----------
        axis : array_like, shape (3,)
            Pointing direction in body axes.

        Returns
        -------
        numpy.ndarray, shape (R, 3)
            Unit ray directions in body axes.
        """
        e = np.asarray(axis, dtype=float)
        e = e / np.linalg.norm(e)
        ref = np.array([0.0, 0.0, -1.0])
        if abs(e @ ref) > 0.999:
            ref = np.array([1.0, 0.0, 0.0])
        a = np.cross(ref, e)
        a /= np.linalg.norm(a)
        b = np.cross(e, a)
        sin_t = np.sqrt(np.clip(1.0 - self.cos_theta**2, 0.0, None))
        return (
            (sin_t * np.cos(self.azimuth))[:, None] * a
            + (sin_t * np.sin(self.azimuth))[:, None] * b
            + self.cos_theta[:, None] * e
        )


def ray_bundle(n_rays: int = 256, fov_deg: float = 115.0, response_exponent: float = 1.0) -> RayBundle:
    """Deterministic equal-area spiral of rays over a circular field of view.

    Ray ``j`` sits at ``cos(theta_j) = 1 - (j + 1/2) (1 - cos(alpha)) / R``
    and azimuth ``j * golden angle``, so each ray stands for the same solid
    angle; its weight is ``cos(theta_j) ** response_exponent``.

    Parameters
    ----------
    n_rays : int, optional
        Number of rays ``R``.
    fov_deg : float, optional
        Full field-of-view angle ``2 alpha`` in degrees.
    response_exponent : float, optional
        Exponent of the cosine angular response (1: cosine response).

    Returns
    -------
    RayBundle
    """
    if n_rays < 1:
        raise ValueError("n_rays must be positive")
    if not 0.0 < fov_deg < 180.0:
        raise ValueError("fov_deg must lie in (0, 180)")
    alpha = np.radians(fov_deg) / 2.0
    j = np.arange(n_rays)
    cos_t = 1.0 - (j + 0.5) * (1.0 - np.cos(alpha)) / n_rays
    az = np.mod(j * _GOLDEN_ANGLE, 2.0 * np.pi)
    w = cos_t**response_exponent
    return RayBundle(cos_theta=cos_t, azimuth=az, weights=w / w.sum(), half_angle=float(alpha))


def make_scene(
    seed: int = 0,
    n_boxes: int = 40,
    radius_m: float = 60.0,
    footprint_m: tuple[float, float] = (3.0, 12.0),
    height_m: tuple[float, float] = (3.0, 20.0),
    texture_amplitude: float = 0.25,
    n_texture: int = 6,
    texture_wavelength_m: tuple[float, float] = (1.5, 8.0),
    **radiances,
) -> Scene:
    """Build the cluttered environment from a seed.

    Parameters
    ----------
    seed : int, optional
        Seed of :func:`numpy.random.default_rng`; the same seed gives the same scene.
    n_boxes : int, optional
        Number of box buildings.
    radius_m : float, optional
        Box centres are uniform in a disc of this radius about the origin.
    footprint_m, height_m : tuple of float, optional
        Uniform ranges of the box side lengths and heights.
    texture_amplitude : float, optional
        Relative contrast of the ground texture.
    n_texture : int, optional
        Number of texture sinusoids.
    texture_wavelength_m : tuple of float, optional
        Uniform range of the texture wavelengths.
    **radiances
        Overrides for the other :class:`Scene` fields (``sky_zenith``,
        ``sky_horizon``, ``ground_radiance``, ``texture_fade_m``, shades).

    Returns
    -------
    Scene
    """
    rng = np.random.default_rng(seed)
    r = radius_m * np.sqrt(rng.uniform(0.0, 1.0, n_boxes))
    az = rng.uniform(0.0, 2.0 * np.pi, n_boxes)
    centre = np.stack([r * np.cos(az), r * np.sin(az)], axis=1)
    half = rng.uniform(*footprint_m, size=(n_boxes, 2)) / 2.0
    height = rng.uniform(*height_m, size=n_boxes)
    box_min = np.column_stack([centre - half, -height])
    box_max = np.column_stack([centre + half, np.zeros(n_boxes)])
    albedo = rng.uniform(0.6, 1.0, n_boxes)
    lam = rng.uniform(*texture_wavelength_m, size=n_texture)
    kaz = rng.uniform(0.0, 2.0 * np.pi, n_texture)
    kvec = (2.0 * np.pi / lam)[:, None] * np.column_stack([np.cos(kaz), np.sin(kaz)])
    phases = rng.uniform(0.0, 2.0 * np.pi, n_texture)
    sun = rng.uniform(0.0, 2.0 * np.pi)
    return Scene(
        box_min=box_min,
        box_max=box_max,
        box_albedo=albedo,
        texture_amplitude=texture_amplitude,
        texture_wavevectors=kvec,
        texture_phases=phases,
        sun_azimuth=float(sun),
        **radiances,
    )


def featureless_scene(**radiances) -> Scene:
    """Sky and uniform ground only: no boxes, no texture.

    Parameters
    ----------
    **radiances
        Overrides for ``sky_zenith``, ``sky_horizon``, ``ground_radiance``.

    Returns
    -------
    Scene
    """
    return Scene(box_min=np.zeros((0, 3)), box_max=np.zeros((0, 3)), box_albedo=np.zeros(0), **radiances)


def rotation_matrix(roll, pitch, yaw) -> np.ndarray:
    """Body-to-world rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)`` (aerospace z-y-x).

    Parameters
    ----------
    roll, pitch, yaw : float or array_like
        Euler angles phi, theta, psi in radians (broadcast together).

    Returns
    -------
    numpy.ndarray, shape (..., 3, 3)
        ``v_world = R @ v_body``.
    """
    phi, theta, psi = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (roll, pitch, yaw)))
    cf, sf = np.cos(phi), np.sin(phi)
    ct, st = np.cos(theta), np.sin(theta)
    cp, sp = np.cos(psi), np.sin(psi)
    out = np.empty(phi.shape + (3, 3))
    out[..., 0, 0] = ct * cp
    out[..., 0, 1] = sf * st * cp - cf * sp
    out[..., 0, 2] = cf * st * cp + sf * sp
    out[..., 1, 0] = ct * sp
    out[..., 1, 1] = sf * st * sp + cf * cp
    out[..., 1, 2] = cf * st * sp - sf * cp
    out[..., 2, 0] = -st
    out[..., 2, 1] = sf * ct
    out[..., 2, 2] = cf * ct
    return out


def clear_of_boxes(scene: Scene, points, margin_m: float = 0.0) -> np.ndarray:
    """True for points outside every box grown by ``margin_m`` on each side.

    Parameters
    ----------
    scene : Scene
    points : array_like, shape (K, 3)
        World positions.
    margin_m : float, optional
        Clearance required around each box.

    Returns
    -------
    numpy.ndarray of bool, shape (K,)
    """
    p = np.atleast_2d(np.asarray(points, dtype=float))
    if scene.n_boxes == 0:
        return np.ones(p.shape[0], dtype=bool)
    lo = scene.box_min[None] - margin_m
    hi = scene.box_max[None] + margin_m
    inside = np.all((p[:, None, :] > lo) & (p[:, None, :] < hi), axis=2)
    return ~np.any(inside, axis=1)


def distinct_poses(positions, rotations, tol: float = 1e-9):
    """Group poses that coincide to within ``tol``, so each is rendered once.

    A periodic excitation returns to the same poses every period (and a sine twice per
    period); rendering each distinct pose once and copying its luminance to the repeats
    gives the same luminance to within what a pose change of ``tol`` makes.

    Parameters
    ----------
    positions : array_like, shape (K, 3)
        World positions (metres).
    rotations : array_like, shape (K, 3, 3)
        Body-to-world rotations.
    tol : float, optional
        Grid (metres, and units of the rotation entries) on which poses are compared: poses
        in one cell of it are one pose; poses closer than ``tol`` that straddle a cell
        boundary are merely rendered twice.

    Returns
    -------
    first : numpy.ndarray of int, shape (D,)
        Index of the first occurrence of each distinct pose, in ascending order.
    inverse : numpy.ndarray of int, shape (K,)
        For every pose the entry of ``first`` it repeats: ``poses[first][inverse]``.
    """
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    rot = np.asarray(rotations, dtype=float).reshape(pos.shape[0], 9)
    key = np.round(np.concatenate([pos, rot], axis=1) / tol).astype(np.int64)
    _, first, inverse = np.unique(key, axis=0, return_index=True, return_inverse=True)
    order = np.argsort(first)  # number the distinct poses by first occurrence
    rank = np.empty_like(order)
    rank[order] = np.arange(order.size)
    return first[order], rank[inverse.reshape(-1)]


def _ground_radiance(scene: Scene, origin, hit) -> np.ndarray:
    """Ground radiance at hit points ``hit`` (..., 3) seen from ``origin`` (..., 3)."""
    base = np.full(hit.shape[:-1], scene.ground_radiance)
    if scene.texture_amplitude == 0.0 or len(scene.texture_phases) == 0:
        return base
    k = scene.texture_wavevectors
    arg = hit[..., 0, None] * k[:, 0] + hit[..., 1, None] * k[:, 1] + scene.texture_phases
    tex = np.sin(arg).sum(axis=-1) / np.sqrt(len(scene.texture_phases))
    dist = np.hypot(hit[..., 0] - origin[..., 0], hit[..., 1] - origin[..., 1])
    fade = np.exp(-dist / scene.texture_fade_m)
    val = base * (1.0 + scene.texture_amplitude * fade * tex)
    return np.clip(val, 0.0, scene.max_radiance)


#: Metres added to each box's bounding sphere by the per-ray cull of :func:`_box_hits`, and
#: the slack on the cosine of its angular radius: far above the rounding of the
#: single-precision slab test (about 1e-7 of a distance of at most a few hundred metres) and
#: of the single-precision cull, so the cull never drops a box the slab test would hit.
_CULL_MARGIN_M = 1e-3
_CULL_COS_SLACK = 1e-6


def _slab_entry(lo, hi, inv32):
    """Single-precision slab test: entry and exit distances along each ray.

    ``lo``, ``hi`` are the box corners relative to the ray origins and ``inv32`` the inverse
    ray directions, float32 with the three axes first (broadcast together after it). The
    slabs are taken one axis at a time, much faster in numpy than reducing over a short
    axis; single precision is ample for distances of a few hundred metres.
    """
    tnear = tfar = None
    for a in range(3):
        ta = lo[a] * inv32[a]
        tb = hi[a] * inv32[a]
        t_in = np.minimum(ta, tb)
        t_out = np.maximum(ta, tb, out=tb)
        if tnear is None:
            tnear, tfar = t_in, t_out
        else:
            np.maximum(tnear, t_in, out=tnear)
            np.minimum(tfar, t_out, out=tfar)
    return tnear, tfar


def _box_shade(scene: Scene, boxes, origins, d, inv) -> np.ndarray:
    """Radiance of the face through which each ray enters its box ``boxes``.

    ``origins``, ``d`` (clamped away from zero) and ``inv = 1 / d`` have shape (..., 3). The
    entry face is on the axis whose slab is entered last (the first such axis on a tie);
    its outward normal points against the ray along that axis. Roofs get ``roof_shade``,
    walls ``wall_shade`` plus the sun term.
    """
    t = np.minimum((np.take(scene.box_min, boxes, axis=0) - origins) * inv,
                   (np.take(scene.box_max, boxes, axis=0) - origins) * inv)
    t0, t1, t2 = t[..., 0], t[..., 1], t[..., 2]
    axis = np.where((t0 >= t1) & (t0 >= t2), 0, np.where(t1 >= t2, 1, 2))
    sign = -np.sign(np.where(axis == 0, d[..., 0], np.where(axis == 1, d[..., 1], d[..., 2])))
    sun = np.array([np.cos(scene.sun_azimuth), np.sin(scene.sun_azimuth), 0.0])
    roof = (axis == 2) & (sign < 0.0)
    wall = scene.wall_shade + scene.sun_shade * np.clip(sign * np.take(sun, axis), 0.0, None)
    return np.take(scene.box_albedo, boxes) * np.where(roof, scene.roof_shade, wall)


def _inverse_directions(d):
    """Ray directions with components below 1e-12 in magnitude set to 1e-12, and their inverses."""
    d = np.where(np.abs(d) < 1e-12, 1e-12, d)
    return d, 1.0 / d


def _axis_first32(x) -> np.ndarray:
    """(..., 3) float64 -> contiguous float32 (3, prod(...))."""
    return np.ascontiguousarray(x.reshape(-1, 3).T, dtype=np.float32)


def _box_hits(scene: Scene, origins, dirs, boxes):
    """Nearest box along each ray and its radiance: a per-ray cull, then the slab test.

    ``origins`` (K, 3), unit ``dirs`` (K, R, 3), ``boxes`` an index array. A ray can hit a
    box only if it passes through the box's bounding sphere (grown by ``_CULL_MARGIN_M``),
    that is if its angle to the sphere's centre is at most the sphere's angular radius; one
    product of the rays with the centre directions finds those (ray, box) pairs (about one
    per ray in the generated city, against some twenty listed boxes) and the slab test runs
    on them alone. Returns the distance to the nearest box (inf where none is hit) and its
    radiance (0 there), shape (K, R): those of the slab test over every listed box
    (:func:`_box_hits_dense`), ties going to the box listed first.
    """
    K, R, _ = dirs.shape
    t_hit = np.full((K, R), np.inf)
    value = np.zeros((K, R))
    B = boxes.size
    if B == 0:
        return t_hit, value
    bmin, bmax = scene.box_min[boxes], scene.box_max[boxes]
    reach = 0.5 * np.linalg.norm(bmax - bmin, axis=1) + _CULL_MARGIN_M
    towards = 0.5 * (bmin + bmax)[None, :, :] - origins[:, None, :]  # (K, B, 3)
    dist = np.linalg.norm(towards, axis=2)
    inside = dist <= reach  # the origin is inside the sphere: every ray is a candidate
    towards /= np.maximum(dist, 1e-12)[..., None]
    with np.errstate(invalid="ignore", divide="ignore"):
        cos_cone = np.where(inside, -np.inf, np.sqrt(np.clip(1.0 - (reach / dist) ** 2, 0.0, 1.0)) - _CULL_COS_SLACK)
    near = np.matmul(dirs.astype(np.float32), towards.transpose(0, 2, 1).astype(np.float32))  # (K, R, B)
    pair = np.flatnonzero(near >= cos_cone.astype(np.float32)[:, None, :])
    if pair.size == 0:
        return t_hit, value
    ray, j = np.divmod(pair, B)  # ray = k R + r; pairs come grouped by ray, boxes in listed order
    kb = ray // R * B + j
    d, inv = _inverse_directions(dirs)
    lo = _axis_first32(bmin[None, :, :] - origins[:, None, :])  # (3, K B)
    hi = _axis_first32(bmax[None, :, :] - origins[:, None, :])
    tnear, tfar = _slab_entry(np.take(lo, kb, axis=1), np.take(hi, kb, axis=1),
                              np.take(_axis_first32(inv), ray, axis=1))
    hit = (tnear <= tfar) & (tfar > 0.0)
    tn = np.where(hit, np.where(tnear > 0.0, tnear, np.float32(0.0)), np.float32(np.inf))
    # Nearest hit of each ray, the first listed box on a tie: the bits of a non-negative
    # float32 order like the numbers, so (bits << 32 | pair index) has its minimum there.
    key = (tn.view(np.int32).astype(np.int64) << 32) | np.arange(pair.size, dtype=np.int64)
    starts = np.flatnonzero(np.r_[True, ray[1:] != ray[:-1]])
    best = np.minimum.reduceat(key, starts) & 0xFFFFFFFF
    best = best[np.take(hit, best)]
    rows = np.take(ray, best)  # (np.take and np.put: numpy's fancy indexing is several times slower)
    np.put(t_hit, rows, np.take(tn, best))
    shade = _box_shade(scene, np.take(boxes, np.take(j, best)), np.take(origins, rows // R, axis=0),
                       np.take(d.reshape(-1, 3), rows, axis=0), np.take(inv.reshape(-1, 3), rows, axis=0))
    np.put(value, rows, shade)
    return t_hit, value


def _box_hits_dense(scene: Scene, origins, dirs, boxes):
    """Slab test of every ray against every listed box, on (K, R, B) arrays.

    The reference :func:`_box_hits` must reproduce (the tests compare them): same
    arguments, same results.
    """
    K, R, _ = dirs.shape
    B = boxes.size
    if B == 0:
        return np.full((K, R), np.inf), np.zeros((K, R))
    d, inv = _inverse_directions(dirs)
    lo = _axis_first32(scene.box_min[boxes][None, :, :] - origins[:, None, :]).reshape(3, K, 1, B)
    hi = _axis_first32(scene.box_max[boxes][None, :, :] - origins[:, None, :]).reshape(3, K, 1, B)
    tnear, tfar = _slab_entry(lo, hi, _axis_first32(inv).reshape(3, K, R, 1))  # (K, R, B)
    hit = (tnear <= tfar) & (tfar > 0.0)
    tn = np.where(hit, np.where(tnear > 0.0, tnear, np.float32(0.0)), np.float32(np.inf))
    best = np.argmin(tn, axis=2)  # (K, R)
    t_hit = np.take_along_axis(tn, best[..., None], axis=2)[..., 0].astype(float)
    shade = _box_shade(scene, np.take(boxes, best), origins[:, None, :], d, inv)
    return t_hit, np.where(np.isfinite(t_hit), shade, 0.0)


def _visible_boxes(scene: Scene, origins, axes, half_angle) -> np.ndarray:
    """Indices of boxes whose bounding sphere meets any of the view cones."""
    if scene.n_boxes == 0:
        return np.zeros(0, dtype=int)
    centre = 0.5 * (scene.box_min + scene.box_max)
    rad = 0.5 * np.linalg.norm(scene.box_max - scene.box_min, axis=1)
    v = centre[None, :, :] - origins[:, None, :]  # (K, B, 3)
    dist = np.linalg.norm(v, axis=2)
    cos_ang = (v * axes[:, None, :]).sum(axis=2) / np.maximum(dist, 1e-12)
    ang = np.arccos(np.clip(cos_ang, -1.0, 1.0))
    spread = np.arcsin(np.clip(rad[None, :] / np.maximum(dist, 1e-12), 0.0, 1.0))
    vis = (dist <= rad[None, :]) | (ang <= half_angle + spread + 1e-9)
    return np.flatnonzero(vis.any(axis=0))


def radiance(scene: Scene, origins, dirs, boxes=None) -> np.ndarray:
    """Radiance along rays: nearest box, else ground (downward rays), else sky.

    Parameters
    ----------
    scene : Scene
    origins : array_like, shape (K, 3)
        Ray origins (world NED, above the ground: z < 0).
    dirs : array_like, shape (K, R, 3)
        Unit ray directions (world).
    boxes : array_like of int, optional
        Subset of boxes to test (default all).

    Returns
    -------
    numpy.ndarray, shape (K, R)
    """
    o = np.asarray(origins, dtype=float)
    d = np.asarray(dirs, dtype=float)
    idx = np.arange(scene.n_boxes) if boxes is None else np.asarray(boxes, dtype=int)
    t_box, box_value = _box_hits(scene, o, d, idx)
    K, R = t_box.shape
    flat = d.reshape(-1, 3)
    dz = flat[:, 2]
    down = dz > 1e-12
    t_ground = np.where(down, -np.repeat(o[:, 2], R) / np.where(down, dz, 1.0), np.inf)
    box = t_box.reshape(-1) < t_ground
    sky = scene.sky_horizon + (scene.sky_zenith - scene.sky_horizon) * np.clip(-dz, 0.0, 1.0)
    out = np.where(box, box_value.reshape(-1), sky)
    seen = np.flatnonzero(down & ~box)  # the ground where no box stands in front of it
    origin = np.take(o, seen // R, axis=0)
    hit = origin + np.take(t_ground, seen)[:, None] * np.take(flat, seen, axis=0)
    np.put(out, seen, _ground_radiance(scene, origin, hit))
    return out.reshape(K, R)


def _rotate(rot, v) -> np.ndarray:
    """``rot @ v`` for rotations (K, 3, 3) and vectors (R, 3): (K, R, 3), in plain numpy.

    Element by element rather than by a BLAS product, so the result does not depend on
    the BLAS build or its threads.
    """
    return (rot[:, None, :, 0] * v[None, :, None, 0] + rot[:, None, :, 1] * v[None, :, None, 1]
            + rot[:, None, :, 2] * v[None, :, None, 2])


def render_luminances(
    scene: Scene,
    positions,
    rotations,
    directions,
    bundle: RayBundle | None = None,
    max_elements: int = 600_000,
) -> np.ndarray:
    """Normalised luminance of several ocelli over many poses (vectorised).

    Parameters
    ----------
    scene : Scene
    positions : array_like, shape (K, 3)
        Camera positions (world NED).
    rotations : array_like, shape (K, 3, 3)
        Body-to-world rotation matrices (see :func:`rotation_matrix`).
    directions : array_like, shape (n, 3)
        Ocellus pointing directions in body axes.
    bundle : RayBundle, optional
        Ray set and angular response (default :func:`ray_bundle`).
    max_elements : int, optional
        Memory bound: poses are processed in chunks so that the (pose, ray, box) arrays of
        the cull hold about this many entries.

    Returns
    -------
    numpy.ndarray, shape (K, n)
        Luminance ``I`` in [0, 1] of each ocellus at each pose.
    """
    b = ray_bundle() if bundle is None else bundle
    pos = np.atleast_2d(np.asarray(positions, dtype=float))
    rot = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    dirs_body = np.atleast_2d(np.asarray(directions, dtype=float))
    K = pos.shape[0]
    if rot.shape[0] != K:
        raise ValueError("positions and rotations must describe the same number of poses")
    out = np.empty((K, dirs_body.shape[0]))
    chunk = max(1, int(max_elements // (b.n_rays * max(scene.n_boxes, 1))))
    for i, axis in enumerate(dirs_body):
        rays_body = b.directions(axis)  # (R, 3)
        axis_unit = axis / np.linalg.norm(axis)
        for s in range(0, K, chunk):
            sl = slice(s, min(K, s + chunk))
            axes = _rotate(rot[sl], axis_unit[None])[:, 0]
            boxes = _visible_boxes(scene, pos[sl], axes, b.half_angle)
            L = radiance(scene, pos[sl], _rotate(rot[sl], rays_body), boxes)
            out[sl, i] = (L * b.weights).sum(axis=1) / scene.max_radiance
    return out


def render_luminance(scene: Scene, position, attitude, direction, bundle: RayBundle | None = None) -> float:
    """Normalised luminance of one ocellus at one pose.

    Parameters
    ----------
    scene : Scene
    position : array_like, shape (3,)
        Camera position (world NED, metres).
    attitude : array_like, shape (3,)
        Body Euler angles ``(roll, pitch, yaw)`` in radians.
    direction : array_like, shape (3,)
        Ocellus pointing direction in body axes.
    bundle : RayBundle, optional
        Ray set (default :func:`ray_bundle`).

    Returns
    -------
    float
        ``I`` in [0, 1].
    """
    rot = rotation_matrix(*np.asarray(attitude, dtype=float))
    return float(render_luminances(scene, [position], rot[None], [direction], bundle)[0, 0])
