"""colcon builds the package into an install space that ROS tools and ros2 run accept."""

import os
import subprocess
import sys
import time

import pytest
import rclpy
from ros_harness import fresh_domain, InProcess, Processes, ros_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXECUTABLES = ('environment_detector', 'dynamics_server', 'planner', 'fish_sim', 'bringup',
               'simulate', 'paper')
PY = f'python{sys.version_info.major}.{sys.version_info.minor}'


@pytest.fixture(scope='module')
def install(tmp_path_factory):
    base = tmp_path_factory.mktemp('colcon')
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    out = subprocess.run([colcon, '--log-base', str(base / 'log'), 'build',
                          '--base-paths', ROOT, '--build-base', str(base / 'build'),
                          '--install-base', str(base / 'install'),
                          '--packages-select', 'amphibious_planner'],
                         capture_output=True, text=True, timeout=300, cwd=str(base))
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    return base / 'install' / 'amphibious_planner'


def test_layout_of_the_install_space(install):
    lib = install / 'lib' / 'amphibious_planner'
    for name in EXECUTABLES:
        assert (lib / name).is_file() and os.access(lib / name, os.X_OK), name
    share = install / 'share'
    assert (share / 'ament_index' / 'resource_index' / 'packages' /
            'amphibious_planner').is_file()
    assert (share / 'amphibious_planner' / 'package.xml').is_file()
    for f in ('robot.launch.py', 'sim.launch.py'):
        assert (share / 'amphibious_planner' / 'launch' / f).is_file(), f
    for f in ('planner.yaml', 'dynamics.yaml', 'environment_detector.yaml',
              'worlds/amphibious_demo.yaml', 'worlds/land_2d.yaml', 'amphibious.rviz'):
        assert (share / 'amphibious_planner' / 'config' / f).is_file(), f
    site = install / 'lib' / PY / 'site-packages' / 'amphibious_planner'
    assert (site / 'core' / 'hybrid.py').is_file()


def test_installed_executable_starts_a_node_on_the_graph(install, tmp_path):
    domain = fresh_domain()
    env = ros_env(domain)
    env['PYTHONPATH'] = os.pathsep.join([str(install / 'lib' / PY / 'site-packages'),
                                         env.get('PYTHONPATH', '')])
    env['AMENT_PREFIX_PATH'] = os.pathsep.join([str(install),
                                                env.get('AMENT_PREFIX_PATH', '')])
    procs = Processes(env)
    # fish_sim finds its default world through the ament index of the install space
    procs.start('fish_sim', [str(install / 'lib' / 'amphibious_planner' / 'fish_sim')],
                str(tmp_path))
    ros = InProcess(domain)
    try:
        probe = ros.add(rclpy.create_node('probe', context=ros.context))
        found = ros.spin_until(lambda: ('fish_sim', '/') in
                               probe.get_node_names_and_namespaces(), timeout=20.0)
        assert found, procs.tail('fish_sim')
        # the node is on the graph before its constructor ends (world, plant): wait for it
        deadline = time.monotonic() + 20.0
        while 'world amphibious_demo' not in open(procs.logs['fish_sim']).read() and \
                time.monotonic() < deadline:
            time.sleep(0.2)
        assert procs.alive()['fish_sim'] is None
        assert 'world amphibious_demo' in open(procs.logs['fish_sim']).read(), \
            procs.tail('fish_sim')
        # ... and it is the install space's code, not the source checkout's
        where = subprocess.run([sys.executable, '-c', 'import amphibious_planner.resources as '
                                'r; print(r.__file__); print(r.share_dir())'], env=env,
                               capture_output=True, text=True, cwd=str(tmp_path)).stdout
        assert where.splitlines() == [
            str(install / 'lib' / PY / 'site-packages' / 'amphibious_planner' /
                'resources.py'), str(install / 'share' / 'amphibious_planner')], where
    finally:
        codes = procs.kill_all()
        ros.close()
    assert codes['fish_sim'] in (0, -2)


def test_the_harness_finds_the_install_spaces_executables_through_the_ament_index(install):
    # as under `colcon test`: nothing of the package beside the interpreter or on PATH
    env = dict(os.environ, AMENT_PREFIX_PATH=str(install), PATH='/usr/bin:/bin')
    code = ('import sys; sys.path.insert(0, sys.argv[1]); import ros_harness as h; '
            'print(h._ament_executable("planner")); print(h._ament_executable("nothing"))')
    out = subprocess.run([sys.executable, '-c', code, os.path.join(ROOT, 'test')], env=env,
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [str(install / 'lib' / 'amphibious_planner' / 'planner'),
                                       'None']
