"""
The three robot nodes: environment_detector, dynamics_server and planner.

    ros2 launch amphibious_planner robot.launch.py [namespace:=fish1] [use_sim_time:=false]
        [planner_params:=FILE] [dynamics_params:=FILE] [detector_params:=FILE]
        [sensor_transforms:="['lidar_link 0.12 0 0.21 0 0 0']"] [goal_tolerance:=0.2]
        [log_level:=info]

For a companion computer fed by a real sensor stack (odom, obstacles or scan, pressure,
goal_pose in; cmd_vel out); ``sim.launch.py`` adds the simulated fish.  The launch-free
equivalent is ``bringup --no-sim``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _config(name):
    return os.path.join(get_package_share_directory('amphibious_planner'), 'config', name)


def _nodes(context):
    ns = LaunchConfiguration('namespace').perform(context)
    sim_time = LaunchConfiguration('use_sim_time').perform(context).lower() in ('true', '1')
    level = LaunchConfiguration('log_level').perform(context)
    mounts = LaunchConfiguration('sensor_transforms').perform(context).strip()
    planner_overrides = {'use_sim_time': sim_time}
    tolerance = LaunchConfiguration('goal_tolerance').perform(context).strip()
    if tolerance:
        planner_overrides['goal_tolerance'] = float(tolerance)
    if mounts and mounts != '[]':
        import yaml
        planner_overrides['sensor_transforms'] = [str(m) for m in yaml.safe_load(mounts)]
    own_clock = LaunchConfiguration('clock_in_namespace').perform(context).lower() in \
        ('true', '1')
    common = {'package': 'amphibious_planner', 'namespace': ns, 'output': 'screen',
              'arguments': ['--ros-args', '--log-level', level],
              # a namespaced robot's tf tree (and simulated clock) live in its namespace
              'remappings': ([('/tf', 'tf'), ('/tf_static', 'tf_static')] if ns else []) +
                            ([('/clock', 'clock')] if own_clock and ns else [])}
    return [
        Node(executable='environment_detector', name='environment_detector',
             parameters=[LaunchConfiguration('detector_params').perform(context),
                         {'use_sim_time': sim_time}], **common),
        Node(executable='dynamics_server', name='dynamics_server',
             parameters=[LaunchConfiguration('dynamics_params').perform(context),
                         {'use_sim_time': sim_time}], **common),
        Node(executable='planner', name='planner',
             parameters=[LaunchConfiguration('planner_params').perform(context),
                         planner_overrides], **common),
    ]


def generate_launch_description():
    """Declare the arguments and the three nodes."""
    return LaunchDescription([
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of the robot (all names are relative)'),
        DeclareLaunchArgument('use_sim_time', default_value='false',
                              description='true: run on /clock (a simulator)'),
        DeclareLaunchArgument('planner_params', default_value=_config('planner.yaml')),
        DeclareLaunchArgument('dynamics_params', default_value=_config('dynamics.yaml')),
        DeclareLaunchArgument('detector_params',
                              default_value=_config('environment_detector.yaml')),
        DeclareLaunchArgument('sensor_transforms', default_value='[]',
                              description='planner sensor mounts, a YAML list of '
                                          '"<frame_id> x y z roll pitch yaw"'),
        DeclareLaunchArgument('goal_tolerance', default_value='',
                              description="the planner's goal tolerance, m (default: the "
                                          "parameter file's)"),
        DeclareLaunchArgument('clock_in_namespace', default_value='false',
                              description='true: the clock is <namespace>/clock (one '
                                          'simulated clock per simulated robot)'),
        DeclareLaunchArgument('log_level', default_value='info'),
        OpaqueFunction(function=_nodes),
    ])
