"""
amphibious_planner.core is the planner alone: pure numpy/scipy.

Importing it never loads rclpy, matplotlib or MuJoCo, nor the simulator (``sim``), the
nodes or the tools; ``sim`` may use ``core``, never the other way round.
"""

import pkgutil
import subprocess
import sys

import amphibious_planner.core


def _loaded_by(package: str, names) -> str:
    code = ('import sys, importlib\n'
            f'for n in {list(names)!r}:\n'
            f'    importlib.import_module("{package}." + n)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "matplotlib", "rosidl_runtime_py", "std_msgs", "mujoco")\n'
            '       or m.startswith(("amphibious_planner.sim", "amphibious_planner.nodes",\n'
            '                         "amphibious_planner.tools"))]\n'
            'print(",".join(sorted(bad)))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    return out.stdout.strip()


def test_core_modules_import_neither_ros_nor_the_simulator_nor_the_tools():
    names = [m.name for m in pkgutil.iter_modules(amphibious_planner.core.__path__)]
    assert 'hybrid' in names and 'dynamic_window' in names
    assert _loaded_by('amphibious_planner.core', names) == ''


def test_simulator_modules_import_no_ros():
    import amphibious_planner.sim
    names = [m.name for m in pkgutil.iter_modules(amphibious_planner.sim.__path__)]
    assert 'world' in names and 'loop' in names
    code = ('import sys, importlib\n'
            f'for n in {names!r}:\n'
            '    importlib.import_module("amphibious_planner.sim." + n)\n'
            'print(",".join(m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "std_msgs", "amphibious_planner.nodes")))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ''


def test_rclpy_is_importable_in_this_environment():
    # The isolation test above would pass trivially if rclpy were not installed at all.
    out = subprocess.run([sys.executable, '-c', 'import rclpy; print("ok")'],
                         capture_output=True, text=True)
    assert out.stdout.strip() == 'ok', out.stderr


def test_robot_nodes_run_without_mujoco():
    # MuJoCo is an optional simulation dependency (setup.py's ``sim`` extra, package.xml's
    # conditional key): the three robot nodes must import and build without it.
    code = ('import sys\n'
            'sys.modules["mujoco"] = None   # any "import mujoco" now raises ImportError\n'
            'import amphibious_planner.nodes.planner, amphibious_planner.nodes.dynamics_server\n'
            'import amphibious_planner.nodes.environment_detector\n'
            'import amphibious_planner.nodes.fish_sim\n'
            'from amphibious_planner.sim.mjcf import MjcfError\n'
            'from amphibious_planner.sim.profiles import make_rig\n'
            'from amphibious_planner.sim.world import load_world\n'
            'from amphibious_planner.resources import world_path\n'
            'from amphibious_planner.core.config import medium_limits\n'
            'from amphibious_planner.core.parameters import DYNAMICS_SPECS, defaults\n'
            'w = load_world(world_path("amphibious_demo"))\n'
            'limits = medium_limits(defaults(DYNAMICS_SPECS))\n'
            'make_rig("ideal", w, limits)\n'
            'try:\n'
            '    make_rig("robot", w, limits)\n'
            'except MjcfError as e:\n'
            '    print("robot:", e)\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert 'robot: the robot profile needs MuJoCo' in out.stdout
    assert 'amphibious_planner[sim]' in out.stdout


def test_mujoco_is_an_optional_dependency_in_both_build_paths():
    import pathlib
    import xml.etree.ElementTree as ET
    root = pathlib.Path(__file__).resolve().parents[1]
    xml = ET.parse(root / 'package.xml').getroot()
    sim_keys = [e for e in xml.iter('exec_depend') if e.text == 'python3-mujoco-pip']
    assert len(sim_keys) == 1 and sim_keys[0].get('condition'), 'mujoco must be conditional'
    setup_text = (root / 'setup.py').read_text()
    assert "SIM = ['mujoco>=4,<5']" in setup_text and "'sim': SIM" in setup_text
    assert "install_requires=['setuptools']" in setup_text
