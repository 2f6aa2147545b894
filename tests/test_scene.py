"""Procedural environment and ocellus luminance rendering."""

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from bioflight.models import scene as scene_module
from bioflight.models.scene import (
    Scene,
    clear_of_boxes,
    distinct_poses,
    featureless_scene,
    make_scene,
    radiance,
    ray_bundle,
    render_luminance,
    render_luminances,
    rotation_matrix,
)

UP, DOWN = [0.0, 0.0, -1.0], [0.0, 0.0, 1.0]


def _clear_positions(scene, n, seed=5):
    rng = np.random.default_rng(seed)
    pts = np.column_stack([rng.uniform(-45, 45, (20 * n, 2)), -rng.uniform(1.5, 5, 20 * n)])
    return pts[clear_of_boxes(scene, pts, 1.0)][:n]


def test_luminance_in_unit_interval():
    scene = make_scene(1)
    rng = np.random.default_rng(0)
    pos = _clear_positions(scene, 30)
    rot = rotation_matrix(*rng.uniform(-1.5, 1.5, (3, len(pos))))
    dirs = rng.normal(size=(5, 3))
    lum = render_luminances(scene, pos, rot, dirs, ray_bundle(64))
    assert lum.shape == (len(pos), 5)
    assert np.all((lum >= 0.0) & (lum <= 1.0))


@pytest.mark.parametrize("scene", [featureless_scene(), make_scene(2)], ids=["featureless", "city"])
def test_up_brighter_than_down(scene):
    for p in _clear_positions(scene, 5):
        up = render_luminance(scene, p, [0, 0, 0], UP)
        down = render_luminance(scene, p, [0, 0, 0], DOWN)
        assert up > down


def test_zenith_view_matches_integral_of_sky_model():
    # Sky L = Lh + (Lz - Lh) cos(t) for an ocellus looking straight up (t is
    # the off-axis angle = zenith angle). With the cosine response over a cone
    # of half angle a, the weighted mean is
    #   Lh + (Lz - Lh) * (2/3) (1 - cos^3 a) / (1 - cos^2 a),
    # normalised by the maximum radiance Lz.
    lz, lh = 1.0, 0.4
    scene = featureless_scene(sky_zenith=lz, sky_horizon=lh)
    c = np.cos(np.radians(57.5))
    expected = (lh + (lz - lh) * (2.0 / 3.0) * (1 - c**3) / (1 - c**2)) / lz
    got = render_luminance(scene, [0, 0, -3], [0, 0, 0], UP, ray_bundle(64, 115.0))
    # The spiral is a midpoint rule in cos(t); its error for this quadratic
    # integrand is O(1/R^2), about 1e-5 at R = 64.
    assert got == pytest.approx(expected, abs=1e-4)


def test_nadir_view_of_uniform_ground():
    scene = featureless_scene(ground_radiance=0.3)
    assert render_luminance(scene, [0, 0, -2], [0, 0, 0], DOWN) == pytest.approx(0.3, abs=1e-12)


def test_wall_fills_view():
    # A wall 1 m ahead, far larger than the field of view; sun along +y, so the
    # wall facing -x gets no sun term: radiance = albedo * wall_shade.
    scene = Scene(
        box_min=np.array([[1.0, -1e4, -1e4]]),
        box_max=np.array([[50.0, 1e4, 0.0]]),
        box_albedo=np.array([0.8]),
        sun_azimuth=np.pi / 2,
        wall_shade=0.3,
    )
    got = render_luminance(scene, [0, 0, -2], [0, 0, 0], [1, 0, 0], ray_bundle(64))
    assert got == pytest.approx(0.8 * 0.3, abs=1e-12)


def test_box_occludes_sky_and_roof_is_seen_from_above():
    scene = Scene(
        box_min=np.array([[-5.0, -5.0, -10.0]]),
        box_max=np.array([[5.0, 5.0, 0.0]]),
        box_albedo=np.array([1.0]),
        roof_shade=0.5,
    )
    origins = np.array([[0.0, 0.0, -20.0], [20.0, 0.0, -2.0]])
    dirs = np.array([[[0.0, 0.0, 1.0]], [[-1.0, 0.0, 0.0]]])
    L = radiance(scene, origins, dirs)
    assert L[0, 0] == pytest.approx(0.5)  # roof, seen from above
    # The wall facing +x faces the sun (azimuth 0): full sun term.
    assert L[1, 0] == pytest.approx(scene.wall_shade + scene.sun_shade)


def test_ray_bundle_geometry():
    b = ray_bundle(200, 115.0)
    assert b.weights.sum() == pytest.approx(1.0)
    d = b.directions([0.0, 1.0, 0.0])
    assert_allclose(np.linalg.norm(d, axis=1), 1.0)
    off_axis = np.degrees(np.arccos(d @ [0.0, 1.0, 0.0]))
    assert off_axis.max() < 57.5 + 1e-9
    # Horizontal ocelli get rotated copies of one bundle.
    rz = rotation_matrix(0.0, 0.0, np.pi / 2)
    assert_allclose(b.directions([1.0, 0.0, 0.0]) @ rz.T, d, atol=1e-12)


def test_scene_is_deterministic_in_seed():
    a, b, c = make_scene(7), make_scene(7), make_scene(8)
    assert_array_equal(a.box_min, b.box_min)
    assert_array_equal(a.texture_phases, b.texture_phases)
    assert not np.array_equal(a.box_min, c.box_min)
    p = _clear_positions(a, 3)
    rot = rotation_matrix(0.1, -0.2, np.arange(3.0))
    assert_array_equal(
        render_luminances(a, p, rot, [[1, 0, 0]], ray_bundle(32)),
        render_luminances(b, p, rot, [[1, 0, 0]], ray_bundle(32)),
    )


def test_clear_of_boxes():
    scene = Scene(
        box_min=np.array([[0.0, 0.0, -5.0]]), box_max=np.array([[2.0, 2.0, 0.0]]), box_albedo=np.array([1.0])
    )
    pts = [[1, 1, -1], [3, 1, -1], [2.5, 1, -1]]
    assert_array_equal(clear_of_boxes(scene, pts, 0.0), [False, True, True])
    assert_array_equal(clear_of_boxes(scene, [[2.5, 1, -1]], 1.0), [False])


def test_radiances_above_maximum_are_refused():
    with pytest.raises(ValueError):
        featureless_scene(sky_zenith=0.5, ground_radiance=0.6)


def _near_box_rays(scene, n_poses, n_rays, seed):
    """Origins just outside the walls of the boxes (inside their bounding spheres), and
    random unit rays with a few along the axes."""
    rng = np.random.default_rng(seed)
    box = rng.integers(0, scene.n_boxes, 20 * n_poses)
    lo, hi = scene.box_min[box], scene.box_max[box]
    pts = lo + rng.uniform(0.0, 1.0, (box.size, 3)) * (hi - lo)
    axis = rng.integers(0, 2, box.size)  # a wall facing x or y
    side = rng.integers(0, 2, box.size)
    gap = rng.uniform(0.05, 2.0, box.size)
    rows = np.arange(box.size)
    pts[rows, axis] = np.where(side == 1, hi[rows, axis] + gap, lo[rows, axis] - gap)
    pts[:, 2] = np.minimum(pts[:, 2], -0.3)
    pts = pts[clear_of_boxes(scene, pts, 0.02)][:n_poses]
    rays = rng.normal(size=(len(pts), n_rays, 3))
    rays[:, :5] = [[1, 0, 0], [0, 1, 0], [0, 0, 1], [0, -1, 0], [1e-13, -1, 0]]
    return pts, rays / np.linalg.norm(rays, axis=2, keepdims=True)


@pytest.mark.parametrize("seed", [0, 3, 11])
def test_culled_box_test_equals_the_test_of_every_box(seed):
    # The per-ray cull keeps only the (ray, box) pairs whose bounding sphere the ray meets;
    # it must drop nothing the slab test over every box would hit, origins inside a
    # bounding sphere and rays along the axes included: the same distances and radiances.
    scene = make_scene(seed, 50)
    pts, rays = _near_box_rays(scene, 40, 300, seed)
    assert len(pts) == 40
    boxes = np.arange(scene.n_boxes)
    t, value = scene_module._box_hits(scene, pts, rays, boxes)
    t_ref, value_ref = scene_module._box_hits_dense(scene, pts, rays, boxes)
    assert np.isfinite(t).mean() > 0.1  # the test sees boxes
    assert_array_equal(t, t_ref)
    assert_array_equal(value, value_ref)


def test_render_of_distinct_poses_repeats_the_periodic_render():
    # A sine's poses repeat every period and (about the swing's middle) twice per period:
    # 175 samples of a 1 Hz roll at 50 Hz hold 25 distinct attitudes.
    scene = make_scene(4)
    t = np.arange(175) / 50.0
    rot = rotation_matrix(np.sin(2 * np.pi * t), 0.0, 0.7)
    pos = np.tile(_clear_positions(scene, 1)[0], (t.size, 1))
    first, repeat = distinct_poses(pos, rot)
    assert first.size == 25 and first[0] == 0 and np.all(np.diff(first) > 0)
    assert_allclose(rot[first][repeat], rot, atol=1e-12)
    dirs = [[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]
    full = render_luminances(scene, pos, rot, dirs, ray_bundle(64))
    assert_allclose(render_luminances(scene, pos[first], rot[first], dirs, ray_bundle(64))[repeat], full,
                    rtol=0, atol=1e-12)
    # distinct poses stay distinct
    assert distinct_poses(pos + np.arange(t.size)[:, None] * 1e-6, rot)[0].size == t.size
