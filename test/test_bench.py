"""``bench step``: the suite runs and its output has the documented shape (no timings)."""

import csv
import json
import subprocess
import sys

KEYS = {'medium', 'points', 'rollouts', 'horizon_s', 'median_ms', 'p90_ms', 'p99_ms',
        'max_ms', 'reference_median_ms', 'speedup', 'same_command'}


def test_bench_step_quick_json_shape_and_files(tmp_path):
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'step',
                          '--quick', '--json', '--out', str(tmp_path), '--reps', '3'],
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
    assert doc['memory']['land_peak_mb_100k_points'] > 0
    with open(tmp_path / 'step.csv') as f:
        assert len(list(csv.DictReader(f))) == len(rows)
    assert (tmp_path / 'step.png').stat().st_size > 10_000


def test_bench_rejects_bad_arguments():
    out = subprocess.run([sys.executable, '-m', 'amphibious_planner.tools.bench', 'quality'],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "invalid choice: 'quality'" in out.stderr
