"""
``planner``: odometry + obstacles + goal + medium + active limits -> ``cmd_vel``.

Subscriptions cache (with their receive time); a cycle reads a parameter snapshot, checks
that every input is fresh, runs
:meth:`amphibious_planner.core.hybrid.HybridPlanner.plan` and publishes ``cmd_vel``
(geometry_msgs/Twist, body frame), ``planner/plan`` (chosen rollout), ``planner/markers``,
``planner/status`` and ``diagnostics``; the work the planner can put off (the periodic
wavefront replan, :meth:`~amphibious_planner.core.hybrid.HybridPlanner.finish_cycle`)
runs after the command is out, and so does building the obstacle set of newly arrived
points (``HybridPlanner.prepare_obstacles``, from a guard condition's callback).  By
default each odometry message runs a cycle (latency = compute time) and a watchdog timer,
restarted by each of those cycles, runs the cycle when odometry has not come for 1.5
control periods (and every period after), so that stale odometry still stops the
robot; with ``cycle_on_odometry:=false`` a timer at ``control_rate`` runs every cycle.
Any stop reason (no goal, medium unknown, stale odometry or obstacles, no limits yet, goal
reached, an exception in the cycle) publishes a zero Twist and says why.

A second watchdog runs on the steady clock, so that it fires whatever the node clock does
(with ``use_sim_time`` it is ``/clock``, which stops with a stalled simulator): within
``odom_timeout`` plus one period of wall time after the last odometry or the last advance
of the node clock it publishes a zero Twist with ``odometry_stale`` or ``clock_stalled``,
and every cycle judges the inputs' ages on the steady clock as well, so no command is
planned on inputs older than their timeouts by either clock.  A step back of the node clock
of up to one period is tolerated; a larger one starts afresh (``clock_jumped_back``).

The active limits come from the dynamics server's ``active.*`` parameters: read once the
server answers, then followed through ``/parameter_events``.  If the server disappears the
last limits are kept (with a WARN); when it returns, it is followed again.
"""

from dataclasses import replace
import math
import time
import traceback
from typing import Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry, Path
import numpy as np
from rcl_interfaces.msg import ParameterEvent, SetParametersResult
from rcl_interfaces.srv import GetParameters
from rclpy.clock import Clock, ClockType
from rclpy.duration import Duration
from rclpy.node import Node
from rclpy.qos import qos_profile_parameter_events
from sensor_msgs.msg import LaserScan, PointCloud2
from std_msgs.msg import String
from visualization_msgs.msg import MarkerArray

try:                            # on a robot with apt-installed ROS; not on PyPI
    import tf2_ros
except ImportError:             # pragma: no cover - depends on the installation
    tf2_ros = None

from . import diagnostics, qos
from .conversions import (cloud_to_points, command_to_twist, goal_to_array,
                          odom_to_state, Rejected, rollout_to_path, scan_to_points)
from .cycle_pacing import coarse_window, CycleCredit, OverrunGuard
from .entry import run
from .markers import plan_markers
from .planner_inputs import Cached, LimitsFollower, ObstacleInputs
from .ros_parameters import declare, snapshot, strings
from ..core.config import planner_config, planner_problems
from ..core.dynamic_window import RobotState
from ..core.dynamics import DynamicLimits
from ..core.frames import parse_sensor_transforms, quaternion_matrix, Transform
from ..core.free_space import scan_free_ends
from ..core.hybrid import (clamp_command, DRIVING, GOAL_REACHED, HybridPlanner, PlanResult,
                           UNREACHABLE)
from ..core.jit import compile_kernels, COMPILED
from ..core.parameters import (PLANNER_NODE_SPECS, PLANNER_SPECS, resolve,
                               SAFETY_CRITICAL)
from ..core.sensor_points import SensorFrames

#: How long the last zero Twist waits for its reliable subscribers' acknowledgement, s.
STOP_ACK_S = 0.5
#: A step back of the node clock of at most this many control periods is tolerated.
CLOCK_STEP_BACK = 1.0

NODE_SPECS = PLANNER_SPECS + PLANNER_NODE_SPECS
_PLANNER = {s.name for s in PLANNER_SPECS}


class _TfMounts:
    """
    Sensor mounts looked up with tf2, when it can be imported (an apt-installed ROS).

    A frame not in ``sensor_transforms`` is looked up once (base_frame <- frame, latest) and
    from then on used as a mount: sensors are fixed to the body.
    """

    def __init__(self, node: Node):
        self._node = node
        self._buffer = tf2_ros.Buffer()
        self._listener = tf2_ros.TransformListener(self._buffer, node, spin_thread=False)

    def goal_to_odom(self, goal: np.ndarray, frame: str, stamp) -> Optional[np.ndarray]:
        """Return a goal position in ``frame`` moved to the odometry frame, or None."""
        from rclpy.time import Time
        node = self._node
        try:
            tf = self._buffer.lookup_transform(node.get_parameter('odom_frame').value, frame,
                                               Time.from_msg(stamp))
        except Exception:  # noqa: B902 - tf2's lookup errors: the goal is rejected
            return None
        q, t = tf.transform.rotation, tf.transform.translation
        return quaternion_matrix(q.x, q.y, q.z, q.w) @ goal + np.array([t.x, t.y, t.z])

    def learn(self, frame: str) -> bool:
        """Add ``frame`` to the node's mounts if tf2 knows it; return whether it did."""
        from rclpy.time import Time
        node = self._node
        try:
            tf = self._buffer.lookup_transform(node._frames.base, frame, Time())
        except Exception:  # noqa: B902 - tf2's lookup errors: the frame stays unknown
            return False
        q, t = tf.transform.rotation, tf.transform.translation
        mount = Transform(quaternion_matrix(q.x, q.y, q.z, q.w), np.array([t.x, t.y, t.z]))
        node._frames.mounts[frame] = mount
        node.get_logger().info(f'sensor frame {frame!r} from tf2')
        return True


class Planner(Node):
    """Thin wrapper around :class:`HybridPlanner`."""

    def __init__(self, **kwargs):
        super().__init__('planner', **kwargs)
        self._init_parameters()
        self._init_state()
        self._init_topics()
        self._init_server_link()
        self._init_timers()

    def _init_parameters(self) -> None:
        """Declare the parameters; build the planner and the sensor frames from them."""
        self._latest_t: Optional[float] = None     # the latest node-clock time seen, s
        declare(self, NODE_SPECS)
        values = snapshot(self, PLANNER_SPECS)
        problem = planner_problems(planner_config(values))
        if problem:
            raise SystemExit(f'planner: invalid parameters: {problem}')
        self._config = planner_config(values)
        try:
            mounts = parse_sensor_transforms(strings(self, 'sensor_transforms'))
        except ValueError as e:
            raise SystemExit(f'planner: invalid parameters: {e}')
        # every parameter is valid by now (a bad one is the one line above, nothing else)
        seconds = compile_kernels()
        self.get_logger().info(
            f'compiled kernels ready in {seconds:.1f} s' if COMPILED else
            'numba is not installed: the compiled kernels run as numpy (slower)')
        self._planner = HybridPlanner(self._config)
        self._frames = SensorFrames(self.get_parameter('odom_frame').value,
                                    self.get_parameter('base_frame').value, mounts)
        self._tf = _TfMounts(self) if tf2_ros is not None else None
        self._frame_rejected = (None, 0.0)     # the last obstacle frame with no transform
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)

    def _init_state(self) -> None:
        """Set up the cached inputs, counters and status."""
        self._odom = Cached()
        self._inputs = ObstacleInputs()
        self._cloud, self._scan = self._inputs.cloud, self._inputs.scan
        self._medium = 'unknown'
        self._limits_follower = LimitsFollower()
        self._last_cycle_t: Optional[float] = None
        self._last_odom_cycle_t: Optional[float] = None
        self.rejected = {'odom': 0, 'obstacles': 0, 'scan': 0, 'goal': 0, 'medium': 0,
                         'limits': 0}
        self.errors = 0
        self._cmd_writers = 1           # publishers on cmd_vel, this node's included
        self.cycles = 0
        self._cycle_ms = 0.0
        self._status = 'starting'
        self._last_status_pub = None
        self._result: Optional[PlanResult] = None
        # The obstacle set is built off the cycle: new points trigger a guard condition,
        # whose callback runs after any odometry that is already waiting.
        self._prepare_gc = self.create_guard_condition(self._prepare_obstacles)

    def _init_topics(self) -> None:
        """Create the publishers and subscriptions."""
        self._cmd = self.create_publisher(Twist, 'cmd_vel', qos.COMMAND)
        self._plan = self.create_publisher(Path, 'planner/plan', 10)
        self._markers = self.create_publisher(MarkerArray, 'planner/markers', 10)
        self._status_pub = self.create_publisher(String, 'planner/status', 10)
        self._diag = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self.create_subscription(Odometry, 'odom', self._on_odom, qos.SENSOR)
        self.create_subscription(PointCloud2, 'obstacles', self._on_cloud, qos.SENSOR)
        self.create_subscription(LaserScan, 'scan', self._on_scan, qos.SENSOR)
        self.create_subscription(PoseStamped, 'goal_pose', self._on_goal, 10)
        self.create_subscription(String, 'medium', self._on_medium, qos.LATCHED)

    def _init_server_link(self) -> None:
        """Create the dynamics server's get_parameters client; follow its parameter events."""
        server = self.get_parameter('dynamics_server').value
        ns = self.get_namespace().rstrip('/')
        self._server = server if server.startswith('/') else f'{ns}/{server}'
        # one client of the server's get_parameters (AsyncParameterClient would add five
        # more entities that every executor wait of the cycle walks through)
        self._params_client = self.create_client(GetParameters,
                                                 f'{self._server}/get_parameters')
        self._pending = None
        self._pending_since = 0.0
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_param_event,
                                 qos_profile_parameter_events)

    def _init_timers(self) -> None:
        """Create the cycle watchdog, the steady-clock safety watchdog and the 1 Hz timers."""
        self._period = 1.0 / self.get_parameter('control_rate').value
        self._on_odometry = bool(self.get_parameter('cycle_on_odometry').value)
        self._odom_gate = CycleCredit(self._period)
        self._overruns = OverrunGuard(self._period)
        # With odometry driving the cycles the timer is a watchdog: restarted by every
        # odometry cycle, it fires 1.5 periods after the last one and then every period
        # until odometry is back (an executor wake-up at the control rate only delayed the
        # odometry that came just after it).
        self._watch_wait_ns = int(round(1.5 * self._period * 1e9))
        self._watch_period_ns = int(round(self._period * 1e9))
        self._watch_late = False
        self._watchdog = self.create_timer(
            1.5 * self._period if self._on_odometry else self._period, self._on_timer)
        # The safety watchdog runs on the steady clock, so a stalled or jumping ROS clock
        # (a stopped simulator) cannot silence it; it also judges every input's age.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._clock_seen: Optional[int] = None
        self._clock_started = False         # the node clock has been seen to advance
        self._clock_moved = time.monotonic()
        self._last_publish = -math.inf      # steady time of the last cmd_vel
        self.create_timer(self._period, self._on_safety, clock=steady)
        self.create_timer(1.0, self._on_diagnostics, clock=steady)
        self.create_timer(1.0, self._poll_server)

    # ------------------------------------------------------------------ helpers
    @property
    def _limits(self) -> Optional[DynamicLimits]:
        """Return the active limits, None before the dynamics server has given a full set."""
        return self._limits_follower.limits

    @property
    def overruns(self) -> int:
        """Return how many cycles took longer than the control period."""
        return self._overruns.overruns

    @property
    def degraded(self) -> bool:
        """Tell whether the planner works on a coarser window for lack of time."""
        return self._overruns.degraded

    def _now(self) -> float:
        """
        Return the node clock's time, s, held still through a small step back.

        A step back of at most one control period (``CLOCK_STEP_BACK`` of it; clocks of
        two simulators, a sloppy time source) leaves the time where it was, so nothing is
        forgotten; a larger one is a new clock, and the next cycle starts afresh
        (``clock_jumped_back``).
        """
        t = self.get_clock().now().nanoseconds * 1e-9
        latest = self._latest_t
        if latest is not None and latest - CLOCK_STEP_BACK * self._period <= t < latest:
            return latest
        self._latest_t = t
        return t

    def _reject(self, kind: str, why: str) -> None:
        self.rejected[kind] += 1
        self.get_logger().warning(f'rejected {kind}: {why}', throttle_duration_sec=1.0)

    def _reject_goal(self, why: str) -> None:
        """Reject a goal: counted, logged and said once on planner/status."""
        self._reject('goal', why)
        self._status_pub.publish(String(data=f'goal_rejected: {why}'))

    def _in_odom_frame(self, kind: str, frame: str) -> bool:
        odom = self.get_parameter('odom_frame').value
        if frame == odom:
            return True
        self._reject(kind, f'frame {frame!r} is not the odometry frame {odom!r}')
        return False

    # ------------------------------------------------------------------ parameters
    def _validate(self, params) -> SetParametersResult:
        locked = [p.name for p in params if p.name in SAFETY_CRITICAL]
        if locked and not self.get_parameter('allow_unsafe_runtime_changes').value:
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(locked)}: safety-critical, fixed at start-up (start the planner '
                'with allow_unsafe_runtime_changes:=true to change it at run time)'))
        for p in params:
            if p.name == 'sensor_transforms':
                try:
                    parse_sensor_transforms(p.value or [])
                except ValueError as e:
                    return SetParametersResult(successful=False, reason=str(e))
        changed = {p.name: p.value for p in params if p.name in _PLANNER}
        if not changed:
            return SetParametersResult(successful=True)
        values = snapshot(self, PLANNER_SPECS)
        values.update(changed)
        try:
            cfg = planner_config(resolve(PLANNER_SPECS, values, 'parameters'))
        except ValueError as e:
            return SetParametersResult(successful=False, reason=str(e))
        problem = planner_problems(cfg)
        return SetParametersResult(successful=problem is None, reason=problem or '')

    def _apply(self, params) -> None:
        for p in params:
            if p.name == 'sensor_transforms':
                self._frames = SensorFrames(self._frames.odom, self._frames.base,
                                            parse_sensor_transforms(p.value or []))
        if any(p.name in _PLANNER for p in params):
            # Whole-struct swap: the next cycle sees either the old or the new set.
            self._config = planner_config(snapshot(self, PLANNER_SPECS))
            self._planner.set_config(self._config)
            self._overruns.new_config()

    # ------------------------------------------------------------------ inputs
    def _on_odom(self, msg: Odometry) -> None:
        if not self._in_odom_frame('odom', msg.header.frame_id):
            return
        try:
            value = odom_to_state(msg)
        except Rejected as e:
            self._reject('odom', str(e))
            return
        self._odom.take(value, self._now())
        if self._on_odometry and self._odom_gate.due(self._odom.stamp):
            self._last_odom_cycle_t = self._odom.stamp
            if self._watch_late:
                self._watch_late = False
                self._watchdog.timer_period_ns = self._watch_wait_ns
            self._watchdog.reset()
            self._cycle()

    def _on_points(self, kind: str, cache: Cached, frame: str, convert, msg) -> None:
        """Shared body of the cloud and scan callbacks: check, convert, transform, cache."""
        frames = self._frames
        if not frames.known(frame) and (self._tf is None or not self._tf.learn(frame)):
            self._reject(kind, f'frame {frame!r} has no transform to {frames.base!r}: it is '
                         f'neither the odometry frame, the body frame nor in '
                         f'sensor_transforms ({frames.describe()})')
            self._frame_rejected = (frame, self._now())
            return
        try:
            pts = convert(msg)
        except Rejected as e:
            self._reject(kind, str(e))
            return
        now = self._now()
        state, rot = self._odom.value if self._odom.value is not None else (None, None)
        # a scan's beams without a return saw free space up to its range (free_space)
        free = scan_free_ends(msg.ranges, msg.angle_min, msg.angle_increment,
                              msg.range_max) if kind == 'scan' else np.zeros((0, 3))
        n = len(pts)
        try:
            beams, origin = frames.to_odom(frame, np.concatenate([pts, free]),
                                           None if state is None else state.position, rot)
        except ValueError as e:
            self._reject(kind, str(e))
            return
        pts = beams[:n]
        if origin is not None:      # raw sensor data: clear what its beams saw through,
            planner = self._planner     # take the ground or the bottom out
            planner.clear_seen_through(pts, origin, state.position, self._medium, beams[n:])
            pts = planner.terrain_filter(pts, origin, state.position, rot, self._medium, now,
                                         planar_scan=kind == 'scan')
        cache.take(pts, now)
        self._inputs.due = True
        self._prepare_gc.trigger()      # (_obstacle_points does it too, once called)

    def _obstacle_points(self, now: float) -> np.ndarray:
        """Return the fresh cloud and scan points as one array (the same object until new ones)."""
        points, new = self._inputs.points(now, self.get_parameter('obstacle_timeout').value)
        if new:
            self._prepare_gc.trigger()      # their set is to be built
        return points

    def _cycle_points(self, now: float) -> np.ndarray:
        """Return the obstacle points this cycle plans with (:meth:`ObstacleInputs.for_cycle`)."""
        return self._inputs.for_cycle(self._obstacle_points(now), now,
                                      self.get_parameter('obstacle_timeout').value)

    def _prepare_obstacles(self) -> None:
        """Build the obstacle set of the newest points (guard condition, off the cycle)."""
        if not self._inputs.due:
            return
        points = self._obstacle_points(self._now())
        self._inputs.due = False
        if self._odom.value is None or self._limits is None:
            return
        try:
            self._inputs.built(points, self._planner.prepare_obstacles(
                points, self._odom.value[0].position, self._medium, self._limits,
                self._now()))
        except Exception as e:  # noqa: B902 - the cycle builds its own set instead
            self.errors += 1
            self._inputs.built(points, False)
            self.get_logger().error(f'preparing obstacles failed: {e}',
                                    throttle_duration_sec=5.0)

    def _on_cloud(self, msg: PointCloud2) -> None:
        self._on_points('obstacles', self._cloud, msg.header.frame_id, cloud_to_points, msg)

    def _on_scan(self, msg: LaserScan) -> None:
        self._on_points('scan', self._scan, msg.header.frame_id, scan_to_points, msg)

    def _on_goal(self, msg: PoseStamped) -> None:
        try:
            goal = goal_to_array(msg)
        except Rejected as e:
            self._reject_goal(str(e))
            return
        odom = self.get_parameter('odom_frame').value
        frame = msg.header.frame_id
        if frame != odom:
            moved = self._tf.goal_to_odom(goal, frame, msg.header.stamp) \
                if self._tf is not None else None
            if moved is None:
                self._reject_goal(
                    f'a goal in frame {frame!r} cannot be used: goals must be in the odometry '
                    f'frame {odom!r}' + (', and tf2 has no transform from it to '
                                         f"{odom!r} at the goal's stamp."
                                         if self._tf is not None else
                                         ' (tf2 is not installed here to transform it).'))
                return
            goal = moved
        current = self._planner.goal
        if current is not None and np.allclose(current, goal, atol=1e-3) and \
                not self._planner.goal_done and self._planner.unreachable is None:
            return              # the same goal re-sent: keep the virtual-goal memory
        self._planner.set_goal(goal)
        self.get_logger().info(f'new goal {np.round(goal, 3).tolist()}',
                               throttle_duration_sec=1.0)      # a goal stream: one a second

    def _on_medium(self, msg: String) -> None:
        if msg.data not in ('land', 'water', 'unknown'):
            self._reject('medium', f'unknown medium {msg.data[:40]!r}')
            return
        if msg.data != self._medium:
            self.get_logger().info(f'medium: {msg.data}')
        self._medium = msg.data

    # ------------------------------------------------------------------ limits
    def _poll_server(self) -> None:
        """
        Ask the dynamics server for active.* (every second, from the node-clock timer).

        The parameter events carry every change at once, but one can be missed: a
        restarted server may set limits before its event publisher is matched to this
        subscription.  The poll bounds how long a missed set goes unseen to one period
        plus the reply's round trip.
        """
        if self._pending is not None and not self._pending.done():
            if time.monotonic() - self._pending_since < 3.0:
                return
            self._pending.cancel()           # lost with the server: ask again
            self.get_logger().warning(f'dynamics server {self._server}: no answer in 3 s; '
                                      'keeping the last limits', throttle_duration_sec=5.0)
        if not self._params_client.service_is_ready():
            if self._limits is not None:
                self.get_logger().warning(f'dynamics server {self._server} not available; '
                                          'keeping the last limits',
                                          throttle_duration_sec=5.0)
            return
        names = self._limits_follower.names
        self._pending = self._params_client.call_async(GetParameters.Request(names=list(names)))
        asked = self._pending_since = time.monotonic()
        self._pending.add_done_callback(lambda f: self._on_server_values(names, f, asked))

    def _on_server_values(self, names, future, asked: float) -> None:
        if future.cancelled():
            return                          # unanswered: _poll_server has said so
        try:
            values = [v.double_value for v in future.result().values]
        except Exception as e:  # noqa: B902 - a failed service call is only logged
            self.get_logger().warning(f'reading {self._server} failed: {e}')
            return
        if len(values) == len(names):
            self._refused(self._limits_follower.answer(dict(zip(names, values)), asked))

    def _on_param_event(self, msg: ParameterEvent) -> None:
        if msg.node != self._server:
            return
        update = {p.name: p.value.double_value
                  for p in list(msg.changed_parameters) + list(msg.new_parameters)
                  if p.name in self._limits_follower.names}
        self._refused(self._limits_follower.event(update))

    def _set_limits(self, values: Dict[str, float]) -> None:
        """Take a full set of ``active.*`` values as the active limits (or refuse it)."""
        self._refused(self._limits_follower.take(values))

    def _refused(self, why: Optional[str]) -> None:
        if why is not None:
            self._reject('limits', why)

    # ------------------------------------------------------------------ cycle
    def _track_clock(self, steady: float) -> None:
        """Note when the ROS clock last moved (steady time)."""
        ros = self.get_clock().now().nanoseconds
        if ros != self._clock_seen:
            self._clock_started |= self._clock_seen is not None     # it moved: it runs
            self._clock_seen, self._clock_moved = ros, steady

    def _steady_reason(self, steady: float) -> Optional[str]:
        """Why to stop judged on the steady clock, whatever the ROS clock does; or None."""
        odom_timeout = self.get_parameter('odom_timeout').value
        if self.get_parameter('use_sim_time').value and \
                steady - self._clock_moved > odom_timeout:
            # stopped, or (at start-up, before the first /clock message) not yet running
            return 'clock_stalled' if self._clock_started else 'no_clock'
        if self._odom.steady is not None and steady - self._odom.steady > odom_timeout:
            return 'odometry_stale'
        if self.get_parameter('expect_obstacles').value:
            seen = [c.steady for c in (self._cloud, self._scan) if c.steady is not None]
            if seen and steady - max(seen) > self.get_parameter('obstacle_timeout').value:
                return 'obstacles_stale'
        return None

    def _on_safety(self) -> None:
        """Steady-clock watchdog: stop and say why when the cycles have stopped."""
        steady = time.monotonic()
        self._track_clock(steady)
        if steady - self._last_publish >= self._period and \
                self._steady_reason(steady) is not None:
            self._cycle()

    def _stop_reason(self, now: float) -> Optional[str]:
        if self._last_cycle_t is not None and now < self._last_cycle_t:
            # The clock went back (simulator restart): everything cached is suspect.
            self._odom.forget_times()
            self._inputs.forget_times()
            self._planner.reset_clock()
            return 'clock_jumped_back'
        steady = time.monotonic()
        self._track_clock(steady)
        reason = self._steady_reason(steady)
        if reason is not None:
            return reason
        if self._odom.stamp is None:
            return 'no_odometry'
        if now - self._odom.stamp > self.get_parameter('odom_timeout').value:
            return 'odometry_stale'
        if self._limits is None:
            return 'no_dynamic_limits'
        if self.get_parameter('expect_obstacles').value:
            timeout = self.get_parameter('obstacle_timeout').value
            fresh = [s for s in (self._cloud.stamp, self._scan.stamp)
                     if s is not None and now - s <= timeout]
            if not fresh:
                frame, when = self._frame_rejected
                if frame is not None and 0.0 <= now - when <= timeout:
                    # data arrive, but in a frame the planner cannot place: say so
                    return f'obstacles_rejected: frame {frame!r} has no transform'
                return 'obstacles_stale'
        return None

    def _on_timer(self) -> None:
        last = self._last_odom_cycle_t
        if self._on_odometry and last is not None and not self._watch_late:
            now = self._now()
            if last <= now < last + 1.5 * self._period:
                return          # odometry is driving the cycles
            self._watch_late = True     # odometry is late: a cycle every period from now
            self._watchdog.timer_period_ns = self._watch_period_ns
            self._watchdog.reset()
        self._cycle()

    def _cycle(self) -> None:
        """One control cycle: stop checks, plan, publish cmd_vel, status."""
        t0 = time.perf_counter()
        now = self._now()
        command = np.zeros(3)
        debug = None
        try:
            reason = self._stop_reason(now)
            self._last_cycle_t = now
            if reason is not None:
                status = reason
                self._result = None
            else:
                state, _ = self._odom.value
                result = self._planner.plan(RobotState(state.position, state.yaw, state.v,
                                                       state.w, state.vz),
                                            self._cycle_points(now), self._medium,
                                            self._limits, now)
                self._result = result
                status = result.status
                command = clamp_command(result.command, self._limits,
                                        self._medium != 'water')
                debug = (result, state.position)
        except Exception as e:  # noqa: B902 - any failure in a cycle must stop the robot
            self.errors += 1
            status = f'error: {type(e).__name__}: {e}'
            command = np.zeros(3)
            self.get_logger().error(f'cycle failed: {traceback.format_exc(limit=3)}',
                                    throttle_duration_sec=1.0)
        if not np.all(np.isfinite(command)):
            command = np.zeros(3)
        self._cmd.publish(command_to_twist(command))
        self._last_publish = time.monotonic()
        self.cycles += 1
        self._cycle_ms = 1e3 * (time.perf_counter() - t0)
        self._account_time(self._cycle_ms)
        if debug is not None:       # after the command: RViz must not delay it
            try:
                self._publish_debug(*debug)
            except Exception as e:  # noqa: B902 - debug output never stops the robot
                self.get_logger().error(f'debug output failed: {e}', throttle_duration_sec=5.0)
        try:
            self._planner.finish_cycle()    # the put-off wavefront replan, if one is due
        except Exception:  # noqa: B902 - the next cycle replans; the command is out
            self.errors += 1
            self.get_logger().error(f'replan failed: {traceback.format_exc(limit=3)}',
                                    throttle_duration_sec=1.0)
        if status != self._status or self._last_status_pub is None or \
                now - self._last_status_pub >= 1.0 or now < self._last_status_pub:
            if status != self._status and status in ('tracking', GOAL_REACHED):
                self.get_logger().info(f'status: {status}')
            elif status == UNREACHABLE and status != self._status:
                self.get_logger().warning(f'status: {status} ({self._planner.unreachable})')
            elif status != self._status:
                self.get_logger().warning(f'status: {status}')
            self._status_pub.publish(String(data=status))
            self._last_status_pub = now
        self._status = status

    def _account_time(self, cycle_ms: float) -> None:
        """Count a cycle over its period; degrade rather than stall (:class:`OverrunGuard`)."""
        change = self._overruns.account(cycle_ms)
        if change == OverrunGuard.DEGRADE:
            coarse = coarse_window(self._config.dwa)
            self._planner.set_config(replace(self._config, dwa=coarse))
            self.get_logger().warning(
                f'{self._overruns.late} cycles in a row over the '
                f'{self._overruns.period_ms:.0f} ms period: planning on a coarser window '
                f'({coarse.v_samples} x {coarse.w_samples} on land, {coarse.v_samples_3d} x '
                f'{coarse.w_samples_3d} x {coarse.vz_samples} under water) until the cycles '
                'are quick again')
        elif change == OverrunGuard.RESTORE:
            self._planner.set_config(self._config)
            self.get_logger().info('cycles quick again: the configured window is back')

    def _publish_debug(self, result: PlanResult, position: np.ndarray) -> None:
        stamp = self.get_clock().now().to_msg()
        frame = self.get_parameter('odom_frame').value
        w = result.window
        if w is not None and w.index >= 0 and self._plan.get_subscription_count() > 0:
            self._plan.publish(rollout_to_path(w.positions[w.index], w.yaws[w.index],
                                               stamp, frame))
        if self.get_parameter('publish_markers').value and \
                self._markers.get_subscription_count() > 0:
            self._markers.publish(plan_markers(result, position, stamp, frame))

    def _on_diagnostics(self) -> None:
        now = self._now()
        st = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: planner',
                              hardware_id='planner')
        stopped = self._status not in DRIVING + (GOAL_REACHED,)
        # a graph check: another node commanding the same cmd_vel (a second planner in this
        # namespace, a teleop left running) interleaves its commands with ours
        writers = self.count_publishers(self._cmd.topic_name)
        shared = f'cmd_vel_shared: {writers} publishers on {self._cmd.topic_name}' \
            if writers > 1 else None
        if shared is not None and writers != self._cmd_writers:
            self.get_logger().warning(shared)
            self._status_pub.publish(String(data=shared))
        self._cmd_writers = writers
        st.level = DiagnosticStatus.ERROR if self._status.startswith('error') else \
            DiagnosticStatus.WARN if stopped or self._status == UNREACHABLE or shared else \
            DiagnosticStatus.OK
        st.message = self._status if shared is None else f'{self._status}; {shared}'
        r = self._result

        def age(stamp):
            return 'nan' if stamp is None else f'{now - stamp:.3f}'
        st.values = [
            KeyValue(key='status', value=self._status),
            KeyValue(key='medium', value=self._medium),
            KeyValue(key='cycle_ms', value=f'{self._cycle_ms:.2f}'),
            KeyValue(key='cycles', value=str(self.cycles)),
            KeyValue(key='cleared_cells', value=str(self._planner.cleared_cells)),
            KeyValue(key='errors', value=str(self.errors)),
            KeyValue(key='overruns', value=str(self.overruns)),
            KeyValue(key='degraded', value=str(self.degraded).lower()),
            KeyValue(key='cmd_vel_publishers', value=str(writers)),
            KeyValue(key='odom_age_s', value=age(self._odom.stamp)),
            KeyValue(key='obstacles_age_s', value=age(self._cloud.stamp)),
            KeyValue(key='scan_age_s', value=age(self._scan.stamp)),
            KeyValue(key='obstacle_points', value=str(r.obstacle_points if r else 0)),
            KeyValue(key='obstacle_count', value=str(r.obstacle_count if r else 0)),
            KeyValue(key='moving_objects', value=str(len(r.movers) if r else 0)),
            KeyValue(key='goal_distance_m',
                     value=f'{r.goal_distance:.3f}' if r is not None and
                     math.isfinite(r.goal_distance) else 'nan'),
            KeyValue(key='virtual_goals', value=str(self._planner.vgm.escapes)),
            KeyValue(key='active_max_speed',
                     value='nan' if self._limits is None else f'{self._limits.max_speed:.4f}'),
        ] + [KeyValue(key=f'rejected_{k}', value=str(v)) for k, v in self.rejected.items()]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = self.get_clock().now().to_msg()
        self._diag.publish(arr)

    def stop(self) -> None:
        """Publish a zero Twist (on shutdown) and give subscribers a moment to take it."""
        self._cmd.publish(Twist())
        self._cmd.wait_for_all_acked(Duration(seconds=STOP_ACK_S))


def main(args=None) -> None:
    """Entry point of ``ros2 run amphibious_planner planner``."""
    # cmd_vel must not wait on a frozen subscriber (see entry)
    run(Planner, args, publish_async=True)


if __name__ == '__main__':
    main()
