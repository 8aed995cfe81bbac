"""Closed loops offline: the paper's cases, the amphibious demo, the fish model."""

from amphibious_planner.core.dynamic_window import RobotState
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.sim.kinematic import FishModel
from amphibious_planner.sim.loop import simulate, SimulationSettings
from amphibious_planner.sim.perception import SimulatedSensor
from amphibious_planner.sim.world import load_world, parse_world
from conftest import world_file
import numpy as np
import pytest


def run(name, method, params, **kw):
    return simulate(load_world(world_file(name)), method, params['planner'],
                    params['dynamics'], params['detector'], SimulationSettings(**kw))


def test_case1_plain_diagonal_both_fields_reach_along_the_straight_line(params):
    for method in ('traditional_apf', 'improved_apf'):
        r = run('paper_case1', method, params)
        assert r.reached and not r.collided
        assert r.path_length_m == pytest.approx(np.hypot(10, 10), abs=1e-3)


@pytest.mark.parametrize('case', ['paper_case2', 'paper_case3', 'paper_case4',
                                  'paper_case5'])
def test_traditional_fails_and_improved_reaches(case, params):
    trad = run(case, 'traditional_apf', params)
    imp = run(case, 'improved_apf', params)
    assert not trad.reached and trad.status == 'stalled'
    assert imp.reached and not imp.collided and imp.final_goal_distance_m == 0.0


@pytest.mark.parametrize('case', ['paper_case4', 'paper_case5'])
def test_local_minimum_cases_are_escaped_with_virtual_goals(case, params):
    imp = run(case, 'improved_apf', params)
    assert imp.virtual_goals >= 1


@pytest.fixture(scope='module')
def demo(params):
    return run('amphibious_demo', 'hybrid', params)


def test_hybrid_demo_reaches_goal_without_collision(demo):
    assert demo.reached and not demo.collided and demo.status == 'reached'
    assert demo.min_clearance_m > 0.0


def test_hybrid_demo_switches_land_to_water_exactly_once(demo):
    known = [m for m in demo.media if m != 'unknown']
    changes = [(a, b) for a, b in zip(known, known[1:]) if a != b]
    assert changes == [('land', 'water')] and demo.medium_switches == 1


def test_robot_stays_still_until_medium_known(demo):
    first_known = next(i for i, m in enumerate(demo.media) if m != 'unknown')
    assert first_known > 0
    assert np.all(demo.commands[:first_known] == 0.0)


def test_every_command_is_finite_and_inside_its_cycles_active_limits(demo):
    assert np.all(np.isfinite(demo.commands))
    for cmd, lim, medium in zip(demo.commands, demo.limits, demo.media):
        assert lim.contains(*cmd), (cmd, lim)
        if medium == 'land':
            assert cmd[2] == 0.0


def test_limits_blend_over_transition_steps(demo, params):
    speeds = np.array([lim.max_speed for lim in demo.limits])
    land, water = (DynamicLimits.for_medium(m).max_speed for m in ('land', 'water'))
    between = np.flatnonzero((speeds > land + 1e-9) & (speeds < water - 1e-9))
    assert len(between) == params['dynamics']['transition_steps'] - 1
    assert np.all(np.diff(speeds[between[0] - 1:between[-1] + 2]) > 0)


def test_zero_command_when_goal_reached(demo):
    assert demo.statuses[-1] == 'goal_reached'
    assert np.all(demo.commands[-1] == 0.0)


def test_fish_on_ground_on_land_and_inside_water_column(demo):
    w = load_world(world_file('amphibious_demo'))
    pos = demo.positions
    ground = w.ground_z(pos)
    wet = w.in_water_region(pos)
    assert np.allclose(pos[~wet, 2], ground[~wet])
    assert np.all(pos[wet, 2] >= ground[wet] - 1e-9) and np.all(pos[wet, 2] <= 1e-9)
    assert pos[-1, 2] == pytest.approx(-1.5, abs=0.25)


def test_zero_transition_steps_switch_at_once(params):
    r = run('amphibious_demo', 'hybrid', params, transition_steps=0, max_time_s=80)
    speeds = np.array([lim.max_speed for lim in r.limits])
    assert set(np.round(speeds, 6)) <= {0.13, 0.23}


WATER_TO_LAND = """
start: {position: [10.0, 0.0, -1.0], yaw: 3.14159}
goal:  {position: [1.0, 1.0, 0.0], tolerance: 0.25}
obstacles:
  - {type: sphere, center: [7.0, 0.3, -0.9], radius: 0.4}
  - {type: cylinder, center: [3.0, 0.2], radius: 0.3}
water: {polygon: [[5, -10], [20, -10], [20, 10], [5, 10]], depth: 3.0}
"""


def test_hybrid_water_to_land_reaches_and_switches_once(params):
    w = parse_world(WATER_TO_LAND, 'water_to_land.yaml')
    r = simulate(w, 'hybrid', params['planner'], params['dynamics'], params['detector'])
    assert r.reached and not r.collided and r.medium_switches == 1
    known = [m for m in r.media if m != 'unknown']
    assert known[0] == 'water' and known[-1] == 'land'


def test_fish_model_respects_true_medium_limits_and_stays_finite():
    w = parse_world(WATER_TO_LAND, 'w.yaml')
    limits = {m: DynamicLimits.for_medium(m) for m in ('land', 'water')}
    fish = FishModel(w, limits)
    s = RobotState(np.array([2.0, -3.0, 0.0]), 0.0)
    for _ in range(100):
        s = fish.step(s, np.array([5.0, 3.0, 1.0]), 0.1)      # way beyond the limits
        assert 0 <= s.v <= limits['land'].max_speed + 1e-12
        assert abs(s.w) <= limits['land'].max_yaw_rate + 1e-12 and s.vz == 0.0
    s = fish.step(s, np.array([np.nan, np.inf, -np.inf]), 0.1)
    assert np.all(np.isfinite(s.position)) and np.isfinite(s.v)
    # acceleration limit: from rest, one step gains at most max_accel * dt
    s0 = RobotState(np.array([2.0, -3.0, 0.0]), 0.0)
    s1 = fish.step(s0, np.array([0.13, 0.0, 0.0]), 0.1)
    assert s1.v <= limits['land'].max_accel * 0.1 + 1e-12


def test_sensor_returns_points_within_range_reproducibly():
    w = load_world(world_file('amphibious_demo'))
    a = SimulatedSensor(w, sensor_range=2.0, noise_std=0.01, seed=4)
    b = SimulatedSensor(w, sensor_range=2.0, noise_std=0.01, seed=4)
    q = np.array([3.0, 1.0, 0.0])
    pa, pb = a.sense(q), b.sense(q)
    np.testing.assert_array_equal(pa, pb)
    assert len(pa) > 100
    clean = SimulatedSensor(w, sensor_range=2.0).sense(q)
    assert np.all(np.linalg.norm(clean - q, axis=1) <= 2.0 + 1e-9)
    np.testing.assert_allclose(w.obstacle_distances(clean).min(axis=1), 0.0, atol=1e-9)
