"""
Closed loop over DDS: the four installed executables as separate processes, sim time.

A recorder node in the test process (its own Context, same private domain) sends the goal
and records cmd_vel, medium, the dynamics server's active limits (parameter events), the
planner status and the simulator's ground truth.
"""

import json
import math
import os
import signal
import subprocess

from diagnostic_msgs.msg import DiagnosticStatus
from loop_harness import (LIMIT_KEYS, loop_context, Recorder, RTF, run_until,
                          SHORT_CROSSING, within)
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from ros_harness import executable, fresh_domain, ros_env


@pytest.fixture
def loop(tmp_path):
    yield from loop_context(tmp_path)


def test_demo_world_closed_loop(loop):
    ros, start = loop
    procs = start()
    rec = Recorder(ros, '', (12.0, 4.0, -1.5))
    reached = run_until(ros, rec, procs, lambda: 'goal_reached' in rec.statuses, 150)
    assert reached, (rec.statuses[-5:], rec.truth, procs.tail('planner'))
    ros.spin_for(1.5)                                   # collect what follows the goal

    media = [m for m in rec.media if m != 'unknown']
    assert media == ['land', 'water'], rec.media
    assert rec.truth['collisions'] == '0' and rec.truth['plant'] == 'mujoco'
    assert len(rec.cmds) > 500
    blend_cmds = 0
    for i, (t, cmd, lim, medium, status) in enumerate(rec.cmds):
        values = [cmd.linear.x, cmd.linear.y, cmd.linear.z, cmd.angular.x, cmd.angular.y,
                  cmd.angular.z]
        assert all(math.isfinite(v) for v in values)
        assert cmd.linear.y == cmd.angular.x == cmd.angular.y == 0.0
        if len(lim) < len(LIMIT_KEYS):
            continue
        # The planner may act on the set just before the one the recorder saw last.
        prev = [lm for (tl, lm) in rec.limits if tl <= t and len(lm) == len(LIMIT_KEYS)]
        candidates = [lim] + prev[-3:]
        assert any(within(cmd, c, medium) for c in candidates), (t, cmd, lim, medium)
        blend_cmds += 0.13 < lim['max_speed'] < 0.23
    assert blend_cmds > 0                                # some commands during the blend
    # status and cmd_vel are two topics: DDS does not order one against the other, so the
    # last moving command may arrive just after the status that says the goal is reached
    t_reached = min(t for (t, _, _, _, s) in rec.cmds if s == 'goal_reached')
    after = [c for (t, c, _, _, s) in rec.cmds if s == 'goal_reached' and t > t_reached + 0.3]
    assert after and all(c.linear.x == 0.0 and c.angular.z == 0.0 and c.linear.z == 0.0
                         for c in after)


def test_odometry_and_obstacle_loss_stop_the_robot_and_it_resumes(loop):
    ros, start = loop
    # 2x real time: the latency is judged in simulated time, and on a loaded 2-core machine
    # a planner cycle can lag the simulator by tens of milliseconds at 4x
    procs = start(rtf=2.0)
    rec = Recorder(ros, '', (12.0, 4.0, -1.5))
    assert run_until(ros, rec, procs, lambda: rec.statuses[-3:] == ['tracking'] * 3 and
                     rec.now() > 15.0, 90), \
        (rec.statuses[-5:], rec.now(), len(rec.odom_t), len(rec.cmds), procs.tail('planner'))
    client = AsyncParameterClient(rec.node, 'fish_sim')
    assert client.wait_for_services(timeout_sec=10.0)
    fut = client.set_parameters([Parameter('publish_odom', Parameter.Type.BOOL, False)])
    assert ros.spin_until(fut.done, timeout=5.0)
    n_odom = len(rec.odom_t)
    assert ros.spin_until(lambda: len(rec.odom_t) == n_odom, timeout=2.0)
    ros.spin_for(0.5)
    t_last = rec.odom_t[-1]
    assert ros.spin_until(lambda: rec.now() > t_last + 2.0, timeout=10.0)
    # planner: odom_timeout 0.25 s at 10 Hz -> zero within 0.25 s + one 0.1 s period,
    # + 0.6 s simulated for the host: at 2x, 0.3 s of wall time for the planner's cycle and
    # this recorder's reception on a loaded 2-core machine (seen: 0.51 s simulated there)
    bound = 0.25 + 0.1 + 0.6
    stopped = [t for (t, c, _, _, s) in rec.cmds
               if t > t_last and s == 'odometry_stale' and c.linear.x == 0.0]
    assert stopped and stopped[0] - t_last <= bound, (stopped[:3], t_last)
    moving_after = [c for (t, c, _, _, _) in rec.cmds if t > t_last + bound]
    assert moving_after and all(c.linear.x == 0.0 and c.angular.z == 0.0
                                for c in moving_after)
    fut = client.set_parameters([Parameter('publish_odom', Parameter.Type.BOOL, True)])
    assert ros.spin_until(fut.done, timeout=5.0)
    t_back = rec.now()
    assert ros.spin_until(lambda: any(t > t_back and c.linear.x > 0.0
                                      for (t, c, _, _, _) in rec.cmds), timeout=20.0)

    # the obstacle stream stops while obstacles are expected: stop, never drive blind
    fut = client.set_parameters([Parameter('publish_obstacles', Parameter.Type.BOOL, False)])
    assert ros.spin_until(fut.done, timeout=5.0)
    t_off = rec.now()
    assert ros.spin_until(lambda: rec.statuses[-1:] == ['obstacles_stale'], timeout=10.0)
    # obstacle_timeout 1.0 s after the last cloud (<= 0.1 s before t_off), one period more
    ros.spin_for(1.0)
    late = [c for (t, c, _, _, _) in rec.cmds if t > t_off + 1.0 + 0.1 + 0.15]
    assert late and all(c.linear.x == 0.0 and c.angular.z == 0.0 for c in late)
    assert rec.diag['planner'][1:3] == (DiagnosticStatus.WARN, 'obstacles_stale')
    fut = client.set_parameters([Parameter('publish_obstacles', Parameter.Type.BOOL, True)])
    assert ros.spin_until(fut.done, timeout=5.0)
    t_back = rec.now()
    assert ros.spin_until(lambda: any(t > t_back and c.linear.x > 0.0
                                      for (t, c, _, _, _) in rec.cmds), timeout=20.0)


def test_two_namespaced_robots_in_one_domain_both_reach_their_goals(tmp_path):
    # two bring-ups side by side in one domain: each keeps its simulated clock in its
    # namespace (/fish1/clock, /fish2/clock), so neither sees the other's clock jump back;
    # the names are what this checks: the ideal profile (the robot one is the demo's test)
    env = ros_env(fresh_domain())
    world = SHORT_CROSSING
    procs = {ns: subprocess.Popen([executable('bringup'), '--namespace', ns, '--until-goal',
                                   '--world', str(world),
                                   '--profile', 'ideal', '--real-time-factor', str(RTF),
                                   '--timeout', '200', '--json'],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  env=env) for ns in ('fish1', 'fish2')}
    outs = {ns: p.communicate(timeout=300) for ns, p in procs.items()}
    for ns, (out, err) in outs.items():
        # a string, not a tuple: pytest cuts a tuple's repr to a line and the stacks a
        # slow stop prints (entry.SLOW_STOP_S) are what says where a child hung
        lines = out.strip().splitlines()
        summary = json.loads(lines[-1]) if lines else {}
        assert procs[ns].returncode == 0, \
            f'{ns}: exit {procs[ns].returncode}, children {summary.get("exit_codes")}, ' \
            f'{summary.get("status")}\n{err[-8000:]}'
        assert summary['reached'] and not summary['collided'], (ns, summary)
        assert summary['medium_switches'] == 1 and summary['contacts'] == 0
        assert summary['profile'] == 'ideal' and summary['goal_error_m'] <= 0.2
        assert set(summary['exit_codes'].values()) == {0}
        # the ground truth came over the absolute /diagnostics, kept for this namespace
        assert summary['min_clearance_m'] is not None and summary['min_clearance_m'] > 0.0
        assert summary['path_length_m'] > 4.0             # it moved the whole way
        # the nodes really were under the namespace (rclpy names their loggers ns.node),
        # and no node saw a clock jump back
        for node in ('planner', 'fish_sim', 'environment_detector'):
            assert f'[{ns}.{node}]' in err, node
        assert 'clock_jumped_back' not in err and 'jumped back' not in err, err[-2000:]


def test_no_sim_bringup_drives_a_robot_fed_by_its_own_stack_and_restarts_a_dead_node(
        tmp_path):
    # bringup --no-sim on the wall clock; this test is the robot's sensor stack: odometry,
    # an empty scan, atmospheric pressure and a goal 2 m ahead; the planner must drive
    import time

    from geometry_msgs.msg import PoseStamped, Twist
    from nav_msgs.msg import Odometry
    import rclpy
    from ros_harness import InProcess
    from sensor_msgs.msg import FluidPressure, LaserScan
    domain = fresh_domain()
    env = ros_env(domain)
    proc = subprocess.Popen([executable('bringup'), '--no-sim', '--json', '--timeout', '60'],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=env)
    ros = InProcess(domain, use_sim_time=False)
    try:
        node = ros.add(rclpy.create_node('stack', context=ros.context))
        odom = node.create_publisher(Odometry, 'odom', 10)
        scan = node.create_publisher(LaserScan, 'scan', 10)
        pressure = node.create_publisher(FluidPressure, 'pressure', 10)
        goal = node.create_publisher(PoseStamped, 'goal_pose', 10)
        forward = []
        node.create_subscription(Twist, 'cmd_vel', lambda m: forward.append(m.linear.x), 10)

        def feed():
            stamp = node.get_clock().now().to_msg()
            o = Odometry()
            o.header.stamp, o.header.frame_id, o.child_frame_id = stamp, 'odom', 'base_link'
            o.pose.pose.orientation.w = 1.0
            odom.publish(o)
            s = LaserScan()
            s.header.stamp, s.header.frame_id = stamp, 'base_link'
            s.angle_min, s.angle_max, s.angle_increment = -1.5, 1.5, 0.01
            s.range_min, s.range_max = 0.1, 10.0
            s.ranges = [math.inf] * 301
            scan.publish(s)
            p = FluidPressure()
            p.header.stamp, p.fluid_pressure = stamp, 101325.0
            pressure.publish(p)
            g = PoseStamped()
            g.header.stamp, g.header.frame_id = stamp, 'odom'
            g.pose.position.x, g.pose.orientation.w = 2.0, 1.0
            goal.publish(g)
        node.create_timer(0.05, feed)
        # checked after bringup has stopped, with what its nodes logged
        driving = ros.spin_until(lambda: any(v > 0.0 for v in forward), timeout=40.0)
        running = proc.poll()
        if driving:
            # a node that dies is restarted, and the robot drives on meanwhile (the planner
            # keeps the last limits while the server is away)
            server = child_pid(proc.pid, 'dynamics_server')
            os.kill(server, signal.SIGKILL)
            assert ros.spin_until(lambda: child_pid(proc.pid, 'dynamics_server') not in
                                  (None, server), timeout=15.0), proc.poll()
            n = len(forward)
            assert ros.spin_until(lambda: len(forward) > n + 10 and forward[-1] > 0.0,
                                  timeout=15.0)
            ros.spin_for(2.5)   # bringup's monitor sees a status (one a second at least)
    finally:
        ros.close()
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert driving, (f'no forward command in 40 s: {len(forward)} commands, the last '
                     f'{forward[-5:]}; bringup then {running}; its log:\n{err[-8000:]}')
    assert proc.returncode == 0, err[-3000:]
    summary = json.loads(out.strip().splitlines()[-1])
    assert set(summary['exit_codes']) == {'environment_detector', 'dynamics_server',
                                          'planner'}
    assert summary['reached'] is None and summary['profile'] is None
    assert summary['planner_status'] in ('tracking', 'odometry_stale', 'obstacles_stale'), summary
    assert summary['odometry_messages'] > 0 and summary['stopped_because'] == 'SIGINT'
    assert [(r['node'], r['exit_code']) for r in summary['restarts']] == \
        [('dynamics_server', -signal.SIGKILL)]
    bad = subprocess.run([executable('bringup'), '--no-sim', '--world', 'amphibious_demo'],
                         capture_output=True, text=True, env=env, timeout=60)
    assert bad.returncode == 2 and 'not with --no-sim' in bad.stderr


def child_pid(parent: int, name: str):
    """Return the pid of ``parent``'s child running node ``name``, or None."""
    for entry in os.listdir('/proc'):
        if not entry.isdigit():
            continue
        try:
            with open(f'/proc/{entry}/stat') as f:
                ppid = int(f.read().rsplit(')', 1)[1].split()[1])
            with open(f'/proc/{entry}/cmdline', 'rb') as f:
                cmd = f.read().split(b'\0')
        except OSError:
            continue                # gone meanwhile
        if ppid == parent and f'amphibious_planner.nodes.{name}'.encode() in cmd:
            return int(entry)
    return None
