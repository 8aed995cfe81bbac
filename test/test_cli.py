"""The ``simulate`` executable: JSON contract, every shipped world and method, errors."""

import json
import os
import subprocess
import sys

from conftest import shipped_worlds, world_file
import pytest

KEYS = {'reached': bool, 'collided': bool, 'min_clearance_m': float, 'path_length_m': float,
        'steps': int, 'sim_time_s': float, 'wall_time_s': float, 'mean_step_ms': float,
        'medium_switches': int, 'status': str, 'profile': str, 'plant': str, 'contacts': int,
        'max_penetration_m': float, 'odometry_error_m': float}
METHODS = ['traditional_apf', 'improved_apf', 'dwa', 'hybrid']
POINT = ('traditional_apf', 'improved_apf')
#: every method in each profile it runs in: the point-robot methods in the ideal one only
RUNS = [(m, 'ideal') for m in METHODS] + [(m, 'robot') for m in METHODS if m not in POINT]


def profile_args(method):
    return ['--profile', 'ideal'] if method in POINT else []


def simulate(*args, timeout=300):
    return subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.simulate', *args],
                          capture_output=True, text=True, timeout=timeout)


def simulate_here(capsys, *args):
    """Run ``simulate``'s main in this process (the same code without a process start)."""
    from amphibious_planner.tools.simulate import main
    try:
        code = main(list(args))
    except SystemExit as e:
        code = e.code
    out = capsys.readouterr()
    return subprocess.CompletedProcess(args, code, out.out, out.err)


@pytest.mark.parametrize('world', shipped_worlds())
@pytest.mark.parametrize('method, profile', RUNS)
def test_json_output_on_every_shipped_world_method_and_profile(
        world, method, profile, capsys):
    # the executable itself on the demo world; the same main in this process elsewhere
    run = simulate if world == 'amphibious_demo' else \
        (lambda *a: simulate_here(capsys, *a))
    out = run('--world', world_file(world), '--method', method, '--profile', profile,
              '--json', '--max-time', '5')
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert len(lines) == 1
    doc = json.loads(lines[0])
    for key, kind in KEYS.items():
        assert key in doc, key
        assert isinstance(doc[key], kind) or (kind is float and isinstance(doc[key], int))
    assert doc['method'] == method and not doc['collided'] and doc['contacts'] == 0
    assert (doc['profile'], doc['plant']) == \
        (profile, 'mujoco' if profile == 'robot' else 'kinematic')


def test_point_robot_methods_need_the_ideal_profile():
    out = simulate('--world', 'paper_case1', '--method', 'improved_apf')
    assert out.returncode == 2
    assert out.stderr.strip() == ('simulate: error: --method improved_apf moves a point '
                                  'robot: use it with --profile ideal')


def test_plot_is_written(tmp_path):
    png = tmp_path / 'run.png'
    out = simulate('--world', 'paper_case4', '--method', 'improved_apf', '--profile', 'ideal',
                   '--plot', str(png))
    assert out.returncode == 0, out.stderr
    assert png.stat().st_size > 10_000
    assert 'paper_case4 / improved_apf (ideal profile, kinematic plant): goal reached ' \
        '(status reached)' in out.stdout


def test_a_plot_that_cannot_be_written_after_the_run_keeps_the_run(
        tmp_path, capsys, monkeypatch):
    from amphibious_planner.tools import plotting

    def disk_full(*args):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(plotting, 'plot_run', disk_full)
    from amphibious_planner.tools.simulate import main
    rc = main(['--world', 'paper_case4', '--method', 'improved_apf', '--profile', 'ideal',
               '--json', '--plot', str(tmp_path / 'run.png')])
    out = capsys.readouterr()
    summary = json.loads(out.out)
    assert rc == 1 and summary['reached'] is True
    assert 'No space left on device' in summary['plot_error'] and 'plot' not in summary
    assert 'could not write the plot' in out.err


@pytest.mark.parametrize('args, words', [
    (['--method', 'teleport'], "invalid choice: 'teleport'"),
    (['--world', 'no_such_world'], 'cannot read'),
    (['--max-time', '-3'], '--max-time must be a finite number > 0'),
    (['--max-time', 'inf'], '--max-time must be a finite number > 0'),
    (['--max-time', 'soon'], 'invalid float value'),
    (['--seed', '-1'], '--seed must be a non-negative integer'),
    (['--sensor-noise', 'inf'], '--sensor-noise must be a finite number >= 0'),
    (['--pressure-noise', 'nan'], '--pressure-noise must be a finite number >= 0'),
    (['--plot', '/nonexistent/dir/run.png'], 'does not exist'),
    (['--plot', 'run.txt'], 'must end in .png'),
])
def test_bad_arguments_exit_2_with_one_line(args, words):
    out = simulate(*args)
    assert out.returncode == 2
    err = out.stderr.strip().splitlines()
    assert len(err) == 1 and words in err[0], out.stderr


@pytest.mark.parametrize('option, content, words', [
    ('--world', b'\xff\xfe\x00garbage\x80', 'not UTF-8 text (byte 0xff at offset 0)'),
    ('--world', 'name: x # caf\xe9\n'.encode('latin-1'), 'not UTF-8 text'),
    ('--world', ('a: ' + '[' * 20000 + ']' * 20000).encode(), 'nested too deeply'),
    ('--params', b'/**:\n  ros__parameters: 5\n', 'ros__parameters must be a mapping'),
    ('--params', b'/**:\n  ros__parameters: [1, 2]\n', 'got list'),
    ('--params', b'\x00\xff\x80', 'not UTF-8 text'),
    ('--params', ('a: ' + '[' * 20000 + ']' * 20000).encode(), 'nested too deeply'),
])
def test_hostile_files_exit_2_with_one_line_naming_the_file(tmp_path, option, content, words):
    path = tmp_path / 'hostile.yaml'
    path.write_bytes(content)
    out = simulate(option, str(path), '--profile', 'ideal', '--max-time', '1')
    assert out.returncode == 2, out.stderr
    err = out.stderr.strip().splitlines()
    assert len(err) == 1 and words in err[0] and 'hostile.yaml' in err[0], out.stderr


def test_broken_world_file_exits_2_naming_the_key(tmp_path):
    bad = tmp_path / 'bad.yaml'
    bad.write_text('start: {position: [0, 0, 0]}\ngoal: {position: [1, 0, 0]}\n'
                   'obstacles:\n  - {type: sphere, center: [0.5, 0, 0], radius: 0.1, '
                   'colour: red}\n')
    out = simulate('--world', str(bad))
    assert out.returncode == 2
    assert out.stderr.strip() == ('simulate: error: bad.yaml: obstacles[0].colour: unknown '
                                  'key (allowed: center, motion, radius, type)')


@pytest.mark.parametrize('water, words', [
    ('{polygon: [[5, -5], [20, -5], [20, 5], [5, 5]], current: [0.05, .nan, 0]}',
     'water.current[1]: expected a finite number'),
    ('{polygon: [[5, -5], [20, -5], [20, 5], [5, 5]], current: [0.05, 0]}',
     'water.current: expected a list of 3 numbers'),
    ('{polygon: [[3, -5], [10, -5], [6, 0], [10, 5], [3, 5]]}',
     'the MuJoCo plant needs a convex shoreline'),
])
def test_worlds_the_robot_profile_cannot_use_exit_2_with_one_line(tmp_path, water, words):
    bad = tmp_path / 'pool.yaml'
    bad.write_text('start: {position: [0, 0, 0]}\ngoal: {position: [4.5, 0, -0.5]}\n'
                   f'water: {water}\n')
    out = simulate('--world', str(bad), '--json')
    assert out.returncode == 2, out.stdout
    err = out.stderr.strip().splitlines()
    assert len(err) == 1 and words in err[0] and 'pool.yaml' in err[0], out.stderr


def test_out_of_range_parameter_file_exits_2(tmp_path):
    bad = tmp_path / 'planner.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    apf:\n      k_att: -3.0\n')
    out = simulate('--world', 'paper_case1', '--params', str(bad))
    assert out.returncode == 2
    assert 'apf.k_att: -3.0 is below the minimum 0.0' in out.stderr
    bad.write_text('/**:\n  ros__parameters:\n    dwa:\n      heading_weight: 0.0\n'
                   '      distance_weight: 0.0\n      velocity_weight: 0.0\n')
    out = simulate('--world', 'paper_case1', '--params', str(bad))
    assert out.returncode == 2 and 'weights are all zero' in out.stderr


UNSEEN = {
    'no_obstacles': 'start: {position: [0, 0, 0]}\ngoal: {position: [3, 4, 0]}\n',
    'points_3d_water': (
        'start: {position: [8, 0, -1.0]}\ngoal: {position: [12, 0, -2.0]}\n'
        'obstacles:\n  - {type: points, points: [[10, 1, -1.5], [10, 1.1, -1.5], '
        '[10, 0.9, -1.5], [10, 1, -1.4]]}\n'
        'water: {polygon: [[5, -5], [20, -5], [20, 5], [5, 5]], depth: 3.0}\n'),
    'goal_next_to_wall': (
        'start: {position: [0, 0, 0]}\ngoal: {position: [4, 0, 0], tolerance: 0.2}\n'
        'robot: {radius: 0.25}\nobstacles:\n  - {type: cylinder, center: [4.6, 0], '
        'radius: 0.3}\n'),
}


@pytest.mark.parametrize('name', sorted(UNSEEN))
def test_unseen_worlds_run_for_every_method(name, tmp_path, capsys):
    path = tmp_path / f'{name}.yaml'
    path.write_text(UNSEEN[name])
    for method, profile in RUNS:
        out = simulate_here(capsys, '--world', str(path), '--method', method, '--profile',
                            profile, '--json')
        assert out.returncode == 0, out.stderr
        doc = json.loads(out.stdout)
        assert not doc['collided']
        if method in ('improved_apf', 'hybrid'):
            assert doc['reached'], (method, profile, doc)


def test_environment_has_no_ros_needed():
    # simulate runs without any ROS environment variables or DDS.
    env = {k: v for k, v in os.environ.items() if not k.startswith('ROS_')}
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.simulate',
                          '--world', 'paper_case1', '--method', 'improved_apf', '--profile',
                          'ideal', '--json'],
                         capture_output=True, text=True, env=env, timeout=120)
    assert out.returncode == 0 and json.loads(out.stdout)['reached']


def test_a_plot_without_matplotlib_is_refused_before_the_run(tmp_path, monkeypatch, capsys):
    # a robot install has no matplotlib (the tools extra): say how to get it, exit 2
    from amphibious_planner.tools import bench, simulate
    monkeypatch.setitem(sys.modules, 'matplotlib', None)    # import matplotlib fails
    with pytest.raises(SystemExit) as e:
        simulate.main(['--world', 'amphibious_demo', '--method', 'hybrid', '--profile', 'ideal',
                       '--plot', str(tmp_path / 'run.png')])
    assert e.value.code == 2
    err = capsys.readouterr().err
    assert 'plots need matplotlib' in err and 'amphibious_planner[tools]' in err
    with pytest.raises(SystemExit) as e:
        bench.main(['step', '--quick', '--out', str(tmp_path)])
    assert e.value.code == 2 and 'plots need matplotlib' in capsys.readouterr().err
