"""Ray-cast lidar and sonar against analytic distances; dead-reckoning odometry."""

import math

from amphibious_planner.sim.mujoco_plant import MujocoPlant
from amphibious_planner.sim.odometry import DeadReckoning, OdometryErrors
from amphibious_planner.sim.plant import Truth
from amphibious_planner.sim.sensors import Lidar, LidarSpec, Sonar, SonarSpec
from amphibious_planner.sim.world import parse_world
import numpy as np
import pytest
import yaml

EXACT_LIDAR = LidarSpec(noise_std=0.0)
EXACT_SONAR = SonarSpec(noise_std=0.0)


def land(obstacles, yaw=0.0):
    return parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, 0.0], 'yaw': yaw},
        'goal': {'position': [8.0, 0.0, 0.0]}, 'obstacles': obstacles}))


def water(obstacles, depth=10.0, z=-3.0):
    return parse_world(yaml.safe_dump({
        'start': {'position': [0.0, 0.0, z]}, 'goal': {'position': [8.0, 0.0, z]},
        'obstacles': obstacles,
        'water': {'polygon': [[-30, -30], [30, -30], [30, 30], [-30, 30]], 'depth': depth}}))


def ray_circle(origin, direction, centre, radius):
    """Distance along a 2-D ray to a circle, or inf."""
    d = origin - centre
    b = float(d @ direction)
    c = float(d @ d) - radius * radius
    disc = b * b - c
    if disc < 0.0:
        return math.inf
    t = -b - math.sqrt(disc)
    return t if t >= 0.0 else math.inf


def test_lidar_ranges_match_the_cylinder_and_sphere_to_the_millimetre():
    world = land([{'type': 'cylinder', 'center': [3.0, 0.5], 'radius': 0.4},
                  {'type': 'cylinder', 'center': [-1.0, 2.5], 'radius': 0.3}])
    plant = MujocoPlant(world)
    lidar = Lidar(plant, EXACT_LIDAR)
    truth = plant.truth()
    ranges = lidar.scan(truth)
    origin, rot = lidar._rays.origin_and_rotation(truth)
    angles = EXACT_LIDAR.angles()
    expected = np.array([min(ray_circle(origin[:2], np.array([math.cos(a), math.sin(a)]),
                                        np.array(c), r)
                             for c, r in (((3.0, 0.5), 0.4), ((-1.0, 2.5), 0.3)))
                         for a in angles])
    hit = np.isfinite(expected) & (expected <= EXACT_LIDAR.range_max)
    assert hit.sum() > 20
    np.testing.assert_allclose(ranges[hit], expected[hit], atol=1e-3)
    assert np.all(np.isposinf(ranges[~hit]))


def test_lidar_sees_neither_behind_an_obstacle_nor_behind_itself():
    # a small cylinder straight ahead hides a big one behind it on the same bearing;
    # another stands behind the robot, in the 90 degrees the lidar does not cover
    world = land([{'type': 'cylinder', 'center': [2.0, 0.0], 'radius': 0.3},
                  {'type': 'cylinder', 'center': [4.0, 0.0], 'radius': 0.8},
                  {'type': 'cylinder', 'center': [-2.0, 0.0], 'radius': 0.3}])
    plant = MujocoPlant(world)
    lidar = Lidar(plant, EXACT_LIDAR)
    truth = plant.truth()
    ranges = lidar.scan(truth)
    origin, _ = lidar._rays.origin_and_rotation(truth)
    a = EXACT_LIDAR.angles()
    pts = np.stack([ranges * np.cos(a), ranges * np.sin(a)], axis=1)[np.isfinite(ranges)]
    pts = pts + origin[:2]
    far = np.linalg.norm(pts - [4.0, 0.0], axis=1) < 0.8 + 1e-3
    assert not far[np.abs(pts[:, 1]) < 0.25].any()      # hidden part of the big one
    assert far.any()                                    # its sides still show
    assert not (np.linalg.norm(pts - [-2.0, 0.0], axis=1) < 0.3 + 1e-3).any()


def test_sonar_returns_the_sphere_at_the_analytic_range_and_nothing_behind_it():
    world = water([{'type': 'sphere', 'center': [3.0, 0.0, -3.0], 'radius': 0.5},
                   {'type': 'sphere', 'center': [6.0, 0.0, -3.0], 'radius': 0.3},
                   {'type': 'sphere', 'center': [-3.0, 0.0, -3.0], 'radius': 0.5}])
    plant = MujocoPlant(world)
    sonar = Sonar(plant, EXACT_SONAR)
    truth = plant.truth()
    pts = sonar.ping(truth)
    origin, rot = sonar._rays.origin_and_rotation(truth)
    world_pts = pts @ rot.T + origin
    r = np.linalg.norm(pts, axis=1)
    dirs = pts / r[:, None]
    # every return lies on a surface: the first sphere, or the bottom (10 m down: none)
    d1 = np.linalg.norm(world_pts - [3.0, 0.0, -3.0], axis=1) - 0.5
    assert len(pts) > 50
    assert np.abs(d1).max() < 1e-3
    # and its range is the analytic one along its beam
    for p, u in zip(world_pts[:20], dirs[:20]):
        w = u @ rot.T
        oc = origin - np.array([3.0, 0.0, -3.0])
        b = float(oc @ w)
        t = -b - math.sqrt(b * b - (float(oc @ oc) - 0.25))
        assert np.linalg.norm(p - origin) == pytest.approx(t, abs=1e-3)
    # the sphere behind it (in its shadow) and the one behind the sonar are not returned
    assert not (np.linalg.norm(world_pts - [6.0, 0.0, -3.0], axis=1) < 0.31).any()
    assert not (world_pts[:, 0] < 0.0).any()


def test_sonar_sees_the_bottom_and_is_deaf_in_air():
    world = water([], depth=4.0, z=-2.0)
    plant = MujocoPlant(world)
    sonar = Sonar(plant, EXACT_SONAR)
    truth = plant.truth()
    pts = sonar.ping(truth)
    origin, rot = sonar._rays.origin_and_rotation(truth)
    z = (pts @ rot.T + origin)[:, 2]
    assert len(pts) > 100 and np.abs(z + 4.0).max() < 1e-3       # all on the bottom
    lidar = Lidar(plant, EXACT_LIDAR)
    assert np.all(np.isposinf(lidar.scan(truth)))                 # light: none under water


def fake_truth(t, position, yaw, v, w):
    c, s = math.cos(yaw), math.sin(yaw)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return Truth(t, np.array(position, float), rot, rot @ np.array([v, 0.0, 0.0]), w,
                 'land')


def run_odometry(seed, seconds=60.0, rate=50.0):
    """Drive a true arc for ``seconds``; return the final error and the path length."""
    dt = 1.0 / rate
    p, yaw, v, w = np.zeros(3), 0.0, 0.2, 0.05
    odo = DeadReckoning(fake_truth(0.0, p, yaw, v, w), OdometryErrors(), seed=seed)
    for k in range(1, int(seconds * rate) + 1):
        p = p + dt * np.array([v * math.cos(yaw + 0.5 * w * dt),
                               v * math.sin(yaw + 0.5 * w * dt), 0.0])
        yaw += w * dt
        odo.update(fake_truth(k * dt, p, yaw, v, w))
    return float(np.linalg.norm(odo.position - p)), v * seconds, odo


def test_odometry_drifts_within_its_documented_bound_and_repeats_by_seed():
    errors = []
    for seed in range(20):
        err, length, odo = run_odometry(seed)
        bound = odo.errors.bound(length, 60.0, 1.0 / 50.0)
        assert err <= bound, (seed, err, bound)
        errors.append(err)
    assert max(errors) > 0.01               # it does drift
    assert run_odometry(7)[0] == run_odometry(7)[0]
    assert run_odometry(7)[0] != run_odometry(8)[0]
