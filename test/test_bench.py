"""``bench step``: the suite runs and its output has the documented shape (no timings)."""

import csv
import json
import math
import subprocess
import sys
import time

from ros_harness import fresh_domain, ros_env

KEYS = {'medium', 'points', 'rollouts', 'horizon_s', 'median_ms', 'p90_ms', 'p99_ms',
        'max_ms', 'reference_median_ms', 'speedup', 'same_command'}


def test_bench_step_quick_json_shape_and_files(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'step',
                          '--quick', '--json', '--out', str(tmp_path), '--reps', '1'],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    rows = doc['step']
    assert {(r['medium'], r['points'], r['rollouts']) for r in rows} >= {
        ('land', 1000, 400), ('water', 10000, 2000)}
    for r in rows:
        assert KEYS <= set(r), set(r) ^ KEYS
        assert r['median_ms'] > 0 and r['p99_ms'] >= r['median_ms']
        if r['reference_median_ms'] is not None:
            # the reference and the fast window agree on every compared input
            assert r['same_command'] is True and r['speedup'] > 0
    assert doc['figures']['all_same_command'] is True
    # 8 crossing objects, tracked (after the tracks are confirmed) and timed against the
    # same planner without tracking
    assert [r['medium'] for r in doc['moving']] == ['land', 'water']
    for r in doc['moving']:
        assert r['movers'] == 8 and r['tracked_mean'] >= 6.0, r
        assert r['cycle_median_ms'] > 0 and r['untracked_total_median_ms'] > 0
        assert math.isfinite(r['extra_cycle_ms']) and math.isfinite(r['extra_total_ms'])
        assert doc['figures'][f'{r["medium"]}_extra_cycle_ms_8_moving'] == r['extra_cycle_ms']
    assert doc['memory']['land_peak_mb_100k_points'] > 0
    with open(tmp_path / 'step.csv') as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    with open(tmp_path / 'step_moving.csv') as f:
        assert len(list(csv.DictReader(f))) == 2
    assert (tmp_path / 'step.png').stat().st_size > 10_000


def test_bench_refuses_an_output_folder_it_cannot_write_before_running(tmp_path):
    blocker = tmp_path / 'a_file'
    blocker.write_text('')
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality',
                          '--out', str(blocker / 'out')],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and 'cannot create the folder' in out.stderr, out.stderr
    assert time.monotonic() - t0 < 30.0                # refused, not run


def test_bench_rejects_bad_arguments():
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'speed'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "invalid choice: 'speed'" in out.stderr
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'step',
                          '--reps', '0'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and '--reps must be >= 1' in out.stderr
    for extra, message in ((['--current', 'nan'], '--current must be a speed'),
                           (['--current', '-0.1'], '--current must be a speed'),
                           (['--methods', 'dwa'], '--methods must name hybrid'),
                           (['--methods', 'hybrid,teleport'], '--methods must name hybrid')):
        out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench',
                              'quality', '--barn', '0'] + extra,
                             capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and message in out.stderr, (extra, out.stderr)
        assert len(out.stderr.strip().splitlines()) == 1


def test_bench_quality_json_shape_and_files(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality',
                          '--json', '--out', str(tmp_path), '--families',
                          'goal_beside_obstacle,u_trap', '--per-family', '1', '--barn', '1',
                          '--barn-data', 'generated', '--steps', '400', '--profile', 'both',
                          '--quick'],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    # three worlds: four methods in the ideal profile, the two with a plant in the robot one
    assert doc['runs'] == 3 * (4 + 2) and doc['profiles'] == ['robot', 'ideal']
    assert doc['barn_source'] == 'generated'
    keys = {'family', 'method', 'profile', 'worlds', 'success_rate', 'collision_rate',
            'path_ratio_median', 'path_ratio_p90', 'time_to_goal_median_s',
            'min_clearance_m', 'contacts', 'max_penetration_m', 'odometry_error_p90_m',
            'virtual_goals_mean'}
    groups = {(s['family'], s['method'], s['profile']) for s in doc['summary']}
    for fam in ('goal_beside_obstacle', 'u_trap', 'barn', 'all_families'):
        for m in ('traditional_apf', 'improved_apf', 'dwa', 'hybrid'):
            assert (fam, m, 'ideal') in groups
        for m in ('dwa', 'hybrid'):
            assert (fam, m, 'robot') in groups
    for s in doc['summary']:
        assert keys <= set(s) and 0.0 <= s['success_rate'] <= 1.0
    assert set(doc['figures']) >= {'robot', 'ideal'}
    with open(tmp_path / 'quality_runs.csv') as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 18 and all(float(r['shortest_m']) > 0 for r in rows)
    for png in ('quality_success.png', 'quality_path_ratio.png'):
        assert (tmp_path / png).stat().st_size > 10_000
    bad = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality',
                          '--families', 'volcano'], capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'unknown families' in bad.stderr
    bad = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality',
                          '--barn-data', str(tmp_path / 'none.npz')],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2 and 'BARN data not found' in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1


def test_bench_quality_runs_the_moving_family_with_and_without_prediction(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality',
                          '--json', '--out', str(tmp_path), '--families', 'moving',
                          '--per-family', '1', '--barn', '0', '--profile', 'ideal',
                          '--methods', 'hybrid', '--quick'],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert doc['runs'] == 3
    assert {(s['family'], s['method']) for s in doc['summary']} == {
        ('moving', 'hybrid'), ('moving', 'hybrid_water_only'), ('moving', 'hybrid_static')}
    moving = doc['figures']['ideal']['moving']
    assert set(moving) == {'hybrid', 'hybrid_water_only', 'hybrid_static'}
    assert all(0.0 <= moving[m]['success_rate'] <= 1.0 for m in moving)


def test_bench_plant_quick_json_shape_and_files(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'plant',
                          '--quick', '--json', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    assert len(doc['plant']) >= 4
    for r in doc['plant']:
        assert r['real_time_factor'] > 0 and r['plant_only_factor'] >= r['real_time_factor']
        assert r['geoms'] > 0
    assert {r['sensor'] for r in doc['sensor_step']} == {'lidar', 'sonar'}
    for r in doc['sensor_step']:
        assert r['points_median'] > 0 and 0 < r['median_ms'] <= r['p99_ms']
        assert 0 < r['ingest_median_ms'] < r['total_median_ms'] <= r['total_p99_ms']
    assert set(doc['figures']) == {'slowest_real_time_factor', 'lidar_step_median_ms',
                                   'sonar_step_median_ms', 'lidar_total_median_ms',
                                   'sonar_total_median_ms'}
    for key in ('plant', 'sensor_step'):
        with open(tmp_path / f'{key}.csv') as f:
            assert [r['world'] for r in csv.DictReader(f)] == [r['world'] for r in doc[key]]


def test_bench_loop_json_shape_files_and_no_stray_processes(tmp_path):
    env = ros_env(fresh_domain())
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'loop',
                          '--quick', '--cycles', '40', '--json', '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=240, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    doc = json.loads(out.stdout)            # node logs must not reach stdout
    rows = doc['loop']
    assert {r['rate_hz'] for r in rows} == {10.0, 20.0}
    for r in rows:
        assert r['points'] == 10_000 and r['cycles'] == 40
        assert r['answered'] + r['dropped_cycles'] == r['cycles']
        assert r['answered'] > 0
        assert 0 < r['latency_p50_ms'] <= r['latency_p99_ms'] <= r['latency_max_ms']
        # the Python callback runs after the DDS reader received the command
        assert r['callback_latency_p50_ms'] >= r['latency_p50_ms']
        assert r['callback_dropped_cycles'] >= 0 and r['late_publishes'] >= 0
        assert r['host_steal_ms'] >= 0 or math.isnan(r['host_steal_ms'])
        assert set(r['cpu_share']) >= {'planner', 'dynamics_server', 'environment_detector'}
        assert r['final_status'] in ('tracking', 'escaping_local_minimum')
        # a loaded host may let odometry go stale for a cycle: the bench reports it
        assert set(r['statuses']) <= {'tracking', 'escaping_local_minimum',
                                      'odometry_stale'}, r['statuses']
        assert all(c in (0, -2, -15) for c in r['exit_codes'].values()), r['exit_codes']
    assert set(doc['figures']) >= {'latency_p99_ms_max', 'dropped_cycles_20hz'}
    with open(tmp_path / 'loop.csv') as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    assert (tmp_path / 'loop_latency.png').stat().st_size > 10_000
    assert 'planner' in (tmp_path / 'loop_nodes.log').read_text()


def test_results_are_printed_when_the_files_cannot_be_written(tmp_path, capsys, monkeypatch):
    from amphibious_planner.tools import bench, bench_quality

    def disk_full(*args, **kwargs):
        raise OSError(28, 'No space left on device')
    monkeypatch.setattr(bench_quality, 'plot_quality', disk_full)
    rc = bench.main(['quality', '--profile', 'ideal', '--families', 'goal_beside_obstacle',
                     '--per-family', '1', '--barn', '0', '--steps', '20', '--methods',
                     'hybrid', '--workers', '1', '--json', '--out', str(tmp_path)])
    out = capsys.readouterr()
    result = json.loads(out.out.strip().splitlines()[-1])
    assert rc == 1 and result['runs'] == 1 and 'No space left' in result['artefact_error']
    assert 'could not write the output of quality' in out.err
