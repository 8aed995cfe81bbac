"""Obstacle sets built when a cloud arrives (prepare_obstacles): when they serve a cycle."""

from dataclasses import replace

from amphibious_planner.core import config as planner_configuration
from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.dynamic_window import RobotState
from amphibious_planner.core.hybrid import HybridPlanner
from amphibious_planner.core.obstacle_views import PREPARED_SLACK_M
from amphibious_planner.sim.perception import SimulatedSensor
from amphibious_planner.tools.bench_worlds import generate
import numpy as np
import pytest


@pytest.fixture
def built(monkeypatch):
    """Count the obstacle sets plan() builds itself."""
    count = {'n': 0}
    real = planner_configuration.ObstacleSet

    def counting(*a, **k):
        count['n'] += 1
        return real(*a, **k)
    monkeypatch.setattr(planner_configuration, 'ObstacleSet', counting)

    def plan_builds(planner, *args):
        before = count['n']
        result = planner.plan(*args)
        return result, count['n'] - before
    return plan_builds


@pytest.mark.parametrize('family, medium', [('cluttered_forest', 'land'),
                                            ('underwater_forest', 'water')])
def test_prepared_set_decides_like_the_cycle_and_is_used(params, family, medium):
    # The node prepares the set when the cloud arrives, around the latest pose (here the
    # one a cycle before); the cycle then uses it.  Beyond the crop radius nothing a
    # decision reads can change, so on these worlds the commands are the same as with a
    # set built in the cycle.
    world = generate(family, 3)
    cfg = planner_config(params['planner'])
    limits = medium_limits(params['dynamics'])[medium]
    sensor = SimulatedSensor(world)
    prepared, plain = HybridPlanner(cfg), HybridPlanner(cfg)
    for p in (prepared, plain):
        p.set_goal(world.goal)
    pos, yaw, v, w, vz = world.start.astype(float), float(world.start_yaw), 0.0, 0.0, 0.0
    used = 0
    last = pos.copy()
    for k in range(250):
        state = RobotState(pos.copy(), yaw, v, w, vz)
        cloud = sensor.sense(pos)
        # the pose one cycle ago, at the cloud's time
        prepared.prepare_obstacles(cloud, last, medium, limits, 0.1 * k)
        last = pos.copy()
        a = prepared.plan(state, cloud, medium, limits, 0.1 * k)
        used += a.obstacle_points == len(prepared.views.prepared.obstacles)
        b = plain.plan(state, cloud, medium, limits, 0.1 * k)
        np.testing.assert_array_equal(a.command, b.command)
        v, w, vz = (float(c) for c in a.command)
        yaw += w * 0.1
        pos = pos + 0.1 * np.array([v * np.cos(yaw), v * np.sin(yaw), vz])
    assert used == 250


def test_prepared_set_is_left_when_it_no_longer_covers_the_cycle(params, built):
    cfg = planner_config(params['planner'])
    limits = medium_limits(params['dynamics'])['land']
    rng = np.random.default_rng(0)
    cloud = np.column_stack([rng.uniform(-3, 3, (500, 2)) + [4.0, 0.0], np.zeros(500)])
    p = HybridPlanner(cfg)
    p.set_goal(np.array([8.0, 0.0, 0.0]))

    def state(x, z=0.0):
        return RobotState(np.array([x, 0.0, z]), 0.0, 0.0, 0.0, 0.0)
    p.prepare_obstacles(cloud, np.zeros(3), 'land', limits, 0.0)
    assert built(p, state(0.0), cloud, 'land', limits, 0.0)[1] == 0
    # moved, but less than the slack: still served
    assert built(p, state(0.9 * PREPARED_SLACK_M), cloud, 'land', limits, 0.1)[1] == 0
    # moved farther than the slack
    assert built(p, state(1.1 * PREPARED_SLACK_M), cloud, 'land', limits, 0.2)[1] == 1
    # a different array (a new cloud), even with the same points
    assert built(p, state(0.0), cloud.copy(), 'land', limits, 0.3)[1] == 1
    # on land at another height (the set is flattened onto the height it was built at)
    assert built(p, state(0.0, 0.01), cloud, 'land', limits, 0.4)[1] == 1
    # the other medium
    assert built(p, state(0.0), cloud, 'water', limits, 0.5)[1] == 1
    # limits whose crop radius outgrows the slack
    fast = replace(limits, max_speed=limits.max_speed + 0.1)
    assert built(p, state(0.0), cloud, 'land', fast, 0.6)[1] == 1
    # a new configuration
    p.set_config(replace(cfg, voxel_size=0.04))
    assert built(p, state(0.0), cloud, 'land', limits, 0.7)[1] == 1
    # an unknown medium or a non-finite pose prepares nothing
    p.prepare_obstacles(cloud, np.zeros(3), 'unknown', limits, 0.8)
    assert p.views.prepared is None
    p.prepare_obstacles(cloud, np.array([np.nan, 0.0, 0.0]), 'land', limits, 0.8)
    assert p.views.prepared is None
    # with tracking, the tracks are updated with a cloud given its time, and without it
    # the set is built all the same (the cycle updates the tracks)
    p.set_config(replace(cfg, tracking=replace(cfg.tracking, enabled=True, on_land=True)))
    p.tracker.reset(2)
    p.prepare_obstacles(cloud, np.zeros(3), 'land', limits)
    assert p.views.prepared is not None and len(p.tracker.ids) == 0
    p.prepare_obstacles(cloud, np.zeros(3), 'land', limits, 0.9)
    assert p.views.prepared is not None and len(p.tracker.ids) > 0
