"""amphibious_planner.core is pure numpy/scipy: importing it never loads rclpy."""

import pkgutil
import subprocess
import sys

import amphibious_planner.core


def test_core_modules_do_not_import_rclpy_or_matplotlib():
    names = [m.name for m in pkgutil.iter_modules(amphibious_planner.core.__path__)]
    assert 'hybrid' in names and 'dynamic_window' in names
    code = ('import sys, importlib\n'
            f'for n in {names!r}:\n'
            '    importlib.import_module("amphibious_planner.core." + n)\n'
            'bad = [m for m in sys.modules if m.split(".")[0] in '
            '("rclpy", "matplotlib", "rosidl_runtime_py", "std_msgs")]\n'
            'print(",".join(bad))\n')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == '', f'core pulled in: {out.stdout.strip()}'


def test_rclpy_is_importable_in_this_environment():
    # The isolation test above would pass trivially if rclpy were not installed at all.
    out = subprocess.run([sys.executable, '-c', 'import rclpy; print("ok")'],
                         capture_output=True, text=True)
    assert out.stdout.strip() == 'ok', out.stderr
