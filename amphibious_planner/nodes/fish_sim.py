"""
``fish_sim``: the simulated robot fish in a world file, closing the loop over DDS.

Subscribes ``cmd_vel`` (cached with its time; a command older than ``cmd_timeout`` counts
as zero).  One wall-clock timer steps :class:`amphibious_planner.sim.kinematic.FishModel`
by ``1 / sim_rate`` simulated seconds and publishes ``clock`` (rosgraph_msgs/Clock) and
``odom``; ``pressure`` (atmospheric + rho g depth, optional noise) and ``obstacles``
(surface points within ``sensor_range``, :class:`SimulatedSensor`) at their own simulated
rates; and ground truth (clearance, true medium, collisions) in ``diagnostics``.  With
``real_time_factor`` > 1 simulated time runs faster than the wall clock; every other node
follows it with ``use_sim_time:=true``, so a run is repeatable whatever the machine load
(up to message timing).  fish_sim itself always runs on the wall clock.
"""

import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, PointCloud2

from . import qos
from .conversions import body_to_odom, points_to_cloud, sec_to_stamp, state_to_odom
from .entry import run
from .ros_parameters import declare, snapshot
from ..core.config import medium_limits
from ..core.parameters import bool_spec, float_spec, int_spec, limit_specs, string_spec
from ..resources import world_path
from ..sim.kinematic import FishModel, FishParams
from ..sim.perception import SimulatedSensor
from ..sim.world import load_world, WorldError

LIMIT_SPECS = limit_specs('land') + limit_specs('water')
NODE_SPECS = LIMIT_SPECS + (
    string_spec('world', 'amphibious_demo',
                'World file, or the name of a shipped world.', read_only=True),
    float_spec('sim_rate', 50.0, 1.0, 1000.0, 'Physics steps per simulated second, Hz.',
               read_only=True),
    float_spec('real_time_factor', 1.0, 0.01, 100.0,
               'Simulated seconds per wall-clock second.'),
    float_spec('obstacle_rate', 10.0, 0.1, 100.0, 'Obstacle cloud rate (sim time), Hz.'),
    float_spec('pressure_rate', 20.0, 0.1, 500.0, 'Pressure rate (sim time), Hz.'),
    float_spec('sensor_range', 3.0, 0.1, 100.0, 'Obstacle sensing range, m.'),
    float_spec('sensor_resolution', 0.05, 0.005, 1.0, 'Obstacle surface sampling, m.',
               read_only=True),
    float_spec('sensor_noise_std', 0.0, 0.0, 1.0, 'Obstacle point noise, m.'),
    float_spec('pressure_noise_std', 0.0, 0.0, 10000.0, 'Pressure noise, Pa.'),
    float_spec('atmospheric_pressure', 101325.0, 50000.0, 150000.0, 'Air pressure, Pa.'),
    float_spec('cmd_timeout', 0.5, 0.01, 60.0,
               'A command older than this (sim time) is taken as zero, s.'),
    int_spec('seed', 0, 0, 2 ** 31 - 1, 'Seed of every noise source.', read_only=True),
    string_spec('odom_frame', 'odom', 'Odometry frame.', read_only=True),
    string_spec('base_frame', 'base_link', 'Body frame.', read_only=True),
    string_spec('obstacles_frame', 'odom',
                'Frame the obstacle cloud is published in: odom_frame or base_frame.'),
    bool_spec('publish_odom', True,
              'Fault injection: false stops odometry (the fish keeps moving).'),
    bool_spec('publish_obstacles', True,
              'Fault injection: false stops the obstacle cloud.'),
    bool_spec('publish_pressure', True,
              'Fault injection: false stops the pressure sensor.'),
    float_spec('pressure_spike_probability', 0.0, 0.0, 1.0,
               'Fault injection: chance that a pressure reading is a spike.'),
    float_spec('pressure_spike_pa', 20000.0, 0.0, 1e7,
               'Fault injection: spike size (random sign), Pa.'),
)


class FishSim(Node):
    """The simulator node: callbacks cache, one timer integrates and publishes."""

    def __init__(self, **kwargs):
        super().__init__('fish_sim', **kwargs)
        declare(self, NODE_SPECS)
        if self.get_parameter('use_sim_time').value:
            self.get_logger().warning('fish_sim publishes the clock; ignoring use_sim_time')
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        try:
            self.world = load_world(world_path(self.get_parameter('world').value))
        except WorldError as e:
            raise SystemExit(f'fish_sim: {e}')
        values = snapshot(self, NODE_SPECS)
        self._fish = FishModel(self.world, medium_limits(values), FishParams(),
                               seed=values['seed'])
        self._sensor = SimulatedSensor(self.world, values['sensor_range'],
                                       values['sensor_resolution'], values['sensor_noise_std'],
                                       seed=values['seed'] + 1)
        self._rng = np.random.default_rng(values['seed'] + 2)
        self.state = self._fish.initial_state()
        self.sim_time = 0.0
        self._dt = 1.0 / values['sim_rate']
        self._cmd = np.zeros(3)
        self._cmd_t = -math.inf
        self._next_obstacles = 0.0
        self._next_pressure = 0.0
        self._next_diag = 0.0
        self.min_clearance = math.inf
        self.collisions = 0
        self.add_post_set_parameters_callback(self._apply)

        self._clock_pub = self.create_publisher(Clock, '/clock', 10)
        self._odom = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self._pressure = self.create_publisher(FluidPressure, 'pressure', qos.SENSOR)
        self._obstacles = self.create_publisher(PointCloud2, 'obstacles', qos.SENSOR)
        self._diag = self.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, qos.COMMAND)
        self._timer = None
        self._start_timer()
        self.get_logger().info(f'world {self.world.name} from {self.world.source}; '
                               f'{len(self._sensor.surface)} surface samples')

    def _start_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        period = self._dt / self.get_parameter('real_time_factor').value
        self._timer = self.create_timer(period, self._step)

    def _apply(self, params) -> None:
        names = {p.name for p in params}
        if 'real_time_factor' in names:
            self._start_timer()
        if names & {'sensor_range', 'sensor_noise_std'}:
            self._sensor.sensor_range = self.get_parameter('sensor_range').value
            self._sensor.noise_std = self.get_parameter('sensor_noise_std').value
        if names & {s.name for s in LIMIT_SPECS}:
            self._fish.limits = medium_limits(snapshot(self, NODE_SPECS))

    def _on_cmd(self, msg: Twist) -> None:
        cmd = np.array([msg.linear.x, msg.angular.z, msg.linear.z], dtype=float)
        self._cmd = np.where(np.isfinite(cmd), cmd, 0.0)
        self._cmd_t = self.sim_time

    def _step(self) -> None:
        cmd = self._cmd if self.sim_time - self._cmd_t <= \
            self.get_parameter('cmd_timeout').value else np.zeros(3)
        self.state = self._fish.step(self.state, cmd, self._dt)
        self.sim_time += self._dt
        stamp = sec_to_stamp(self.sim_time)
        self._clock_pub.publish(Clock(clock=stamp))
        s = self.state
        frame = self.get_parameter('odom_frame').value
        base = self.get_parameter('base_frame').value
        if self.get_parameter('publish_odom').value:
            self._odom.publish(state_to_odom(s.position, s.yaw, s.v, s.w, s.vz, stamp, frame,
                                             base))
        clearance = float(self.world.clearance(s.position[None])[0])
        self.min_clearance = min(self.min_clearance, clearance)
        if clearance < 0.0:
            self.collisions += 1
        if self.sim_time + 1e-9 >= self._next_pressure:
            self._next_pressure += 1.0 / self.get_parameter('pressure_rate').value
            p = float(self.world.pressure_at(
                s.position[None], self.get_parameter('atmospheric_pressure').value)[0])
            sigma = self.get_parameter('pressure_noise_std').value
            if sigma > 0.0:
                p += float(self._rng.normal(0.0, sigma))
            if self._rng.random() < self.get_parameter('pressure_spike_probability').value:
                p += float(self._rng.choice([-1.0, 1.0])) * \
                    self.get_parameter('pressure_spike_pa').value
            msg = FluidPressure(fluid_pressure=p, variance=sigma * sigma)
            msg.header.stamp = stamp
            msg.header.frame_id = base
            if self.get_parameter('publish_pressure').value:
                self._pressure.publish(msg)
        if self.sim_time + 1e-9 >= self._next_obstacles:
            self._next_obstacles += 1.0 / self.get_parameter('obstacle_rate').value
            pts = self._sensor.sense(s.position)
            out_frame = self.get_parameter('obstacles_frame').value
            if out_frame == base:
                c, sn = math.cos(s.yaw), math.sin(s.yaw)
                rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
                pts = body_to_odom(pts - s.position[None], np.zeros(3), rot.T)
            if self.get_parameter('publish_obstacles').value:
                self._obstacles.publish(points_to_cloud(pts, stamp, out_frame))
        if self.sim_time + 1e-9 >= self._next_diag:
            self._next_diag += 0.1
            self._publish_ground_truth(clearance, stamp)

    def _publish_ground_truth(self, clearance: float, stamp) -> None:
        s = self.state
        st = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: ground_truth',
                              hardware_id='simulation',
                              level=DiagnosticStatus.ERROR if self.collisions else
                              DiagnosticStatus.OK,
                              message='collision' if self.collisions else 'ok')
        st.values = [KeyValue(key='sim_time_s', value=f'{self.sim_time:.3f}'),
                     KeyValue(key='x', value=f'{s.position[0]:.4f}'),
                     KeyValue(key='y', value=f'{s.position[1]:.4f}'),
                     KeyValue(key='z', value=f'{s.position[2]:.4f}'),
                     KeyValue(key='true_medium', value=self._fish.true_medium(s.position)),
                     KeyValue(key='clearance_m', value=f'{clearance:.4f}'),
                     KeyValue(key='min_clearance_m', value=f'{self.min_clearance:.4f}'),
                     KeyValue(key='collisions', value=str(self.collisions))]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = stamp
        self._diag.publish(arr)


def main(args=None) -> None:
    """Entry point of ``ros2 run amphibious_planner fish_sim``."""
    run(FishSim, args)


if __name__ == '__main__':
    main()
