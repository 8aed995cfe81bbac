"""Moving obstacles in worlds: parsing, positions over time, sensors and plants see them there."""

import subprocess
import sys

from amphibious_planner.sim.perception import SimulatedSensor
from amphibious_planner.sim.world import parse_world, WorldError
import numpy as np
import pytest

BASE = """
name: moving
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [8.0, 0.0, 0.0]}
robot: {radius: 0.3}
bounds: {min: [-2, -4, -1], max: [10, 4, 1]}
obstacles:
"""


def world(*entries: str):
    return parse_world(BASE + ''.join(f'  - {e}\n' for e in entries), source='moving.yaml')


def test_a_bouncing_cylinder_turns_at_the_box_and_stays_inside():
    w = world('{type: cylinder, center: [4, -1], radius: 0.5, '
              'motion: {velocity: [0, 1.0], box: {min: [0, -2, 0], max: [8, 2, 0]}}}')
    m = w.motions[0]
    t = np.linspace(0.0, 20.0, 2001)
    y = m.position(t)[:, 1]
    # the centre stays a radius inside the box: -1.5 .. 1.5, reached and turned at
    assert y.min() == pytest.approx(-1.5, abs=1e-9) and y.max() == pytest.approx(1.5, abs=1e-9)
    np.testing.assert_allclose(m.position([0.0, 2.5, 3.0, 5.5])[:, 1], [-1.0, 1.5, 1.0, -1.5])
    speed = np.abs(np.diff(y)) / np.diff(t)
    assert np.all(speed <= 1.0 + 1e-9)
    assert np.all(m.position(t)[:, 0] == 4.0)       # x does not move, z stays 0
    assert m.top_speed == pytest.approx(1.0)


def test_a_route_runs_at_its_speed_loops_back_or_stops_at_its_end():
    loop = world('{type: sphere, center: [2, 0, 0], radius: 0.3, '
                 'motion: {waypoints: [[2, 2, 0], [4, 2, 0]], speed: 0.5}}').motions[0]
    np.testing.assert_allclose(loop.position(2.0), [2.0, 1.0, 0.0])
    np.testing.assert_allclose(loop.position(6.0), [3.0, 2.0, 0.0])
    # back to the start along the straight line: 2 + 2 + sqrt(8) metres per lap
    lap = (4.0 + np.sqrt(8.0)) / 0.5
    np.testing.assert_allclose(loop.position(lap), [2.0, 0.0, 0.0], atol=1e-9)
    np.testing.assert_allclose(loop.position(lap + 2.0), [2.0, 1.0, 0.0], atol=1e-9)
    once = world('{type: sphere, center: [2, 0, 0], radius: 0.3, '
                 'motion: {waypoints: [[2, 2, 0]], speed: 0.5, loop: false}}').motions[0]
    np.testing.assert_allclose(once.position([10.0, 100.0]), [[2.0, 2.0, 0.0]] * 2)


def test_the_snapshot_and_the_clearance_put_the_obstacle_where_it_is_then():
    w = world('{type: cylinder, center: [4, -3], radius: 0.3, motion: {velocity: [0, 0.1]}}',
              '{type: sphere, center: [9, 3, 0], radius: 0.4}')
    # motions come in obstacle_labels order: spheres, cylinders, groups of points
    assert w.moving and w.motions[0] is None and w.motions[1] is not None
    later = w.at(30.0)
    np.testing.assert_allclose(later.cylinders[0], [4.0, 0.0, 0.3])
    np.testing.assert_array_equal(later.spheres, w.spheres)
    assert not later.moving
    q = np.array([[4.0, 0.0, 0.0]] * 2)
    c = w.clearance(q, [0.0, 30.0])
    assert c[0] == pytest.approx(3.0 - 0.6) and c[1] == pytest.approx(-0.6)
    assert w.clearance(q[:1])[0] == pytest.approx(2.4)          # no time: where it starts
    # a group of points moves as one
    p = world('{type: points, points: [[4, -1, 0], [4.2, -1, 0]], '
              'motion: {velocity: [0, 0.5, 0]}}')
    np.testing.assert_allclose(p.at(2.0).points, [[4.0, 0.0, 0.0], [4.2, 0.0, 0.0]])


def test_the_ideal_sensor_sees_a_moving_obstacle_where_it_is():
    w = world('{type: sphere, center: [3, -3, 0], radius: 0.3, motion: {velocity: [0, 0.2, 0]}}')
    sensor = SimulatedSensor(w, sensor_range=3.5, resolution=0.05)
    assert len(sensor.sense(np.zeros(3), 0.0)) == 0             # 3.9 m away at the start
    seen = sensor.sense(np.zeros(3), 15.0)                         # wholly at (3, 0, 0) then
    assert len(seen)
    np.testing.assert_allclose(seen.mean(axis=0), [3.0, 0.0, 0.0], atol=0.02)


@pytest.mark.parametrize('motion, key, words', [
    ('{velocity: [0, .nan, 0]}', 'obstacles[0].motion.velocity[1]', 'finite'),
    ('{velocity: [0, 1]}', 'obstacles[0].motion.velocity', '3 numbers'),
    ('{waypoints: [[1, 1, 0]], speed: -0.1}', 'obstacles[0].motion.speed', '>= 0'),
    ('{waypoints: [[1, .inf, 0]], speed: 0.1}', 'obstacles[0].motion.waypoints[0][1]',
     'finite'),
    ('{waypoints: [], speed: 0.1}', 'obstacles[0].motion.waypoints', 'non-empty'),
    ('{waypoints: [[1, 1, 0]]}', 'obstacles[0].motion.speed', 'missing'),
    ('{waypoints: [[1, 1, 0]], speed: 1, loop: maybe}', 'obstacles[0].motion.loop',
     'true or false'),
    ('{velocity: [0, 1, 0], waypoints: [[1, 1, 0]]}', 'obstacles[0].motion', 'either'),
    ('{}', 'obstacles[0].motion', 'either'),
    ('{velocity: [0, 1, 0], spin: 2}', 'obstacles[0].motion.spin', 'unknown key'),
    ('{velocity: [0, 1, 0], box: {min: [0, 0, 0], max: [1, -1, 1]}}',
     'obstacles[0].motion.box', 'below min'),
    ('{velocity: [0, 1, 0], box: {min: [3, 3, -1], max: [5, 4, 1]}}',
     'obstacles[0].motion.box', 'inside it at the start'),
])
def test_broken_motions_name_the_key(motion, key, words):
    with pytest.raises(WorldError) as e:
        world(f'{{type: sphere, center: [4, 0, 0], radius: 0.3, motion: {motion}}}')
    msg = str(e.value)
    assert msg.startswith('moving.yaml: ') and key in msg and words in msg, msg


def test_a_cylinder_moves_horizontally_only():
    with pytest.raises(WorldError, match=r'motion.velocity: a cylinder moves horizontally'):
        world('{type: cylinder, center: [4, 0], radius: 0.3, motion: {velocity: [0, 1, 1]}}')
    w = world('{type: cylinder, center: [4, 0], radius: 0.3, motion: {velocity: [0, 1]}}')
    assert w.motions[0].velocity.tolist() == [0.0, 1.0, 0.0]


def test_simulate_refuses_a_broken_motion_in_one_line(tmp_path):
    path = tmp_path / 'bad_motion.yaml'
    path.write_text(BASE + '  - {type: sphere, center: [4, 0, 0], radius: 0.3, '
                    'motion: {waypoints: [[4, 2, 0]], speed: -1}}\n')
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.simulate',
                          '--world', str(path), '--profile', 'ideal', '--max-time', '1'],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 2, out.stderr
    err = out.stderr.strip().splitlines()
    assert len(err) == 1 and 'bad_motion.yaml: obstacles[0].motion.speed' in err[0], err


def test_a_moving_cylinder_that_runs_into_the_resting_fish_is_a_contact():
    from amphibious_planner.sim.mujoco_plant import MujocoPlant
    from amphibious_planner.sim.sensors import Lidar
    # it crosses the fish's position 2 m ahead of the lidar at 0.2 m/s, then comes back
    cross = world('{type: cylinder, center: [2, -3], radius: 0.3, '
                  'motion: {velocity: [0, 0.2]}}')
    plant = MujocoPlant(cross)
    lidar = Lidar(plant, seed=None)
    ahead = np.argmin(np.abs(lidar.spec.angles()))
    ranges = []
    for _ in range(150):
        truth = plant.step(np.zeros(3), 0.1)
        ranges.append(lidar.scan(truth)[ahead])
    ranges = np.array(ranges)
    # the beam straight ahead sees it only while it passes, at 2 - 0.3 - 0.12 m (mount)
    near = np.isfinite(ranges)
    assert near.any() and not near.all()
    assert abs(np.min(ranges[near]) - (2.0 - 0.3 - 0.12)) < 0.05
    assert truth.contacts == 0                          # it passed 2 m ahead: no contact
    hit = world('{type: cylinder, center: [0, -3], radius: 0.3, '
                'motion: {velocity: [0, 0.2]}}')
    plant = MujocoPlant(hit)
    for _ in range(150):
        truth = plant.step(np.zeros(3), 0.1)
    assert truth.contacts >= 1 and truth.max_penetration_m > 0.0
