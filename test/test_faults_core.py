"""Fault behaviour of the core: unreachable goals, pressure noise and spikes, clock jumps."""

from dataclasses import replace

from amphibious_planner.core.config import medium_limits, planner_config
from amphibious_planner.core.dynamic_window import RobotState
from amphibious_planner.core.hybrid import (GOAL_REACHED, HybridPlanner, PLANNING_GAP_S,
                                            TRACKING, UNREACHABLE)
from amphibious_planner.core.medium_detector import DetectorParams, LAND, MediumDetector, WATER
from amphibious_planner.core.medium_detector import GRAVITY
from amphibious_planner.sim.loop import simulate, SimulationSettings
from amphibious_planner.sim.world import parse_world
import numpy as np
import pytest
import yaml


def ring(c, r, z=0.0, n=240):
    a = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack([c[0] + r * np.cos(a), c[1] + r * np.sin(a), np.full(n, z)], axis=1)


def setup(params, medium='land'):
    cfg = planner_config(params['planner'])
    lim = medium_limits(params['dynamics'])[medium]
    return cfg, lim


def test_goal_inside_an_obstacle_is_unreachable_after_the_timeout_and_latched(params):
    cfg, lim = setup(params)
    hp = HybridPlanner(cfg)
    hp.set_goal(np.array([2.0, 0.0, 0.0]))
    cloud = ring([2.1, 0.0], 0.25)                  # the goal is 0.1 m from its centre
    st = RobotState(np.zeros(3), 0.0, 0.0, 0.0, 0.0)
    t, statuses = 0.0, []
    while t < cfg.unreachable_after_s + 1.0:
        r = hp.plan(st, cloud, 'land', lim, t)
        statuses.append((t, r.status, r.command.copy()))
        t += 0.1
    first = next(t for t, s, _ in statuses if s == UNREACHABLE)
    assert cfg.unreachable_after_s - 0.15 <= first <= cfg.unreachable_after_s + 0.15
    assert all(np.all(c == 0.0) for t, s, c in statuses if s == UNREACHABLE)
    assert all(s == UNREACHABLE for t, s, _ in statuses if t >= first)
    assert 'inside an obstacle' in hp.unreachable
    # the obstacle goes away: still latched until a new goal is given
    assert hp.plan(st, np.zeros((0, 3)), 'land', lim, t).status == UNREACHABLE
    hp.set_goal(np.array([-2.0, 0.0, 0.0]))
    assert hp.plan(st, cloud, 'land', lim, t + 0.1).status == TRACKING


def test_a_forward_clock_jump_does_not_run_down_the_give_up_timers(params):
    cfg, lim = setup(params)
    hp = HybridPlanner(cfg)
    hp.set_goal(np.array([2.0, 0.0, 0.0]))
    cloud = ring([2.1, 0.0], 0.25)                  # the goal is inside an obstacle
    st = RobotState(np.zeros(3), 0.0, 0.0, 0.0, 0.0)
    assert hp.plan(st, cloud, 'land', lim, 0.0).status == TRACKING
    # an hour passes between two cycles (the clock jumped, or nothing was planned): at most
    # PLANNING_GAP_S of it counts, so the goal is not given up at once ...
    t = 3600.0
    assert hp.plan(st, cloud, 'land', lim, t).status == TRACKING
    planned = PLANNING_GAP_S
    while planned < cfg.unreachable_after_s - 0.2:
        t += 0.1
        planned += 0.1
        assert hp.plan(st, cloud, 'land', lim, t).status == TRACKING
    # ... but after unreachable_after_s of planning it is
    for _ in range(5):
        t += 0.1
        status = hp.plan(st, cloud, 'land', lim, t).status
    assert status == UNREACHABLE


def test_goal_inside_an_obstacle_under_water_too(params):
    cfg, lim = setup(params, 'water')
    hp = HybridPlanner(cfg)
    goal = np.array([2.0, 0.0, -1.0])
    hp.set_goal(goal)
    u = np.random.default_rng(0).normal(size=(400, 3))
    cloud = goal + 0.2 * u / np.linalg.norm(u, axis=1, keepdims=True)
    st = RobotState(np.array([0.0, 0.0, -1.0]), 0.0, 0.0, 0.0, 0.0)
    status = [hp.plan(st, cloud, 'water', lim, 0.1 * k).status for k in range(70)]
    assert status[0] == TRACKING and status[-1] == UNREACHABLE


def test_enclosed_goal_is_reported_in_bounded_time_without_collision(params):
    doc = {'name': 'enclosed', 'start': {'position': [0, 0, 0], 'yaw': 0.0},
           'goal': {'position': [5.0, 0.0, 0.0], 'tolerance': 0.2},
           'robot': {'radius': 0.3},
           'obstacles': [{'type': 'points', 'points': ring([5.0, 0.0], 1.0).tolist()}]}
    world = parse_world(yaml.safe_dump(doc), source='enclosed.yaml')
    res = simulate(world, 'hybrid', params['planner'], params['dynamics'], params['detector'],
                   SimulationSettings(max_time_s=200.0))
    assert res.status == UNREACHABLE and not res.collided
    assert res.sim_time_s < 120.0


def test_no_progress_timeout_gives_up(params):
    cfg, lim = setup(params)
    cfg = replace(cfg, no_progress_timeout_s=20.0)
    hp = HybridPlanner(cfg)
    hp.set_goal(np.array([10.0, 0.0, 0.0]))
    st = RobotState(np.zeros(3), 0.0, 0.0, 0.0, 0.0)          # the robot never moves
    out = [hp.plan(st, np.zeros((0, 3)), 'land', lim, 0.1 * k) for k in range(230)]
    first = next(k for k, r in enumerate(out) if r.status == UNREACHABLE)
    assert 199 <= first <= 201 and 'no progress' in hp.unreachable


def test_clock_jump_back_keeps_planning_and_resets_history(params):
    cfg, lim = setup(params)
    hp = HybridPlanner(cfg)
    hp.set_goal(np.array([3.0, 0.0, 0.0]))
    st = RobotState(np.zeros(3), 0.0, 0.05, 0.0, 0.0)
    for k in range(30):
        hp.plan(st, np.zeros((0, 3)), 'land', lim, 100.0 + 0.1 * k)
    hp.reset_clock()
    r = hp.plan(st, np.zeros((0, 3)), 'land', lim, 0.0)
    assert r.status == TRACKING and np.all(np.isfinite(r.command))
    assert 0.0 <= r.command[0] <= lim.max_speed
    far = RobotState(np.array([3.0, 0.0, 0.0]), 0.0, 0.0, 0.0, 0.0)
    assert hp.plan(far, np.zeros((0, 3)), 'land', lim, 0.1).status == GOAL_REACHED


def depth_to_pa(d, p=DetectorParams()):
    return p.atmospheric_pressure + p.water_density * GRAVITY * np.asarray(d)


def test_pressure_noise_300pa_and_spikes_cause_no_medium_chatter():
    det = MediumDetector()
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 600.0, 0.05)                       # 20 Hz for 10 minutes
    # on land, close to the exit threshold, then in water close to the entry threshold
    depth = np.where(t < 300.0, 0.0, 0.35)
    p = depth_to_pa(depth) + rng.normal(0.0, 300.0, t.size)
    spikes = rng.random(t.size) < 0.02                    # 2 % of readings
    p[spikes] += rng.choice([-1.0, 1.0], spikes.sum()) * rng.uniform(2e4, 1e6, spikes.sum())
    media = [det.update(float(pi), float(ti)) for pi, ti in zip(p, t)]
    assert det.switches == 1
    assert media[int(200 / 0.05)] == LAND and media[-1] == WATER


def test_a_single_huge_spike_does_not_switch_the_medium():
    det = MediumDetector()
    for k in range(40):
        det.update(float(depth_to_pa(0.0)), 0.05 * k)
    assert det.medium == LAND
    det.update(1e7, 2.0)                                  # 1000 m for one reading
    for k in range(1, 40):
        det.update(float(depth_to_pa(0.0)), 2.0 + 0.05 * k)
    assert det.medium == LAND and det.switches == 0


def test_spikes_in_the_first_readings_do_not_decide_water_on_land():
    # Two of the first five readings spike (+50 kPa, 5 m): the first decision waits for a
    # full median window, so they never reach the low-pass (which would hold a 5 m start
    # past the debounce).  The same after a jump back of the clock with the medium known.
    for first in ([1, 0], [0, 1], [1, 1], [1, 0, 1]):
        det = MediumDetector()
        seen = []
        for k in range(40):
            spike = k < len(first) and first[k]
            seen.append(det.update(float(depth_to_pa(0.0)) + 5e4 * spike, 0.05 * k))
        assert WATER not in seen and det.medium == LAND, (first, seen)
        for k in range(40):
            spike = k < len(first) and first[k]
            det.update(float(depth_to_pa(0.0)) + 5e4 * spike, 0.05 * k)   # clock back
        assert det.medium == LAND and det.switches == 0, first


def test_a_jump_back_of_the_clock_restarts_the_filter_whatever_the_median_window():
    # with median_window 1 the window is full at once: the filter must still start afresh
    # at a jump back (a negative interval would drive the low-pass to -1e221)
    p = DetectorParams(median_window=1)
    det = MediumDetector(p)
    for k in range(20):
        det.update(float(depth_to_pa(0.0, p)), 100.0 + 0.1 * k)
    assert det.medium == LAND
    det.update(float(depth_to_pa(1.0, p)), 0.0)
    assert det.depth == pytest.approx(1.0) and det.medium == LAND
