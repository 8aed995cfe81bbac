"""The launch files: installed, well formed, and (where launch_ros imports) what they start."""

import ast
import os

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
LAUNCH = os.path.join(ROOT, 'amphibious_planner', 'launch')
FILES = ('robot.launch.py', 'sim.launch.py')


@pytest.mark.parametrize('name', FILES)
def test_launch_file_is_python_with_a_launch_description_and_documented_arguments(name):
    with open(os.path.join(LAUNCH, name), encoding='utf-8') as f:
        tree = ast.parse(f.read(), name)
    funcs = {n.name for n in tree.body if isinstance(n, ast.FunctionDef)}
    assert 'generate_launch_description' in funcs
    declared = {c.args[0].value for c in ast.walk(tree) if isinstance(c, ast.Call)
                and getattr(c.func, 'id', '') == 'DeclareLaunchArgument'}
    wanted = {'robot.launch.py': {'namespace', 'use_sim_time', 'planner_params',
                                  'dynamics_params', 'detector_params', 'log_level'},
              'sim.launch.py': {'world', 'profile', 'real_time_factor', 'namespace'}}[name]
    assert wanted <= declared
    doc = ast.get_docstring(tree)
    for arg in wanted:
        assert arg in doc, arg


def test_setup_installs_both_launch_files_to_share():
    with open(os.path.join(ROOT, 'setup.py'), encoding='utf-8') as f:
        text = f.read()
    for name in FILES:
        assert f"'amphibious_planner/launch/{name}'" in text


def _launch_ros():
    try:
        import launch_ros  # noqa: F401
        return True
    except ImportError:
        return False


@pytest.mark.skipif(not _launch_ros(), reason='launch_ros is not on PyPI: needs an '
                    'apt-installed ROS 2 (the README says how the files were checked)')
def test_robot_launch_describes_three_nodes_in_the_namespace():
    from launch import LaunchContext
    from launch.launch_description_sources import PythonLaunchDescriptionSource
    source = PythonLaunchDescriptionSource(os.path.join(LAUNCH, 'robot.launch.py'))
    description = source.get_launch_description(LaunchContext())
    context = LaunchContext()
    context.launch_configurations.update({'namespace': 'fish1'})
    actions = []
    for entity in description.entities:     # the arguments' defaults, then the nodes
        actions += list(entity.visit(context) or [])
    assert sorted(a.node_executable for a in actions) == [
        'dynamics_server', 'environment_detector', 'planner']


def test_rviz_config_shows_the_planners_topics_in_odom_with_a_goal_tool():
    import yaml
    with open(os.path.join(ROOT, 'config', 'amphibious.rviz'), encoding='utf-8') as f:
        doc = yaml.safe_load(f)
    manager = doc['Visualization Manager']
    assert manager['Global Options']['Fixed Frame'] == 'odom'
    topics = {d['Class'].split('/')[-1]: d['Topic']['Value']
              for d in manager['Displays'] if 'Topic' in d}
    assert topics == {'Odometry': 'odom', 'Path': 'planner/plan',
                      'MarkerArray': 'planner/markers', 'LaserScan': 'scan',
                      'PointCloud2': 'obstacles'}
    goal = [t for t in manager['Tools'] if t['Class'].endswith('SetGoal')]
    assert goal and goal[0]['Topic']['Value'] == 'goal_pose'
