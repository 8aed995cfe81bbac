"""
robot.launch.py plus the simulated fish (fish_sim) on the simulated clock.

    ros2 launch amphibious_planner sim.launch.py [world:=amphibious_demo] [profile:=robot]
        [real_time_factor:=1.0] [namespace:=fish1] [log_level:=info]

The robot profile passes the simulator's sensor mounts (lidar_link, sonar_link) to the
planner, as ``bringup`` does.  Send a goal on ``goal_pose`` (RViz's 2D Goal Pose tool with
config/amphibious.rviz).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, IncludeLaunchDescription, OpaqueFunction
from launch.launch_description_sources import PythonLaunchDescriptionSource
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def _share(*parts):
    return os.path.join(get_package_share_directory('amphibious_planner'), *parts)


def _robot_and_sim(context):
    ns = LaunchConfiguration('namespace').perform(context)
    profile = LaunchConfiguration('profile').perform(context)
    level = LaunchConfiguration('log_level').perform(context)
    world = LaunchConfiguration('world').perform(context)
    # a namespaced simulated robot keeps its clock in its namespace (as bringup does)
    arguments = {'namespace': ns, 'use_sim_time': 'true', 'log_level': level,
                 'clock_in_namespace': 'true'}
    if profile == 'robot':
        # as bringup --profile robot: the simulator's mounts, and half the world's goal
        # tolerance (odometry drifts from the truth the goal is judged by)
        from amphibious_planner.resources import world_path
        from amphibious_planner.sim.sensors import ROBOT_SENSOR_TRANSFORMS
        from amphibious_planner.sim.world import load_world
        arguments['sensor_transforms'] = \
            '[' + ', '.join(f"'{m}'" for m in ROBOT_SENSOR_TRANSFORMS) + ']'
        arguments['goal_tolerance'] = \
            f'{0.5 * load_world(world_path(world)).goal_tolerance:.6g}'
    robot = IncludeLaunchDescription(
        PythonLaunchDescriptionSource(_share('launch', 'robot.launch.py')),
        launch_arguments=arguments.items())
    sim = Node(package='amphibious_planner', executable='fish_sim', name='fish_sim',
               namespace=ns, output='screen',
               arguments=['--ros-args', '--log-level', level],
               remappings=[('/clock', 'clock'), ('/tf', 'tf'), ('/tf_static', 'tf_static')]
               if ns else [],
               parameters=[_share('config', 'dynamics.yaml'),
                           {'world': world,
                            'profile': profile,
                            'real_time_factor': float(
                                LaunchConfiguration('real_time_factor').perform(context))}])
    return [robot, sim]


def generate_launch_description():
    """Declare the arguments, the robot's nodes and the simulator."""
    return LaunchDescription([
        DeclareLaunchArgument('world', default_value='amphibious_demo',
                              description='a shipped world name or a world file'),
        DeclareLaunchArgument('profile', default_value='robot',
                              description='robot (MuJoCo plant, lidar/sonar, drifting '
                                          'odometry) or ideal'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0'),
        DeclareLaunchArgument('namespace', default_value=''),
        DeclareLaunchArgument('log_level', default_value='info'),
        OpaqueFunction(function=_robot_and_sim),
    ])
