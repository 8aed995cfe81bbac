"""
The bring-up monitor: a small node that sends the goal and records the run.

It subscribes what a user would watch (``medium``, ``planner/status``, ``diagnostics``
with the simulator's ground truth and the planner's cycle time) and the simulator's true
pose (``fish_sim/ground_truth``: the path, and whether the goal was really reached: the
planner judges by its odometry, which drifts in the robot profile) and turns it into the
summary of ``simulate --json``.
"""

import math
import time
from typing import Any, Dict, List, Optional

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from std_msgs.msg import String

from ..nodes import diagnostics, qos
from ..sim.loop import SimulationResult, true_goal_distance
from ..sim.world import World

#: Whether the goal was really reached is judged on the true positions within this much
#: simulated time of the last one seen when the planner said so, s: the status and the
#: truth are two topics DDS does not order, so either may arrive first (under load the
#: last truth seen can be a cycle before the planner's decision, 1 to 2 cm short).
JUDGE_WINDOW_S = 0.5
#: Longest wall time to wait for the truth after the report, s (a simulator stopped then).
JUDGE_WAIT_S = 2.0


class Monitor(Node):
    """Records odometry, media, statuses and ground truth; sends the goal."""

    def __init__(self, world: Optional[World], profile: Optional[str] = 'robot'):
        """
        Watch one robot; ``world`` None: a robot without the simulator (``--no-sim``).

        Without a world no goal is sent and the position is odometry's, not the truth's.
        """
        super().__init__('bringup_monitor')
        self.world = world
        self.profile = profile
        self.truth_values: Dict[str, str] = {}
        self.goal_reported = False
        self.goal_error = math.nan      # true distance to the goal when the planner said reached
        self._planar_goal = world is not None and \
            str(world.medium_at(world.goal[None])[0]) == 'land'
        self.positions: List[np.ndarray] = []
        self._stamps: List[float] = []
        self._report: Optional[tuple] = None    # (last truth stamp, wall time) at the report
        self.media: List[str] = []
        self.medium = 'unknown'
        self.medium_changes: List[str] = []
        self.status = 'starting'
        self.reached = False
        self.sim_time = 0.0
        self.min_clearance = math.inf
        self.collisions = 0
        self.cycle_ms: List[float] = []
        self._goal_sent = -math.inf
        self._goal_pub = self.create_publisher(PoseStamped, 'goal_pose', 10)
        self.create_subscription(Odometry, 'fish_sim/ground_truth' if world is not None
                                 else 'odom', self._on_truth,
                                 10 if world is not None else qos.SENSOR)
        self.create_subscription(String, 'medium', self._on_medium, qos.LATCHED)
        self.create_subscription(String, 'planner/status', self._on_status, 10)
        self.create_subscription(DiagnosticArray, diagnostics.TOPIC, self._on_diag, 50)

    def send_goal_if_due(self) -> None:
        """Send the world's goal once a second until the planner has it."""
        now = time.monotonic()
        if self.world is None:
            return                      # the robot's own stack sends goals
        if self.status not in ('starting', 'no_goal') or now - self._goal_sent < 1.0:
            return
        self._goal_sent = now
        msg = PoseStamped()
        msg.header.frame_id = 'odom'
        msg.header.stamp = self.get_clock().now().to_msg()
        g = self.world.goal
        msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = map(float, g)
        msg.pose.orientation.w = 1.0
        self._goal_pub.publish(msg)

    def _on_truth(self, msg: Odometry) -> None:
        p = msg.pose.pose.position
        self.positions.append(np.array([p.x, p.y, p.z]))
        self.media.append(self.medium)
        self.sim_time = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
        self._stamps.append(self.sim_time)

    def _on_medium(self, msg: String) -> None:
        if msg.data != self.medium:
            self.medium_changes.append(msg.data)
        self.medium = msg.data

    def _on_status(self, msg: String) -> None:
        self.status = msg.data
        if msg.data == 'goal_reached' and not self.goal_reported:
            self.goal_reported = True
            self._report = (self.sim_time, time.monotonic())

    def goal_judged(self) -> bool:
        """Whether the planner said reached and the truth around that moment has come."""
        if self._report is None:
            return False
        stamp, wall = self._report
        return self.world is None or self.sim_time >= stamp + JUDGE_WINDOW_S or \
            time.monotonic() - wall >= JUDGE_WAIT_S

    def _judge(self) -> None:
        """Set goal_error and reached from the truth around the planner's report."""
        if self._report is None or self.world is None or not self.positions:
            return
        stamp = self._report[0]
        t = np.array(self._stamps)
        near = np.abs(t - stamp) <= JUDGE_WINDOW_S
        pos = np.array(self.positions)[near] if near.any() else np.array(self.positions[-1:])
        self.goal_error = float(true_goal_distance(self.world, pos, self._planar_goal).min())
        self.reached = self.goal_error <= self.world.goal_tolerance

    def _on_diag(self, msg: DiagnosticArray) -> None:
        for st in msg.status:
            if not diagnostics.in_namespace(st.name, self.get_namespace()):
                continue                # another robot's, on the shared /diagnostics
            values = {kv.key: kv.value for kv in st.values}
            if st.name.endswith('ground_truth'):
                self.min_clearance = min(self.min_clearance,
                                         float(values.get('min_clearance_m', 'inf')))
                self.collisions = max(self.collisions, int(values.get('collisions', 0)))
                self.truth_values = values
            elif st.name.endswith(': planner') and 'cycle_ms' in values:
                self.cycle_ms.append(float(values['cycle_ms']))

    def progress_line(self, wall: float) -> str:
        """One line of progress for the terminal."""
        if self.world is None:
            at = 'no odometry yet' if not self.positions else \
                'odometry at ({:.2f}, {:.2f}, {:.2f})'.format(*self.positions[-1])
            return (f'[{wall:6.1f} s wall] medium {self.medium:7s} status '
                    f'{self.status:24s} {at}')
        p = self.positions[-1] if self.positions else self.world.start
        d = float(np.linalg.norm(p - self.world.goal))
        return (f'[{wall:6.1f} s wall | {self.sim_time:7.1f} s sim] medium {self.medium:7s} '
                f'status {self.status:24s} at ({p[0]:.2f}, {p[1]:.2f}, {p[2]:.2f}), '
                f'{d:.2f} m to goal')

    def summary(self, wall: float, why: str) -> Dict[str, Any]:
        """Return the run summary with the keys of ``simulate --json``."""
        if self.world is None:
            return self._robot_summary(wall, why)
        self._judge()
        pos = np.array(self.positions) if self.positions else self.world.start[None]
        status = 'reached' if self.reached else \
            'reached_by_odometry_only' if self.goal_reported else why
        tv = self.truth_values
        return {
            'reached': bool(self.reached),
            'collided': self.collisions > 0,
            'min_clearance_m': None if not math.isfinite(self.min_clearance)
            else round(self.min_clearance, 4),
            **self._travel(pos, wall),
            'steps': int(round(self.sim_time * 10.0)),
            'sim_time_s': round(self.sim_time, 3),
            'status': status,
            'world': self.world.name,
            'method': 'hybrid',
            'final_goal_distance_m': round(float(np.linalg.norm(pos[-1] - self.world.goal)),
                                           4),
            'goal_error_m': None if not math.isfinite(self.goal_error)
            else round(self.goal_error, 4),
            'stopped_because': why,
            'profile': self.profile,
            'plant': tv.get('plant', 'mujoco' if self.profile == 'robot' else 'kinematic'),
            'contacts': int(self.collisions),
            'max_penetration_m': float(tv.get('max_penetration_m', 0.0)),
            'odometry_error_m': float(tv.get('odometry_error_m', 0.0)),
        }

    def _robot_summary(self, wall: float, why: str) -> Dict[str, Any]:
        """Return the summary of a run without the simulator: what the topics tell."""
        pos = np.array(self.positions) if self.positions else np.zeros((1, 3))
        return {
            'reached': None, 'collided': None, 'min_clearance_m': None,
            **self._travel(pos, wall),
            'status': 'goal_reached' if self.goal_reported else why,
            'planner_status': self.status, 'stopped_because': why,
            'method': 'hybrid', 'profile': None, 'plant': None,
            'odometry_messages': len(self.positions),
        }

    def _travel(self, pos: np.ndarray, wall: float) -> Dict[str, Any]:
        """Path length, wall time, planner step and medium switches, as odometry tells."""
        known = [m for m in self.medium_changes if m in ('land', 'water')]
        return {
            'path_length_m': round(float(np.sum(np.linalg.norm(np.diff(pos, axis=0), axis=1))),
                                   4),
            'wall_time_s': round(wall, 3),
            'mean_step_ms': round(float(np.mean(self.cycle_ms)), 3) if self.cycle_ms else None,
            'medium_switches': sum(1 for a, b in zip(known, known[1:]) if a != b),
        }

    def as_result(self, s: Dict[str, Any]) -> SimulationResult:
        """Return the recorded run as a :class:`SimulationResult` for plotting."""
        pos = np.array(self.positions) if self.positions else self.world.start[None]
        true_media = list(self.world.medium_at(pos))
        return SimulationResult(
            world=self.world.name, method='hybrid (ROS)', reached=s['reached'],
            collided=s['collided'], status=s['status'], steps=s['steps'],
            sim_time_s=s['sim_time_s'], wall_time_s=s['wall_time_s'],
            mean_step_ms=s['mean_step_ms'] or 0.0, max_step_ms=0.0,
            path_length_m=s['path_length_m'],
            min_clearance_m=s['min_clearance_m'] if s['min_clearance_m'] is not None
            else math.inf, medium_switches=s['medium_switches'],
            final_goal_distance_m=s['final_goal_distance_m'], virtual_goals=0,
            positions=pos, commands=np.zeros((len(pos), 3)), media=self.media,
            true_media=true_media,
            obstacle_distances=self.world.obstacle_distances(
                pos, np.array(self._stamps) if len(self._stamps) == len(pos) else None))
