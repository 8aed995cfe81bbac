"""
``fish_sim``: the simulated robot fish in a world file, closing the loop over DDS.

Subscribes ``cmd_vel`` (cached with its time; a command older than ``cmd_timeout`` counts
as zero).  One wall-clock timer advances the plant of the chosen ``profile``
(:mod:`amphibious_planner.sim.profiles`) by ``1 / sim_rate`` simulated seconds and
publishes ``clock`` (rosgraph_msgs/Clock) and ``odom``; ``pressure`` (atmospheric + rho g
depth, optional noise) and the obstacle sensors at their own simulated rates; the ground
truth on ``fish_sim/ground_truth`` (nav_msgs/Odometry in ``world_frame``, for scoring:
the planner never reads it) and in ``diagnostics`` (clearance, true medium, contacts).

* ``profile:=robot`` (default): the MuJoCo plant; ``odom`` from dead reckoning that drifts;
  a 270 deg lidar on ``scan`` (sensor_msgs/LaserScan in ``lidar_link``) and a multibeam
  sonar on ``obstacles`` (PointCloud2 in ``sonar_link``), both ray-cast, with shadows and
  the bottom; the mounts are the read-only ``sensor_transforms`` parameter, in the
  planner's format, so a planner can be given them (``bringup`` does).
* ``profile:=ideal``: the kinematic plant, true odometry and the shadow-free sensor on
  ``obstacles`` (``odom`` or ``base_link`` frame).

With ``real_time_factor`` > 1 simulated time runs faster than the wall clock; every other
node follows it with ``use_sim_time:=true``.  fish_sim itself always runs on the wall
clock.
"""

from dataclasses import replace
import math

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Twist
from nav_msgs.msg import Odometry
import numpy as np
from rclpy.clock import Clock as RosClock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import FluidPressure, LaserScan, PointCloud2

from . import diagnostics, qos
from .conversions import (body_to_odom, points_to_cloud, points_to_scan, pose_to_odom,
                          pose_to_transform, sec_to_stamp)
from .entry import run
from .ros_parameters import declare, snapshot
from ..core.config import medium_limits
from ..core.parameters import (bool_spec, float_spec, int_spec, limit_specs, string_spec,
                               strings_spec)
from ..resources import world_path
from ..sim.mjcf import MjcfError
from ..sim.profiles import make_rig, PROFILES
from ..sim.sensors import LIDAR_MOUNT, ROBOT_SENSOR_TRANSFORMS, SONAR_MOUNT
from ..sim.world import load_world, WorldError

LIMIT_SPECS = limit_specs('land') + limit_specs('water')
NODE_SPECS = LIMIT_SPECS + (
    string_spec('world', 'amphibious_demo',
                'World file, or the name of a shipped world.', read_only=True),
    string_spec('profile', 'robot',
                "robot: MuJoCo plant, lidar and sonar, drifting odometry, the world's "
                "current; ideal: the planner's own kinematic model, a shadow-free sensor, "
                'true odometry.', read_only=True),
    float_spec('sim_rate', 50.0, 1.0, 1000.0,
               'Plant steps (and odometry messages) per simulated second, Hz.',
               read_only=True),
    float_spec('real_time_factor', 1.0, 0.01, 100.0,
               'Simulated seconds per wall-clock second.'),
    float_spec('obstacle_rate', 10.0, 0.1, 100.0,
               'Rate of the obstacle sensors (cloud, or lidar and sonar), sim time, Hz.'),
    float_spec('pressure_rate', 20.0, 0.1, 500.0, 'Pressure rate (sim time), Hz.'),
    float_spec('sensor_range', 3.0, 0.1, 100.0, 'ideal profile: obstacle sensing range, m.'),
    float_spec('sensor_resolution', 0.05, 0.005, 1.0,
               'ideal profile: obstacle surface sampling, m.', read_only=True),
    float_spec('sensor_noise_std', 0.0, 0.0, 1.0, 'ideal profile: obstacle point noise, m.'),
    float_spec('pressure_noise_std', 0.0, 0.0, 10000.0, 'Pressure noise, Pa.'),
    float_spec('atmospheric_pressure', 101325.0, 50000.0, 150000.0, 'Air pressure, Pa.'),
    float_spec('cmd_timeout', 0.5, 0.01, 60.0,
               'A command older than this (sim time) is taken as zero, s.'),
    int_spec('seed', 0, 0, 2 ** 31 - 1, 'Seed of every noise source.', read_only=True),
    string_spec('odom_frame', 'odom', 'Odometry frame.', read_only=True),
    string_spec('base_frame', 'base_link', 'Body frame.', read_only=True),
    string_spec('world_frame', 'world',
                'Frame of the ground truth (odometry starts at its origin).', read_only=True),
    string_spec('obstacles_frame', 'odom',
                'ideal profile: frame the obstacle cloud is published in: odom_frame or '
                'base_frame.'),
    bool_spec('publish_odom', True,
              'Fault injection: false stops odometry (the fish keeps moving).'),
    bool_spec('publish_obstacles', True,
              'Fault injection: false stops the obstacle sensors.'),
    bool_spec('publish_pressure', True,
              'Fault injection: false stops the pressure sensor.'),
    float_spec('pressure_spike_probability', 0.0, 0.0, 1.0,
               'Fault injection: chance that a pressure reading is a spike.'),
    float_spec('pressure_spike_pa', 20000.0, 0.0, 1e7,
               'Fault injection: spike size (random sign), Pa.'),
)

#: Declared once the profile is known (a read-only parameter cannot be set afterwards).
MOUNTS_SPEC = strings_spec('sensor_transforms', [],
                           'The simulated sensor mounts ("<frame_id> x y z roll pitch yaw", '
                           'parent base_link), as the planner takes them; set by the profile.',
                           read_only=True)


try:                        # an apt-installed ROS has it; the PyPI wheels do not
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None


class _TfPublisher:
    """
    odom -> base_link on /tf and the sensor mounts on /tf_static, when tf2_msgs imports.

    A namespaced bring-up remaps both into the namespace (``bringup.namespace_arguments``),
    as multi-robot tf trees do.
    """

    def __init__(self, node: Node, profile: str):
        from rclpy.qos import DurabilityPolicy, QoSProfile
        self._pub = node.create_publisher(TFMessage, '/tf', 10)
        static = node.create_publisher(TFMessage, '/tf_static', QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        if profile == 'robot':
            base = node.get_parameter('base_frame').value
            static.publish(TFMessage(transforms=[
                pose_to_transform(m.transform.translation, m.transform.rotation,
                                  sec_to_stamp(0.0), base, m.frame)
                for m in (LIDAR_MOUNT, SONAR_MOUNT)]))

    def odometry(self, position, rotation, stamp, frame: str, base: str) -> None:
        """Publish the odometry pose as odom -> base_link."""
        self._pub.publish(TFMessage(transforms=[
            pose_to_transform(position, rotation, stamp, frame, base)]))


class FishSim(Node):
    """The simulator node: callbacks cache, one timer integrates and publishes."""

    def __init__(self, **kwargs):
        super().__init__('fish_sim', **kwargs)
        declare(self, NODE_SPECS)
        if self.get_parameter('use_sim_time').value:
            self.get_logger().warning('fish_sim publishes the clock; ignoring use_sim_time')
            self.set_parameters([Parameter('use_sim_time', Parameter.Type.BOOL, False)])
        profile = self.get_parameter('profile').value
        if profile not in PROFILES:
            raise SystemExit(f'fish_sim: profile {profile!r} is not one of '
                             f'{", ".join(PROFILES)}')
        try:
            self.world = load_world(world_path(self.get_parameter('world').value))
        except WorldError as e:
            raise SystemExit(f'fish_sim: {e}')
        values = snapshot(self, NODE_SPECS)
        try:
            self.rig = make_rig(profile, self.world, medium_limits(values),
                                values['sensor_range'], values['sensor_resolution'],
                                values['sensor_noise_std'], values['seed'])
        except MjcfError as e:
            raise SystemExit(f'fish_sim: {e}')
        declare(self, [replace(MOUNTS_SPEC, default=tuple(ROBOT_SENSOR_TRANSFORMS)
                               if profile == 'robot' else ())])
        self._rng = np.random.default_rng(values['seed'] + 2)
        self.truth = self.rig.truth()
        self.sim_time = 0.0
        self._dt = 1.0 / values['sim_rate']
        self._cmd = np.zeros(3)
        self._cmd_t = -math.inf
        self._next_obstacles = 0.0
        self._next_pressure = 0.0
        self._next_diag = 0.0
        self.min_clearance = math.inf
        self.add_post_set_parameters_callback(self._apply)

        self._clock_pub = self.create_publisher(Clock, '/clock', 10)
        self._odom = self.create_publisher(Odometry, 'odom', qos.SENSOR)
        self._truth_pub = self.create_publisher(Odometry, 'fish_sim/ground_truth', 10)
        self._pressure = self.create_publisher(FluidPressure, 'pressure', qos.SENSOR)
        self._obstacles = self.create_publisher(PointCloud2, 'obstacles', qos.SENSOR)
        self._scan = self.create_publisher(LaserScan, 'scan', qos.SENSOR) \
            if profile == 'robot' else None
        self._diag = self.create_publisher(DiagnosticArray, diagnostics.TOPIC, 10)
        self._tf = _TfPublisher(self, profile) if TFMessage is not None else None
        self.create_subscription(Twist, 'cmd_vel', self._on_cmd, qos.COMMAND)
        self._timer = None
        self._start_timer()
        self.get_logger().info(f'world {self.world.name} from {self.world.source}; '
                               f'profile {profile} ({self.rig.plant.name} plant)')

    @property
    def collisions(self) -> int:
        """Contacts with obstacles so far (ground truth)."""
        return self.truth.contacts

    def _start_timer(self) -> None:
        if self._timer is not None:
            self.destroy_timer(self._timer)
        period = self._dt / self.get_parameter('real_time_factor').value
        # the simulator's time is its own: stepped on the steady clock, so a jump of the
        # system clock neither stalls it nor bursts it (nor its command timeout, counted in
        # simulated time)
        self._timer = self.create_timer(period, self._step,
                                        clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def _apply(self, params) -> None:
        names = {p.name for p in params}
        if 'real_time_factor' in names:
            self._start_timer()
        sensor = getattr(self.rig, 'sensor', None)
        if sensor is not None and names & {'sensor_range', 'sensor_noise_std'}:
            sensor.sensor_range = self.get_parameter('sensor_range').value
            sensor.noise_std = self.get_parameter('sensor_noise_std').value
        if self.rig.profile == 'ideal' and names & {s.name for s in LIMIT_SPECS}:
            # the kinematic fish obeys limits; the MuJoCo fish only its physics
            self.rig.plant.model.limits = medium_limits(snapshot(self, NODE_SPECS))

    def _on_cmd(self, msg: Twist) -> None:
        cmd = np.array([msg.linear.x, msg.angular.z, msg.linear.z], dtype=float)
        self._cmd = np.where(np.isfinite(cmd), cmd, 0.0)
        self._cmd_t = self.sim_time

    def _step(self) -> None:
        cmd = self._cmd if self.sim_time - self._cmd_t <= \
            self.get_parameter('cmd_timeout').value else np.zeros(3)
        self.truth = truth = self.rig.advance(cmd, self._dt)
        self.sim_time += self._dt
        stamp = sec_to_stamp(self.sim_time)
        self._clock_pub.publish(Clock(clock=stamp))
        frame = self.get_parameter('odom_frame').value
        base = self.get_parameter('base_frame').value
        position, rotation, linear, yaw_rate = self.rig.odometry_pose()
        if self.get_parameter('publish_odom').value:
            self._odom.publish(pose_to_odom(position, rotation, linear, yaw_rate, stamp, frame,
                                            base))
            if self._tf is not None:
                self._tf.odometry(position, rotation, stamp, frame, base)
        self._truth_pub.publish(pose_to_odom(truth.position, truth.rotation,
                                             truth.body_velocity, truth.yaw_rate, stamp,
                                             self.get_parameter('world_frame').value, base))
        clearance = float(self.world.clearance(truth.position[None], truth.t)[0])
        self.min_clearance = min(self.min_clearance, clearance)
        if self.sim_time + 1e-9 >= self._next_pressure:
            self._next_pressure += 1.0 / self.get_parameter('pressure_rate').value
            self._publish_pressure(stamp, base)
        if self.sim_time + 1e-9 >= self._next_obstacles:
            self._next_obstacles += 1.0 / self.get_parameter('obstacle_rate').value
            if self.get_parameter('publish_obstacles').value:
                self._publish_obstacles(stamp, base)
        if self.sim_time + 1e-9 >= self._next_diag:
            self._next_diag += 0.1
            self._publish_ground_truth(clearance, stamp)

    def _publish_pressure(self, stamp, base: str) -> None:
        p = float(self.world.pressure_at(
            self.truth.position[None], self.get_parameter('atmospheric_pressure').value)[0])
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

    def _publish_obstacles(self, stamp, base: str) -> None:
        rig, truth = self.rig, self.truth
        if self._scan is not None:
            lidar, sonar = rig.lidar, rig.sonar
            s = lidar.spec
            self._scan.publish(points_to_scan(lidar.scan(truth), s.angle_min,
                                              s.angle_increment, s.range_min, s.range_max,
                                              stamp, lidar.mount.frame, 1.0 / s.rate_hz))
            self._obstacles.publish(points_to_cloud(sonar.ping(truth), stamp,
                                                    sonar.mount.frame))
            return
        s = rig.plant.state
        pts = rig.sensor.sense(s.position, truth.t)
        out_frame = self.get_parameter('obstacles_frame').value
        if out_frame == base:
            c, sn = math.cos(s.yaw), math.sin(s.yaw)
            rot = np.array([[c, -sn, 0.0], [sn, c, 0.0], [0.0, 0.0, 1.0]])
            pts = body_to_odom(pts - s.position[None], np.zeros(3), rot.T)
        self._obstacles.publish(points_to_cloud(pts, stamp, out_frame))

    def _publish_ground_truth(self, clearance: float, stamp) -> None:
        t = self.truth
        collided = t.contacts > 0
        st = DiagnosticStatus(name=f'{self.get_fully_qualified_name()}: ground_truth',
                              hardware_id='simulation',
                              level=DiagnosticStatus.ERROR if collided else
                              DiagnosticStatus.OK,
                              message='collision' if collided else 'ok')
        st.values = [KeyValue(key='sim_time_s', value=f'{self.sim_time:.3f}'),
                     KeyValue(key='x', value=f'{t.position[0]:.4f}'),
                     KeyValue(key='y', value=f'{t.position[1]:.4f}'),
                     KeyValue(key='z', value=f'{t.position[2]:.4f}'),
                     KeyValue(key='true_medium', value=t.medium),
                     KeyValue(key='clearance_m', value=f'{clearance:.4f}'),
                     KeyValue(key='min_clearance_m', value=f'{self.min_clearance:.4f}'),
                     KeyValue(key='collisions', value=str(t.contacts)),
                     KeyValue(key='max_penetration_m', value=f'{t.max_penetration_m:.5f}'),
                     KeyValue(key='odometry_error_m', value=f'{self.rig.odometry_error():.4f}'),
                     KeyValue(key='plant', value=self.rig.plant.name)]
        arr = DiagnosticArray(status=[st])
        arr.header.stamp = stamp
        self._diag.publish(arr)


def main(args=None) -> None:
    """Entry point of ``ros2 run amphibious_planner fish_sim``."""
    run(FishSim, args)


if __name__ == '__main__':
    main()
