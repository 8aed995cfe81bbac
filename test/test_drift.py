"""The current estimated from sway, and rollouts carried by it."""

import math

from amphibious_planner.core.drift import DriftEstimator
from amphibious_planner.core.dynamic_window import DwaParams, plan_window, RobotState
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.core.obstacles import ObstacleSet
from amphibious_planner.core.sensor_points import robot_state
import numpy as np
import pytest

WATER = DynamicLimits(max_speed=0.2, min_speed=0.0, max_yaw_rate=0.5, max_accel=0.2,
                      max_decel=0.3, max_yaw_accel=1.0, max_heave_speed=0.1,
                      max_heave_accel=0.2)
PARAMS = DwaParams(v_samples_3d=7, w_samples_3d=15, vz_samples=3)


def _feed(est, current, yaws, noise=0.0, seed=0, command=0.1, lag_s=0.0, worst=False):
    """
    Drive at ``command`` through the water, odometry adding the current.

    :return: the last estimate, or with ``worst`` the fastest estimate on the way.
    """
    rng = np.random.default_rng(seed)
    commands = np.broadcast_to(np.asarray(command, float), (len(yaws),))
    v = 0.0
    c = None
    fastest = 0.0
    for k, (yaw, cmd) in enumerate(zip(yaws, commands)):
        a = np.array([math.cos(yaw), math.sin(yaw)])
        n = np.array([-math.sin(yaw), math.cos(yaw)])
        c = est.update(yaw, v + float(a @ current) + rng.normal(0.0, noise),
                       float(n @ current) + rng.normal(0.0, noise), 0.1 * k)
        fastest = max(fastest, float(np.linalg.norm(c)))
        est.commanded(cmd, WATER)
        # the fish's speed through the water: the planner's ramp, or a first-order lag
        step = WATER.max_accel * 0.1
        v = v + (cmd - v) * (1.0 - math.exp(-0.1 / lag_s)) if lag_s else \
            v + max(-step, min(step, cmd - v))
    return fastest if worst else c


def test_current_is_recovered_over_changing_headings():
    current = np.array([0.03, -0.04])
    yaws = 1.5 * np.sin(0.1 * np.arange(600) / 4.0)
    c = _feed(DriftEstimator(10.0, 0.3), current, yaws, noise=0.01)
    assert np.linalg.norm(c[:2] - current) < 0.005
    assert c[2] == 0.0


def test_a_held_heading_sees_the_current_ahead_in_surge_and_across_in_sway():
    current = np.array([-0.05, 0.02])        # heading +x: 0.05 against, 0.02 across
    est = DriftEstimator(10.0, 0.3)
    c = _feed(est, current, np.zeros(400))
    assert np.allclose(c[:2], current, rtol=0.03)   # the prior keeps 2 % back
    # the window gets the fins' speed, not odometry's: 0.1 through the water
    assert abs(est.through_water(0.0, 0.1 - 0.05) - 0.1) < 0.002


def test_still_water_is_exactly_no_drift_even_for_a_lagging_fish():
    for lag in (0.0, 0.5, 1.5):
        c = _feed(DriftEstimator(10.0, 0.3), np.zeros(2), np.linspace(-3, 3, 400),
                  noise=0.005, lag_s=lag)
        assert not c.any(), lag
    # speeding up and slowing down all the time: a lag like the simulated fishes' (0.25 s
    # the kinematic one, about 0.3 s the MuJoCo one) and twice that never reads as a current
    stop_and_go = 0.1 + 0.1 * np.sign(np.sin(np.arange(600) * 0.1 / 3.0))
    for lag in (0.25, 0.5):
        assert _feed(DriftEstimator(10.0, 0.3), np.zeros(2), np.linspace(-3, 3, 600),
                     noise=0.005, command=stop_and_go, lag_s=lag, worst=True) == 0.0, lag
    assert not _feed(DriftEstimator(0.0, 0.3), np.array([0.1, 0.1]),
                     np.linspace(-3, 3, 100)).any()


def test_a_head_current_is_seen_while_the_fish_is_told_to_stand_still():
    # the window froze at zero speed when odometry's backward surge was taken for the
    # fins' own: with the estimate the window works from the speed through the water
    est = DriftEstimator(10.0, 0.3)
    c = _feed(est, np.array([-0.05, 0.0]), np.zeros(300), noise=0.005, command=0.0)
    assert abs(c[0] + 0.05) < 0.005 and abs(est.through_water(0.0, -0.05)) < 0.005


def test_bad_samples_are_ignored_and_the_estimate_is_bounded():
    est = DriftEstimator(10.0, 0.1)
    c = _feed(est, np.array([0.0, 2.0]), np.zeros(200))
    assert math.isclose(float(np.linalg.norm(c)), 0.1)
    before = est.velocity.copy()
    for yaw, surge, sway, t in ((math.nan, 0.0, 0.0, 30.0), (0.0, 0.1, math.inf, 30.0),
                                (0.0, 0.1, -5.0, 1.0)):
        est.update(yaw, surge, sway, t)
        assert np.isfinite(est.velocity).all()
    assert np.array_equal(est.velocity, before)


def test_odometry_sway_is_the_body_lateral_speed():
    yaw = 0.7
    rot = np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0],
                    [0, 0, 1.0]])
    s = robot_state(np.zeros(3), rot, np.array([0.1, -0.03, 0.0]), 0.0)
    assert (s.v, s.sway) == (0.1, -0.03)


def _plan(drift, obstacles=None):
    state = RobotState(np.array([0.0, 0.0, -1.0]), 0.0, v=0.15)
    obs = ObstacleSet(np.empty((0, 3)) if obstacles is None else obstacles)
    return plan_window(state, WATER, obs, np.array([4.0, 0.0, -1.0]), PARAMS, 0.1, 0.3,
                       planar=False, drift=drift)


def test_a_cross_current_makes_the_fish_crab_into_it():
    still = _plan(None)
    pushed = _plan(np.array([0.0, 0.1, 0.0]))     # current toward +y (the fish's left)
    assert abs(still.command[1]) < 1e-9
    assert pushed.command[1] < 0.0               # turns right, upstream
    end = pushed.positions[pushed.index, -1]
    cmds = pushed.commands
    straight = int(np.argmin(np.abs(cmds[:, 1]) + np.abs(cmds[:, 0] - 0.2) +
                             np.abs(cmds[:, 2])))
    straight_end = pushed.positions[straight][-1]
    assert abs(end[1]) < abs(straight_end[1])    # it ends nearer the line to the target


def test_rollouts_carried_by_the_current_keep_clear_of_what_lies_downstream():
    # a wall 0.5 m to the left: without drift straight ahead clears it; a 0.15 m/s current
    # toward it would carry a straight rollout into it within the horizon
    wall = np.array([[x, 0.85, z] for x in np.arange(-1.0, 5.0, 0.05)
                     for z in (-1.2, -1.0, -0.8)])
    drift = np.array([0.0, 0.15, 0.0])
    res = _plan(drift, wall)
    assert res.index >= 0
    gaps = np.linalg.norm(res.positions[res.index][:, None, :] - wall[None], axis=2).min()
    assert gaps > 0.3
    # the same candidates without the current: straight ahead keeps its distance from the
    # wall in still water; carried by the current it comes within a few centimetres
    still = _plan(None, wall)
    straight = int(np.argmin(np.abs(res.commands[:, 1]) + np.abs(res.commands[:, 2]) -
                             res.commands[:, 0]))
    assert still.terms['clearance'][straight] > 0.2
    assert res.terms['clearance'][straight] < still.terms['clearance'][straight] - 0.1


def test_zero_drift_is_the_same_plan_as_none():
    a, b = _plan(None), _plan(np.zeros(3))
    assert np.array_equal(a.command, b.command) and np.array_equal(a.scores, b.scores)


def test_a_fish_in_a_cross_current_crosses_the_shore_to_the_goal(params):
    # the robot profile: MuJoCo plant, sonar, drifting odometry, 0.05 m/s across the
    # start-goal line (a quarter of the top swimming speed)
    from amphibious_planner.sim.loop import simulate, SimulationSettings
    from amphibious_planner.tools.bench_worlds import generate, with_cross_current
    world = with_cross_current(generate('shore_crossing', 9), 0.05, -1)
    res = simulate(world, 'hybrid', params['planner'], params['dynamics'],
                   params['detector'],
                   SimulationSettings(max_time_s=200.0, profile='robot'))
    assert res.reached and res.contacts == 0, res.status
    assert res.status == 'reached'


def test_the_planner_sees_a_head_current_while_it_swims_toward_the_goal(params):
    # The fish swims due +x at the command (the planner's ramp), the water flows -x: only
    # the surge residual shows it (sway is 0), so the planner must tell the estimator the
    # command it really held, not a stop each cycle.
    from amphibious_planner.core.config import medium_limits, planner_config
    from amphibious_planner.core.hybrid import HybridPlanner
    limits = medium_limits(params['dynamics'])['water']
    planner = HybridPlanner(planner_config(params['planner']))
    planner.set_goal(np.array([30.0, 0.0, -1.0]))
    head = -0.04
    pos, v = np.array([0.0, 0.0, -1.0]), 0.0
    for k in range(300):
        res = planner.plan(RobotState(pos.copy(), 0.0, v + head, 0.0, 0.0, 0.0), np.zeros((0, 3)),
                           'water', limits, 0.1 * k)
        cmd = float(res.command[0])
        step = limits.max_accel * 0.1
        v += max(-step, min(step, cmd - v))
        pos = pos + np.array([0.1 * (v + head), 0.0, 0.0])
    assert v > 0.5 * limits.max_speed, 'the fish must have been swimming'
    assert planner.drift.velocity[0] == pytest.approx(head, abs=0.01)
