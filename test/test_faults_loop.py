"""
Faults in the closed loop: separate processes over DDS, sim time (issue: robustness).

Noisy and spiking pressure, a lost pressure sensor, the planner killed and restarted, the
dynamics server killed and back, the simulator restarted (its clock jumps back).  In the
ideal profile: the faults are the graph's, not the plant's, and the ideal simulator keeps
the real-time factor on two cores (the robot profile's loop over DDS is test_closed_loop's).
"""

import math
import os
import re
import signal
import time

from amphibious_planner.core.parameters import load_params_file
from amphibious_planner.resources import config_path
from diagnostic_msgs.msg import DiagnosticStatus
from loop_harness import (LIMIT_KEYS, loop_context, Recorder, run_until, SHORT_CROSSING,
                          within)
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

GOAL = (12.0, 4.0, -1.5)


@pytest.fixture
def loop(tmp_path):
    yield from loop_context(tmp_path, profile='ideal')


def finite_and_within(rec, t_from=-math.inf, lag=1.0):
    """
    Every command after ``t_from`` is finite and inside a limit set the server had active.

    The planner hears of a new set one parameter event after the recorder does, so a
    command may still follow a set the server left up to ``lag`` s (sim) before; a server
    that restarts starts from its configured sets (the recorder may miss those events).
    """
    values = load_params_file(config_path('dynamics.yaml'))
    configured = [{k: values[f'{m}.{k}'] for k in LIMIT_KEYS} for m in ('land', 'water')]
    n = 0
    for (t, c, lim, medium, _) in rec.cmds:
        if t < t_from:
            continue
        v = [c.linear.x, c.linear.y, c.linear.z, c.angular.x, c.angular.y, c.angular.z]
        assert all(math.isfinite(x) for x in v), v
        if len(lim) == len(LIMIT_KEYS):
            recent = [lm for (t_l, lm) in rec.limits
                      if t - lag <= t_l <= t and len(lm) == len(LIMIT_KEYS)]
            assert any(within(c, s, medium) for s in [lim] + recent + configured), (t, c, lim)
        n += 1
    return n


def test_noisy_spiking_pressure_no_chatter_then_sensor_loss_keeps_medium(loop):
    ros, start = loop
    # the graph and the detector are under test, not the route: the one-minute crossing
    procs = start(world=SHORT_CROSSING, fish_args=['-p', 'pressure_noise_std:=300.0',
                                                   '-p', 'pressure_spike_probability:=0.05',
                                                   '-p', 'pressure_spike_pa:=50000.0'])
    rec = Recorder(ros, '', (5.0, 0.5, -0.6))
    assert run_until(ros, rec, procs, lambda: 'goal_reached' in rec.statuses, 150), \
        (rec.statuses[-5:], procs.tail('environment_detector'))
    assert [m for m in rec.media if m != 'unknown'] == ['land', 'water'], rec.media
    assert rec.truth['collisions'] == '0'
    assert finite_and_within(rec) > 150
    # the sensor goes silent: the medium is kept, the detector warns
    client = AsyncParameterClient(rec.node, 'fish_sim')
    assert client.wait_for_services(timeout_sec=10.0)
    fut = client.set_parameters([Parameter('publish_pressure', Parameter.Type.BOOL, False)])
    assert ros.spin_until(fut.done, timeout=5.0)
    n_media = len(rec.media)
    assert ros.spin_until(lambda: rec.diag.get('medium', (0, b'\x00'))[1] ==
                          DiagnosticStatus.WARN, timeout=10.0)
    assert 'pressure stale' in rec.diag['medium'][2] and 'keeping water' in rec.diag['medium'][2]
    ros.spin_for(1.0)
    assert len(rec.media) == n_media
    assert 'pressure stale' in procs.tail('environment_detector', 200)


def test_planner_and_dynamics_server_restarts(loop):
    ros, start = loop
    procs = start()
    rec = Recorder(ros, '', GOAL)
    assert run_until(ros, rec, procs, lambda: rec.statuses[-3:] == ['tracking'] * 3 and
                     rec.now() > 10.0, 90)
    # planner stopped (SIGTERM, as a supervisor would) and started again: it picks up the
    # latched medium and the server's active limits and goes on (the recorder re-sends the
    # goal on no_goal)
    assert run_until(ros, rec, procs, lambda: rec.cmds[-1][1].linear.x > 0.0, 30)  # moving
    procs.kill('planner', signal.SIGTERM)
    ros.spin_for(0.5)
    last = rec.cmds[-1][1]          # its last word: a zero Twist
    assert (last.linear.x, last.linear.z, last.angular.z) == (0.0, 0.0, 0.0), last
    n_status, n_media = len(rec.statuses), len(rec.media)
    procs.restart('planner')
    assert run_until(ros, rec, procs, lambda: rec.statuses[n_status:][-3:] == ['tracking'] * 3,
                     60), procs.tail('planner')
    n_media_back = len(rec.media)   # (the fish may reach the water later on)
    t_back = rec.now()
    assert run_until(ros, rec, procs, lambda: any(
        t > t_back and c.linear.x > 0.0 for (t, c, _, _, _) in rec.cmds), 30)
    assert n_media_back == n_media  # tracking again, and nobody re-sent the medium: latched
    assert 'no_dynamic_limits' in rec.statuses[n_status:] or \
        rec.statuses[n_status:].count('tracking') > 0

    # dynamics server killed: the planner keeps its last limits and warns
    procs.kill('dynamics_server', signal.SIGKILL)
    t_kill = rec.now()
    assert run_until(ros, rec, procs, lambda: 'keeping the last limits' in
                     procs.tail('planner', 50), 40, may_be_down=('dynamics_server',)), \
        procs.tail('planner')
    moving = [c for (t, c, _, _, _) in rec.cmds if t > t_kill and c.linear.x > 0.0]
    assert moving and all(c.linear.x <= 0.13 + 1e-9 for c in moving)
    # the server returns: the planner follows it again (slower sets are obeyed)
    procs.restart('dynamics_server')
    client = AsyncParameterClient(rec.node, 'dynamics_server')
    assert client.wait_for_services(timeout_sec=20.0)
    # a service that has just been discovered can still miss the first request (the reply
    # reader is not matched yet): ask again, as a user would
    for _ in range(4):
        fut = client.set_parameters([Parameter(f'{m}.max_speed', Parameter.Type.DOUBLE, 0.06)
                                     for m in ('land', 'water')])
        if ros.spin_until(fut.done, timeout=5.0):
            break
    assert fut.done() and all(r.successful for r in fut.result().results)
    assert ros.spin_until(lambda: rec.active.get('max_speed', 1.0) <= 0.06 + 1e-9,
                          timeout=20.0)
    t_slow = rec.now()
    ros.spin_for(8.0)
    # The planner reads the set by its event or by its next 1 Hz poll (the bound is
    # test_nodes.py::test_a_limit_event_the_planner_missed_is_read_at_its_next_poll); after
    # the SIGKILL, Fast DDS may take seconds to connect the new server to the planner.
    late = [t for (t, c, _, _, _) in rec.cmds if t > t_slow and c.linear.x > 0.06 + 1e-9]
    obeyed = max(late, default=t_slow)
    assert obeyed - t_slow <= 5.0, \
        ([(round(t, 2), c.linear.x) for (t, c, _, _, _) in rec.cmds if t > t_slow - 1.0][:60],
         round(t_slow, 2), procs.tail('planner', 40), procs.tail('dynamics_server', 20))
    after = [c for (t, c, _, _, _) in rec.cmds if t > obeyed]
    assert any(c.linear.x > 0.0 for c in after)         # obeying it, and driving on

    # planner killed (SIGKILL: no DDS goodbye).  The restarted planner gets the latched
    # medium, the limits, a goal and data, and tracks.  (What it cannot help: Fast DDS may
    # stop delivering a topic of a subscriber that died this way to every other
    # subscriber, eProsima/Fast-DDS#5469: the clouds, and once in a loaded full-suite run
    # the clock; the planner then stands on obstacles_stale or no_clock, which the test
    # allows if it never drove meanwhile.  docs/design.md, "Known limits".)
    procs.kill('planner', signal.SIGKILL)
    # what the killed planner sent before it died and the recorder has not taken yet
    # (a loaded host) is not the restarted one's
    ros.spin_for(1.0)
    n_status = len(rec.statuses)
    n_cmd_wall = len(rec.cmd_wall)
    procs.restart('planner')
    tracked = run_until(ros, rec, procs, lambda: 'tracking' in rec.statuses[n_status:], 60)
    if not tracked:
        since = rec.statuses[n_status:]
        starved = 'obstacles_stale' in since or 'no_clock' in procs.tail('planner', 20)
        safe = set(since) <= {'no_clock', 'clock_stalled', 'obstacles_stale', 'odometry_stale',
                              'no_goal', 'no_dynamic_limits', 'medium_unknown'}
        still = all(c.linear.x == 0.0 and c.angular.z == 0.0 and c.linear.z == 0.0
                    for _, c, _ in rec.cmd_wall[n_cmd_wall:])
        assert starved and safe and still, procs.tail('planner')
    ros.spin_for(3.0)
    # (a planner starting up may stall its own executor past odom_timeout of wall time:
    # odometry_stale or clock_stalled then, safe stops judged on the steady clock)
    assert set(rec.statuses[n_status:]) <= {'no_goal', 'no_dynamic_limits', 'medium_unknown',
                                            'no_clock', 'no_odometry', 'odometry_stale',
                                            'clock_stalled', 'obstacles_stale', 'tracking',
                                            'escaping_local_minimum', 'goal_reached'}, \
        rec.statuses[n_status:]
    assert rec.truth['collisions'] == '0'
    assert finite_and_within(rec) > 100


def _first_stop_logged(log: str, after: float):
    """System time of the planner's first ``status: clock_stalled|odometry_stale`` after."""
    for m in re.finditer(r'\[(\d+\.\d+)\] \[[^\]]*planner\]: status: '
                         r'(clock_stalled|odometry_stale)', log):
        if float(m.group(1)) > after:
            return float(m.group(1))
    return None


def test_a_stopped_simulator_stops_the_robot_on_the_wall_clock_and_it_resumes(loop):
    # SIGSTOP freezes fish_sim: no /clock, no odometry, no clouds. The planner's ROS timers
    # run on /clock and stand still; its steady-clock watchdog must stop the robot.
    ros, start = loop
    procs = start(world=SHORT_CROSSING)
    rec = Recorder(ros, '', (5.0, 0.5, -0.6))
    assert run_until(ros, rec, procs, lambda: rec.now() > 8.0 and rec.cmds and
                     rec.cmds[-1][1].linear.x > 0.0, 60), rec.statuses[-5:]
    sim = procs.procs['fish_sim']
    os.killpg(sim.pid, signal.SIGSTOP)
    stopped, stopped_system = time.monotonic(), time.time()
    try:
        ros.spin_for(3.0)
    finally:
        os.killpg(sim.pid, signal.SIGCONT)
    zero = [t for t, c, _ in rec.cmd_wall if t > stopped and c.linear.x == 0.0 and
            c.angular.z == 0.0 and c.linear.z == 0.0]
    assert zero, rec.statuses[-5:]
    # The planner's own latency, from the system-clock stamp of its log line (it logs the
    # stop right after publishing the zero Twist): the bound is the planner's, not the
    # delivery to this recorder, which a loaded host may hold back a second.
    said = _first_stop_logged(procs.tail('planner', 400), stopped_system)
    bound = 0.25 + 0.1                                  # odom_timeout + one period
    assert said is not None and said - stopped_system <= bound + 0.1, \
        (said and said - stopped_system, zero[0] - stopped, procs.tail('planner'))
    assert any(t > stopped and s == 'clock_stalled' for t, s in rec.status_wall)
    moving = [t for t, c, _ in rec.cmd_wall if zero[0] < t < stopped + 3.0 and
              (c.linear.x != 0.0 or c.angular.z != 0.0)]
    assert not moving                                   # nothing planned on stale inputs
    assert run_until(ros, rec, procs, lambda: 'goal_reached' in rec.statuses, 90), \
        (rec.statuses[-5:], procs.tail('planner'))
    assert rec.truth.get('collisions') == '0'


def test_simulator_restart_clock_jumps_back(loop):
    ros, start = loop
    procs = start()
    rec = Recorder(ros, '', GOAL)
    assert run_until(ros, rec, procs, lambda: rec.now() > 20.0 and
                     rec.statuses[-1:] == ['tracking'], 90)
    procs.kill('fish_sim', signal.SIGINT)
    procs.restart('fish_sim')
    # sim time starts again from zero
    assert ros.spin_until(lambda: 0.0 < rec.now() < 15.0, timeout=30.0)
    t0 = rec.now()
    n_before = len(rec.cmds)
    assert run_until(ros, rec, procs, lambda: any(
        t > t0 and t < 15.0 and c.linear.x > 0.0 for (t, c, _, _, _) in rec.cmds[n_before:]),
        60), (rec.statuses[-10:], procs.tail('planner'))
    assert 'clock_jumped_back' in rec.statuses
    assert all(c is None for c in procs.alive().values())
    assert finite_and_within(rec) > 50
    for name in ('planner', 'dynamics_server', 'environment_detector'):
        assert 'Traceback' not in procs.tail(name, 400), procs.tail(name)


def test_goal_inside_an_obstacle_is_reported_unreachable_and_the_robot_stops(loop):
    ros, start = loop
    procs = start()
    rec = Recorder(ros, '', (2.2, 0.2, 0.0))          # the centre of the demo's first cylinder
    assert run_until(ros, rec, procs, lambda: 'goal_unreachable' in rec.statuses, 60), \
        (rec.statuses[-5:], procs.tail('planner'))
    t_un = rec.now()
    assert t_un < 30.0                                  # bounded: 5 s once it is seen
    ros.spin_for(2.0)
    after = [c for (t, c, _, _, s) in rec.cmds if t > t_un + 0.2]
    assert after and all(c.linear.x == 0.0 and c.angular.z == 0.0 for c in after)
    assert rec.statuses[-1] == 'goal_unreachable'       # latched, no oscillation
    assert rec.diag['planner'][1] == DiagnosticStatus.WARN
    assert rec.truth['collisions'] == '0'
