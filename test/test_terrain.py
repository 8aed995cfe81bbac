"""Terrain in raw sensor data, sensor frames, the floor under rollouts, remembered obstacles."""

import math

from amphibious_planner.core import terrain
from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.dynamic_window import follow_floor, RobotState, rollout_axes
from amphibious_planner.core.frames import (parse_sensor_transforms, quaternion_matrix,
                                            rpy_matrix)
from amphibious_planner.core.hybrid import HybridPlanner
from amphibious_planner.core.sensor_points import robot_state, scan_points, SensorFrames
from amphibious_planner.core.terrain import (floor_points, FloorMap, ground_mask,
                                             TerrainParams)
from amphibious_planner.sim.perception import sample_sphere
import numpy as np
import pytest

TP = TerrainParams()


def test_rpy_and_quaternions_agree_and_huge_quaternions_normalise():
    r = rpy_matrix(0.1, -0.2, 0.7)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)
    half = 0.35
    q = quaternion_matrix(0.0, 0.0, math.sin(half), math.cos(half))
    np.testing.assert_allclose(q, rpy_matrix(0.0, 0.0, 0.7), atol=1e-12)
    big = quaternion_matrix(0.0, 0.0, 1e300, 1e300)        # its norm overflows a float
    np.testing.assert_allclose(big, rpy_matrix(0.0, 0.0, math.pi / 2), atol=1e-12)
    for bad in ((0, 0, 0, 0), (0, 0, math.nan, 1), (1e-9, 0, 0, 0)):
        with pytest.raises(ValueError):
            quaternion_matrix(*bad)


def test_sensor_transforms_parse_and_reject_with_the_entry_named():
    mounts = parse_sensor_transforms(['lidar_link 0.1 0 0.2 0 0 3.14159265',
                                      'sonar_link 0.3 0 0 0 0.2 0'])
    np.testing.assert_allclose(mounts['lidar_link'].apply([[1.0, 0.0, 0.0]]),
                               [[-0.9, 0.0, 0.2]], atol=1e-6)
    for bad, why in (('lidar_link 1 2 3', '7 fields'), ('x 1 2 3 a 0 0', 'numbers'),
                     ('x 1 2 nan 0 0 0', 'finite'), ('x 1000 0 0 0 0 0', '100 m')):
        with pytest.raises(ValueError, match=why) as e:
            parse_sensor_transforms([bad])
        assert 'sensor_transforms[0]' in str(e.value)
    with pytest.raises(ValueError, match='twice'):
        parse_sensor_transforms(['a 0 0 0 0 0 0', 'a 1 0 0 0 0 0'])


def test_sensor_frames_chain_mount_and_odometry_pose():
    frames = SensorFrames('odom', 'base_link', parse_sensor_transforms(
        ['lidar_link 0.5 0 0 0 0 1.5707963267948966']))
    pos, rot = np.array([1.0, 2.0, 0.0]), rpy_matrix(0.0, 0.0, math.pi)
    pts, origin = frames.to_odom('lidar_link', [[1.0, 0.0, 0.0]], pos, rot)
    np.testing.assert_allclose(pts, [[0.5, 1.0, 0.0]], atol=1e-9)    # ahead-left, turned
    np.testing.assert_allclose(origin, [0.5, 2.0, 0.0], atol=1e-9)
    assert frames.to_odom('odom', [[1.0, 0.0, 0.0]], None, None)[1] is None
    with pytest.raises(KeyError):
        frames.to_odom('camera', [[1.0, 0.0, 0.0]], pos, rot)
    with pytest.raises(ValueError, match='before any odometry'):
        frames.to_odom('base_link', [[1.0, 0.0, 0.0]], None, None)


def test_scans_with_unusable_angles_are_rejected():
    assert len(scan_points([1.0, 2.0, math.inf], -0.1, 0.1, 0.1, 10.0)) == 2
    for angle_min, inc in ((0.0, 1e308), (0.0, math.nan), (0.0, 0.0), (1e300, 0.01)):
        with pytest.raises(ValueError):
            scan_points([1.0, 2.0], angle_min, inc, 0.1, 10.0)


def test_heave_of_a_pitched_body_is_its_vertical_speed():
    rot = rpy_matrix(0.0, -0.3, 0.0)            # nose up 0.3 rad
    s = robot_state(np.zeros(3), rot, np.array([0.2, 0.0, 0.0]), 0.0)
    assert s.vz == pytest.approx(0.2 * math.sin(0.3)) and s.v == 0.2


def test_the_ground_under_a_robot_on_a_slope_is_not_an_obstacle():
    # robot on a 26.6 deg slope (rise 0.5) facing down it, base_link 0.064 above the ground
    pitch = math.atan(0.5)
    rot = rpy_matrix(0.0, pitch, 0.0)
    contact = np.zeros(3)
    base = contact + TP.base_height * rot[:, 2]
    xs = np.linspace(0.3, 3.0, 30)
    slope = np.stack([xs, np.zeros_like(xs), -0.5 * xs], axis=1)
    post = np.stack([np.full(5, 2.0), np.zeros(5), np.linspace(-0.8, -0.6, 5)], axis=1)
    mask = ground_mask(np.vstack([slope, post]), base, rot, TP)
    assert mask[:30].all() and not mask[30:].any()


def bottom_with_obstacles(rng):
    xy = rng.uniform([0.5, -3.0], [7.0, 3.0], (1500, 2))
    bottom = np.column_stack([xy, -3.0 + 0.3 * xy[:, 0] / 7.0 + rng.normal(0, 0.02, 1500)])
    sphere = sample_sphere(np.array([4.0, 0.0, -1.8]), 0.5, 0.05)
    sphere = sphere[sphere[:, 0] < 4.0]          # the side the sonar sees
    pillar = np.stack([np.full(60, 3.0), np.full(60, 1.5), np.linspace(-2.9, -1.0, 60)], axis=1)
    return bottom, sphere, pillar


def test_the_bottom_is_floor_and_obstacles_standing_on_it_are_not():
    bottom, sphere, pillar = bottom_with_obstacles(np.random.default_rng(1))
    terrain, keys, heights = floor_points(np.vstack([bottom, sphere, pillar]), TP,
                                          np.array([0.0, 0.0, -1.0]))
    n_b, n_s = len(bottom), len(sphere)
    assert terrain[:n_b].mean() > 0.97
    assert not terrain[n_b:n_b + n_s].any()
    assert terrain[n_b + n_s:].sum() <= 10          # at most the pillar's foot
    assert len(keys) > 200 and np.all(heights < -2.6)


@pytest.mark.parametrize('sensor_z', [-2.5, -1.5, -0.5])
def test_a_floating_sphere_seen_from_below_beside_or_above_is_never_floor(sensor_z):
    centre = np.array([3.0, 0.0, -1.5])
    sphere = sample_sphere(centre, 0.5, 0.02)
    sensor = np.array([0.0, 0.0, sensor_z])
    facing = np.einsum('ij,ij->i', sphere - centre, sensor - sphere) > 0.0
    terrain, keys, _ = floor_points(sphere[facing], TP, sensor)
    assert not terrain.any() and len(keys) == 0


def test_floor_map_remembers_then_forgets_and_rollouts_follow_the_floor():
    bottom, _, _ = bottom_with_obstacles(np.random.default_rng(2))
    _, keys, heights = floor_points(bottom, TP)
    fm = FloorMap()
    fm.update(keys, heights, 0.0, TP.floor_cell, 5.0)
    grid = fm.local(np.array([3.0, 0.0, -2.9]), 3.0)
    assert grid is not None
    # a rollout diving straight down from just above the bottom stays on it
    z0 = -2.75
    pos = np.zeros((1, 30, 3))
    pos[0, :, 0] = np.linspace(3.0, 4.5, 30)
    pos[0, :, 2] = z0 - 0.1 * np.arange(1, 31) * 0.1
    follow_floor(pos, grid, TP.base_height)
    floor = grid.height_at(pos[0, :, 0], pos[0, :, 1])
    assert np.all(pos[0, :, 2] >= floor + TP.base_height - 1e-9)
    # where the floor is unknown nothing moves
    far = np.zeros((1, 3, 3))
    far[0, :, 0] = 50.0
    far[0, :, 2] = -9.0
    follow_floor(far, grid, TP.base_height)
    assert np.all(far[0, :, 2] == -9.0)
    fm.update(np.zeros(0, dtype=np.int64), np.zeros(0), 10.0, TP.floor_cell, 5.0)
    assert len(fm) == 0


def test_rollouts_sharing_a_track_follow_the_floor_as_when_read_one_by_one():
    bottom, _, _ = bottom_with_obstacles(np.random.default_rng(2))
    _, keys, heights = floor_points(bottom, TP)
    fm = FloorMap()
    fm.update(keys, heights, 0.0, TP.floor_cell, 5.0)
    state = RobotState(np.array([2.0, 0.0, -2.6]), 0.3, 0.2, 0.0, -0.05)
    axes = (np.linspace(0.0, 0.4, 4), np.linspace(-0.5, 0.5, 5), np.linspace(-0.2, 0.2, 3))
    positions, _ = rollout_axes(state, axes, 3.0, 0.1)
    one_by_one = positions.copy()
    grid = fm.local(state.position, 3.0)
    follow_floor(one_by_one, grid, TP.base_height)
    follow_floor(positions, grid, TP.base_height, shared=len(axes[2]))
    assert np.array_equal(positions, one_by_one)
    assert (one_by_one[:, :, 2] != rollout_axes(state, axes, 3.0, 0.1)[0][:, :, 2]).any()


def _dense_lies_on(fm, points, centre, half_side):
    """Test points against a dense patch of the map: the reference for FloorMap.lies_on."""
    grid = fm.local(centre, half_side)
    out = np.zeros(len(points), dtype=bool)
    if grid is None:
        return out
    h = np.where(np.isfinite(grid.heights), grid.heights, np.nan)
    n, m = h.shape
    i = np.floor(points[:, 0] / grid.cell).astype(np.int64) - grid.i0
    j = np.floor(points[:, 1] / grid.cell).astype(np.int64) - grid.j0
    inside = (i >= 0) & (i < n) & (j >= 0) & (j < m)
    out[inside] = terrain._on_neighbour_floor(h, i[inside] * m + j[inside],
                                              points[inside, 2], grid.cell, TP)
    return out


def test_the_floor_maps_sparse_test_answers_as_a_dense_patch_does():
    rng = np.random.default_rng(5)
    bottom, _, _ = bottom_with_obstacles(rng)
    _, keys, heights = floor_points(bottom, TP)
    fm = FloorMap()
    fm.update(keys, heights, 0.0, TP.floor_cell, 5.0)
    # points on, above and below the floor, around and beyond the patch's edge
    pts = bottom[rng.choice(len(bottom), 600)] + rng.normal(0.0, [0.6, 0.6, 0.15], (600, 3))
    hits = 0
    for centre, half in (((3.0, 0.0, -2.9), 3.0), ((1.0, 1.0, -2.9), 1.2),
                         ((40.0, 0.0, -2.9), 2.0)):
        centre = np.array(centre)
        sparse = fm.lies_on(pts, centre, half, TP)
        np.testing.assert_array_equal(sparse, _dense_lies_on(fm, pts, centre, half))
        hits += int(sparse.sum())
    assert 0 < hits < 2 * len(pts)
    assert not FloorMap().lies_on(pts, np.zeros(3), 3.0, TP).any()


def test_a_wall_that_left_the_field_of_view_still_stops_the_robot(params):
    limits = medium_limits(params['dynamics'])['land']
    # the goal lies behind the wall's end: rounding it, rollouts toward the goal cut the
    # corner through the wall unless the window remembers it
    wall = np.stack([np.full(60, 1.0), np.linspace(-1.5, 1.5, 60), np.zeros(60)], axis=1)
    goal = np.array([2.0, 1.8, 0.0])

    def closest_approach(remember: bool) -> float:
        cfg = planner_config(dict(params['planner'], **{'dwa.remember_obstacles': remember}))
        p = HybridPlanner(cfg)
        p.set_goal(goal)
        pos, yaw, v, w = np.zeros(3), 0.0, 0.0, 0.0
        closest = np.inf
        for k in range(400):
            # the wall is seen in the first cycle only (then it is out of view, or shadowed)
            cloud = wall if k == 0 else np.zeros((0, 3))
            res = p.plan(RobotState(pos.copy(), yaw, v, w, 0.0), cloud, 'land', limits, 0.1 * k)
            p.finish_cycle()
            v, w = float(res.command[0]), float(res.command[1])
            yaw += w * 0.1
            pos = pos + 0.1 * v * np.array([np.cos(yaw), np.sin(yaw), 0.0])
            closest = min(closest, float(np.min(np.linalg.norm(wall[:, :2] - pos[:2], axis=1))))
        return closest - cfg.robot_radius
    # with the memory the window keeps its margin from the wall; without it drives into it
    assert closest_approach(True) >= params['planner']['dwa.safety_margin'] - 0.01
    assert closest_approach(False) < 0.0


def test_the_closed_form_eigen_solution_matches_numpy():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(400, 3, 3))
    cov = a @ a.transpose(0, 2, 1)
    cov[:50, 2, :] = cov[:50, :, 2] = 0.0           # flat: a zero eigenvalue, normal z
    vals, vec = terrain._least_spread(cov[:, 0, 0], cov[:, 0, 1], cov[:, 0, 2],
                                      cov[:, 1, 1], cov[:, 1, 2], cov[:, 2, 2])
    expected_vals, expected_vecs = np.linalg.eigh(cov)
    np.testing.assert_allclose(vals, expected_vals, atol=1e-9)
    np.testing.assert_allclose(np.abs(np.einsum('ij,ij->i', vec, expected_vecs[:, :, 0])),
                               1.0, atol=1e-9)
    np.testing.assert_allclose(np.abs(vec[:50, 2]), 1.0, atol=1e-9)


def test_the_dense_and_the_sorted_cube_index_give_the_same_normals(monkeypatch):
    # a ping's slope with a boulder on it: the dense index (some 20 000 cubes) and the
    # sorted one it falls back to beyond DENSE_CUBES find the same up-facing returns
    pts, sensor, _ = _slope_with_boulder(np.random.default_rng(5), 10.0)
    dense = terrain.upward_facing(pts, sensor, TP)
    monkeypatch.setattr(terrain, 'DENSE_CUBES', 0)
    assert 0.2 < dense.mean() < 1.0
    np.testing.assert_array_equal(terrain.upward_facing(pts, sensor, TP), dense)


@pytest.mark.parametrize('shape', [(7, 12), (150, 9)])
def test_box_sums_and_plane_fits_match_their_direct_forms(shape):
    # a ping's grid (band matrices) and a larger one (a summed-area table)
    rng = np.random.default_rng(4)
    grids = rng.normal(size=(2, *shape))
    half = 2
    direct = np.zeros_like(grids)
    for i in range(shape[0]):
        for j in range(shape[1]):
            direct[:, i, j] = grids[:, max(i - half, 0):i + half + 1,
                                    max(j - half, 0):j + half + 1].sum(axis=(1, 2))
    np.testing.assert_allclose(terrain._box_sums(grids, half), direct, atol=1e-11)
    # the plane through noisy heights, against least squares; columns in a line: none
    i, j = rng.uniform(0, 8, 30), rng.uniform(0, 8, 30)
    z = 0.3 - 0.2 * i + 0.05 * j + rng.normal(0.0, 0.01, 30)
    coef = np.linalg.lstsq(np.stack([np.ones(30), i, j], axis=1), z, rcond=None)[0]
    terms = (np.ones(30), i, j, z, i * i, i * j, j * j, i * z, j * z)
    sums = [np.array([v.sum()]) for v in terms]
    np.testing.assert_allclose(terrain._plane_at(*sums, np.array([2.0]), np.array([5.0])),
                               coef[0] + 2.0 * coef[1] + 5.0 * coef[2], atol=1e-12)
    terms = (np.ones(30), i, 2 * i, z, i * i, 2 * i * i, 4 * i * i, i * z, 2 * i * z)
    line = [np.array([v.sum()]) for v in terms]
    assert np.isnan(terrain._plane_at(*line, np.array([2.0]), np.array([5.0])))[0]


def _slope_with_boulder(rng, x_far: float):
    """Return a 0.5 slope off a shore at x = 6 (1 cm noise) and a boulder half sunk in it."""
    xs, ys = np.meshgrid(np.arange(6.5, x_far, 0.05), np.arange(-2.0, 2.0, 0.05),
                         indexing='ij')
    bottom = np.stack([xs.ravel(), ys.ravel(), -0.5 * (xs.ravel() - 6.0)], axis=1)
    centre, r = np.array([8.0, 0.0, -1.05]), 0.45      # 0.4 m above the bottom
    bottom = bottom[np.linalg.norm(bottom - centre, axis=1) > r]
    sensor = np.array([6.3, 0.0, -0.1])
    rock = sample_sphere(centre, r, 0.03)
    seen = (rock[:, 2] > -0.5 * (rock[:, 0] - 6.0)) & \
        (np.einsum('ij,ij->i', rock - centre, sensor - rock) > 0.0)
    rock = rock[seen]
    pts = np.vstack([bottom, rock]) + rng.normal(0.0, 0.01, (len(bottom) + len(rock), 3))
    return pts, sensor, len(bottom)


def test_a_boulder_half_sunk_in_the_slope_is_an_obstacle_not_floor(params):
    # at 25 cm columns the boulder's top and flanks are gentle enough to join the floor's
    # patch; it rises 0.4 m above the plane of the slope around it
    pts, sensor, n_bottom = _slope_with_boulder(np.random.default_rng(2), 10.0)
    terrain, _, _ = floor_points(pts, TP, sensor)
    top = np.r_[np.zeros(n_bottom, bool), np.ones(len(pts) - n_bottom, bool)] & \
        (pts[:, 2] > -0.5 * (pts[:, 0] - 6.0) + 2.0 * TP.floor_band)
    assert terrain[:n_bottom].mean() > 0.9
    assert top.sum() > 100 and terrain[top].mean() < 0.05, terrain[top].mean()
    kept = HybridPlanner(planner_config(params['planner'])).terrain_filter(
        pts, sensor, sensor, np.eye(3), 'water', 0.0)
    d = np.linalg.norm(kept[:, None, :] - pts[top][None, :, :], axis=2).min(axis=0)
    assert (d < 1e-12).mean() > 0.9
    assert len(kept) < 0.1 * n_bottom + top.sum()


def test_the_sonar_approaching_a_boulder_on_the_slope_keeps_it(params):
    # MuJoCo and the sonar: closing in on a boulder from up the slope, most of a ping lies
    # on its top, which the lidar's level-ground test took for ground
    from amphibious_planner.sim.profiles import RobotRig
    from amphibious_planner.sim.world import world_from_document
    from amphibious_planner.tools.bench_worlds import WATER
    centre, r = np.array([7.75, -1.68, -0.95]), 0.47
    world = world_from_document({
        'name': 'boulder', 'start': {'position': [6.2, -1.68, -0.05], 'yaw': 0.0},
        'goal': {'position': [12.0, 0.0, -1.5], 'tolerance': 0.25}, 'robot': {'radius': 0.3},
        'obstacles': [{'type': 'sphere', 'center': centre.tolist(), 'radius': r}],
        'water': {'polygon': WATER, 'depth': 3.0, 'shore_slope': 0.5}})
    rig = RobotRig(world, seed=0)
    planner = HybridPlanner(planner_config(params['planner']))
    per_ping = []
    for k in range(60):
        truth, o = rig.truth(), rig.odometry
        raw = rig.sonar.ping(truth)
        if len(raw):
            pts, origin = rig.frames.to_odom(rig.sonar.mount.frame, raw, o.position,
                                             o.rotation)
            out = planner.terrain_filter(pts, origin, o.position, o.rotation, 'water',
                                         0.1 * k)
            if k >= 30:
                per_ping.append(
                    (int((np.abs(np.linalg.norm(pts - centre, axis=1) - r) < 0.05).sum()),
                     int((np.abs(np.linalg.norm(out - centre, axis=1) - r) < 0.05).sum())))
        rig.advance(np.array([0.15, 0.0, -0.05]), 0.1)
    seen, kept = np.array(per_ping).T
    assert seen.sum() > 200 and (seen > 0).all(), per_ping
    # no ping loses it; the last 15 (within 0.7 m of its surface) keep nearly all of it.
    # Farther up the slope (0.75-0.9 m) the sonar, pitched 10 deg down, sees mostly its
    # top, and the terrain filter takes up to 85 % of that for the floor for about a
    # second (docs/design.md, "Known limits")
    assert (kept >= 0.1 * seen).all(), per_ping
    assert kept[-15:].sum() >= 0.9 * seen[-15:].sum(), per_ping
    assert kept.sum() >= 0.75 * seen.sum(), per_ping
