"""World files: every shipped one loads; broken ones fail with file, key and reason."""

from amphibious_planner.sim.world import (load_world, MAX_OBSTACLES, parse_world,
                                          world_from_document, WorldError)
from conftest import shipped_worlds, world_file
import numpy as np
import pytest

GOOD = """
name: t
start: {position: [0.0, 0.0, 0.0], yaw: 0.0}
goal:  {position: [5.0, 0.0, 0.0], tolerance: 0.2}
robot: {radius: 0.3}
obstacles:
  - {type: sphere, center: [2.5, 0.0, 0.0], radius: 0.4}
"""


@pytest.mark.parametrize('name', shipped_worlds())
def test_every_shipped_world_loads(name):
    w = load_world(world_file(name))
    assert w.name == name
    assert w.clearance(w.start[None])[0] >= 0 and w.clearance(w.goal[None])[0] >= 0


def test_demo_world_is_amphibious():
    w = load_world(world_file('amphibious_demo'))
    assert w.medium_at(w.start[None])[0] == 'land'
    assert w.medium_at(w.goal[None])[0] == 'water'
    assert not w.is_planar


@pytest.mark.parametrize('text, key, words', [
    (GOOD + 'colour: red\n', 'colour', 'unknown key'),
    (GOOD.replace('radius: 0.3}', 'radius: 0.3, mass: 3}'), 'robot.mass', 'unknown key'),
    (GOOD.replace('tolerance: 0.2', 'tolerance: fast'), 'goal.tolerance', 'number'),
    (GOOD.replace('[5.0, 0.0, 0.0]', '[5.0, 0.0]'), 'goal.position', '3 numbers'),
    (GOOD.replace('[5.0, 0.0, 0.0]', '[2.6, 0.1, 0.0]'), 'goal.position', 'inside'),
    (GOOD.replace('[5.0, 0.0, 0.0]', '[2.5, 0.6, 0.0]'), 'goal.position', 'robot radius'),
    (GOOD + 'bounds: {min: [-1, -1, -1], max: [6, 1, 1]}\n'.replace('-1, -1, -1', '1, -1, -1'),
     'start.position', 'outside the world bounds'),
    (GOOD.replace('type: sphere', 'type: cube'), 'obstacles[0].type', 'sphere, cylinder'),
    (GOOD.replace('radius: 0.4', 'radius: -0.4'), 'obstacles[0].radius', '> 0'),
    (GOOD.replace('[0.0, 0.0, 0.0], yaw', '[0.0, 0.0, 1.0], yaw'), 'start.position',
     'off the ground'),
    ('start: [0, 0\n', 'line', 'YAML'),
    ('', '<file>', 'empty'),
    (GOOD + 'water: {polygon: [[0, 0], [1, 1]]}\n', 'water.polygon', 'at least 3'),
])
def test_broken_world_files_name_the_key(text, key, words):
    with pytest.raises(WorldError) as e:
        parse_world(text, source='broken.yaml')
    msg = str(e.value)
    assert msg.startswith('broken.yaml: ') and key in msg and words in msg, msg


def test_a_world_of_too_many_obstacles_is_refused_before_anything_is_built():
    import time
    posts = [{'type': 'cylinder', 'center': [50.0 + i * 1e-3, 9.0], 'radius': 0.01}
             for i in range(MAX_OBSTACLES + 1)]
    cloud = [{'type': 'points', 'points': [[50.0, 9.0, 0.5]] * (10 * MAX_OBSTACLES)}]
    for obstacles, key in ((posts, 'obstacles'), (cloud, 'obstacles[0].points')):
        doc = {'start': {'position': [0.0, 0.0, 0.0]}, 'goal': {'position': [5.0, 0.0, 0.0]},
               'obstacles': obstacles}
        t0 = time.monotonic()
        with pytest.raises(WorldError, match='obstacles: more than') as e:
            world_from_document(doc, source='huge.yaml')
        assert str(e.value).startswith(f'huge.yaml: {key}: ')
        assert time.monotonic() - t0 < 5.0          # refused before anything is built


def test_missing_file_is_a_world_error(tmp_path):
    with pytest.raises(WorldError, match='cannot read'):
        load_world(str(tmp_path / 'nope.yaml'))


def test_water_geometry_pressure_and_shore_slope():
    w = parse_world(GOOD.replace('[5.0, 0.0, 0.0]', '[5.0, 0.0, -0.5]')
                    + 'water: {polygon: [[4, -9], [20, -9], [20, 9], [4, 9]], '
                      'depth: 3.0, shore_slope: 0.5}\n')
    g = w.ground_z(np.array([[0.0, 0.0], [5.0, 0.0], [6.0, 0.0], [12.0, 0.0]]))
    np.testing.assert_allclose(g, [0.0, -0.5, -1.0, -3.0])      # slope 0.5, then flat
    q = np.array([[10.0, 0.0, -1.0], [2.0, 0.0, 0.0]])
    np.testing.assert_allclose(w.pressure_at(q), [101325 + 1000 * 9.80665, 101325])
    assert list(w.medium_at(q)) == ['water', 'land']
    np.testing.assert_allclose(w.feasible_z(np.array([[12.0, 0, 2.0], [12.0, 0, -9.0]])),
                               [[12, 0, 0.0], [12, 0, -3.0]])
