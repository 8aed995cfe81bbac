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
