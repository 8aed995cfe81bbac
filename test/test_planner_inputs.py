"""The planner node's plain parts, without ROS: cycle pacing, input caches, the limits."""

from amphibious_planner.core.dynamic_window import DwaParams
from amphibious_planner.core.dynamics import DynamicLimits
from amphibious_planner.nodes.cycle_pacing import (coarse_window, CycleCredit, DEGRADE_AFTER,
                                                   OverrunGuard, RESTORE_AFTER)
from amphibious_planner.nodes.planner_inputs import LimitsFollower, ObstacleInputs
import numpy as np
import pytest


@pytest.mark.parametrize('odom_hz', [20.0, 30.0, 40.0, 100.0, 21.0])
def test_odometry_cycles_are_thinned_to_the_control_rate(odom_hz):
    # control_rate 20 Hz; odometry at or above it, each message up to 20 ms late
    rng = np.random.default_rng(int(odom_hz))
    gate = CycleCredit(1.0 / 20.0)
    n = 2000
    stamps = np.arange(n) / odom_hz + rng.uniform(0.0, 0.02, n)
    cycles = sum(gate.due(t) for t in np.sort(stamps))
    rate = cycles / stamps.max()
    assert 19.0 <= rate <= 20.5, rate          # never more than the control rate
    if odom_hz == 20.0:
        assert cycles == n                      # jitter alone drops nothing


def test_late_odometry_followed_by_an_on_time_one_runs_both():
    gate = CycleCredit(0.05)
    stamps = [0.0, 0.05, 0.10, 0.17, 0.20, 0.25, 0.32, 0.35, 0.40]   # two 20 ms late
    assert [gate.due(t) for t in stamps] == [True] * len(stamps)
    assert gate.due(0.41) is False              # a duplicate right after is only cached
    assert gate.due(0.30) is True               # clock went back: start over


def test_overruns_in_a_row_degrade_and_quick_cycles_restore():
    guard = OverrunGuard(0.1)
    assert [guard.account(150.0) for _ in range(DEGRADE_AFTER - 1)] == [None, None]
    guard.account(20.0)                         # an on-time cycle breaks the run
    assert not guard.degraded
    changes = [guard.account(150.0) for _ in range(DEGRADE_AFTER)]
    assert changes[-1] == OverrunGuard.DEGRADE and guard.degraded
    assert guard.overruns == 2 * DEGRADE_AFTER - 1
    # quick cycles, broken once by one just over half the period: counted afresh
    assert all(guard.account(10.0) is None for _ in range(RESTORE_AFTER - 1))
    guard.account(60.0)
    assert all(guard.account(10.0) is None for _ in range(RESTORE_AFTER - 1))
    assert guard.account(10.0) == OverrunGuard.RESTORE and not guard.degraded
    guard.account(150.0)
    guard.new_config()
    assert not guard.degraded


def test_the_coarse_window_halves_every_axis_within_its_floor():
    c = coarse_window(DwaParams())
    assert (c.v_samples, c.w_samples, c.v_samples_3d, c.w_samples_3d, c.vz_samples) == \
        (10, 10, 5, 5, 2)
    tiny = coarse_window(DwaParams(v_samples=3, w_samples=4, v_samples_3d=2, vz_samples=1))
    assert (tiny.v_samples, tiny.w_samples, tiny.v_samples_3d, tiny.vz_samples) == (3, 3, 3, 1)


def test_obstacle_inputs_merge_fresh_parts_and_keep_the_array_until_one_changes():
    inputs = ObstacleInputs()
    empty, new = inputs.points(0.0, 1.0)
    assert len(empty) == 0 and not new          # nothing yet, nothing new
    cloud = np.ones((4, 3))
    inputs.cloud.take(cloud, 1.0, 1.0)
    pts, new = inputs.points(1.1, 1.0)
    assert pts is cloud and new and inputs.due
    assert inputs.points(1.2, 1.0) == (cloud, False)
    scan = np.zeros((2, 3))
    inputs.scan.take(scan, 1.5, 1.5)
    both, new = inputs.points(1.6, 1.0)
    assert new and len(both) == 6
    assert inputs.points(1.7, 1.0)[0] is both   # the same object: a set built for it serves
    only_scan, new = inputs.points(2.2, 1.0)    # the cloud went stale
    assert new and only_scan is scan
    inputs.forget_times()
    assert len(inputs.points(2.3, 1.0)[0]) == 0


def test_a_set_built_ahead_serves_the_cycle_while_the_newest_is_not_built():
    inputs = ObstacleInputs()
    old = np.ones((3, 3))
    inputs.cloud.take(old, 0.0, 0.0)
    pts, _ = inputs.points(0.0, 1.0)
    inputs.due = False
    inputs.built(pts, True)
    newer = np.zeros((3, 3))
    inputs.cloud.take(newer, 0.5, 0.5)
    pts, _ = inputs.points(0.55, 1.0)           # arrived, its set not built yet
    assert pts is newer and inputs.for_cycle(pts, 0.55, 1.0) is old
    assert inputs.for_cycle(pts, 1.2, 1.0) is newer      # the built set's points too old
    inputs.due = False
    assert inputs.for_cycle(pts, 0.6, 1.0) is newer      # built: the newest
    inputs.built(pts, False)
    assert inputs.prepared is None


def _values(limits: DynamicLimits, prefix='active.'):
    return {prefix + k: float(v) for k, v in limits.__dict__.items()}


def test_the_limits_follower_takes_full_sets_merges_events_refuses_bad_ones():
    follow = LimitsFollower()
    land, water = DynamicLimits.for_medium('land'), DynamicLimits.for_medium('water')
    partial = dict(list(_values(land).items())[:3])
    assert follow.take(partial) is None and follow.limits is None     # incomplete: ignored
    assert follow.take(_values(land)) is None and follow.limits == land
    # an event changes one value: merged into the last full set
    assert follow.event({'active.max_speed': 0.05}, now=10.0) is None
    assert follow.limits.max_speed == 0.05 and follow.limits.max_yaw_rate == land.max_yaw_rate
    # a poll asked before that event may be older than it: dropped
    assert follow.answer(_values(water), asked=9.0) is None
    assert follow.limits.max_speed == 0.05
    assert follow.answer(_values(water), asked=11.0) is None and follow.limits == water
    # an invalid set is refused with its reason; the last limits stay
    why = follow.event({'active.max_speed': -1.0}, now=12.0)
    assert why is not None and 'keeping the last' in why and follow.limits == water
    assert follow.event({}, now=13.0) is None and follow.last_event == 12.0


def test_the_limits_follower_reads_its_own_prefix():
    follow = LimitsFollower(prefix='blend.')
    land = DynamicLimits.for_medium('land')
    assert follow.take(_values(land)) is None and follow.limits is None
    assert follow.take(_values(land, 'blend.')) is None and follow.limits == land
