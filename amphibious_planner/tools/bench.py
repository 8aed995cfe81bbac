"""
``bench``: benchmarks with numbers, CSV and plots (speed targets live here, not in tests).

    bench step|quality|plant|loop|all [--quick] [--json] [--out DIR] [suite options]

``step`` (:mod:`bench_step`): the hybrid planner step timed against the textbook dynamic
window.  ``quality`` (:mod:`bench_quality`): success, collisions and path ratio of the
methods on seeded world families and BARN, in the robot and/or the ideal profile.
``plant`` (:mod:`bench_plant`): the robot profile's simulator speed and the planner's step
on lidar and sonar data.  ``loop`` (:mod:`bench_loop`): odometry -> cmd_vel latency of the
real nodes over DDS.  ``all`` runs them in turn and prints one object with a key per suite.
``--quick`` makes each suite end within about a minute.  Plots need matplotlib (the
``tools`` extra).
"""

import json
import os
import platform
import sys
import time
from typing import Dict, List, Optional

import numpy as np

from .common import (ArgumentParser, fail, progress, require_matplotlib, UsageError,
                     write_csv)


def build_parser() -> ArgumentParser:
    """Build the command-line interface."""
    p = ArgumentParser(prog='bench', description='Planner benchmarks.')
    p.add_argument('suite', choices=['step', 'quality', 'loop', 'plant', 'all'],
                   help='which suite to run (all: step, plant, quality and loop in turn)')
    p.add_argument('--profile', choices=['robot', 'ideal', 'both'], default='robot',
                   help='quality: simulation profile (both: side by side on the same '
                        'worlds)')
    p.add_argument('--quick', action='store_true', help='a preset that ends within a minute')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--out', default='bench_out', help='folder for CSV and PNG output')
    p.add_argument('--reps', type=int, default=None,
                   help='step: repetitions per configuration, each timing 5 consecutive cycles')
    p.add_argument('--per-family', type=int, default=None,
                   help='quality: worlds per family (default 50, --quick 1)')
    p.add_argument('--barn', type=int, default=None,
                   help='quality: BARN worlds (default all 250, --quick 1)')
    p.add_argument('--barn-data', default=None,
                   help='quality, plant: the BARN worlds, a barn_train.npz or "generated" '
                        '(default: $AMPHIBIOUS_BARN, else shared/benchmarks/barn/ beside '
                        'the checkout, else generated)')
    p.add_argument('--steps', type=int, default=None,
                   help='quality: step budget per run, 0.1 s each (default 3000)')
    p.add_argument('--families', default=None,
                   help='quality: comma-separated families (default: all; --quick: four)')
    p.add_argument('--methods', default=None,
                   help='quality: comma-separated methods (default: every method of the '
                        'profile)')
    p.add_argument('--current', type=float, default=0.0,
                   help='quality: water current across every start-goal line, m/s (the '
                        'robot profile feels it; default 0)')
    p.add_argument('--workers', type=int, default=os.cpu_count() or 1,
                   help='quality: worker processes (default: one per core)')
    p.add_argument('--cycles', type=int, default=None,
                   help='loop: measured cycles per configuration (default 1000, --quick 150)')
    return p


def _print_step(result: Dict) -> None:
    for r in result['step']:
        print(f'{r["medium"]:5s} {r["points"]:>7d} pts {r["rollouts"]:>5d} rollouts: '
              f'median {r["median_ms"]:8.2f} ms  p99 {r["p99_ms"]:8.2f} ms  '
              f'reference {r["reference_median_ms"]} ms  speed-up {r["speedup"]}  '
              f'same command {r["same_command"]}')
    for r in result['moving']:
        print(f'{r["medium"]:5s} {r["movers"]} moving objects ({r["tracked_mean"]} tracked): '
              f'cycle median {r["cycle_median_ms"]} ms against {r["untracked_cycle_median_ms"]}'
              f' ms untracked (+{r["extra_cycle_ms"]} ms); with the ingest (tracks, obstacle '
              f'set) {r["total_median_ms"]} against {r["untracked_total_median_ms"]} ms '
              f'(+{r["extra_total_ms"]} ms)')
    print('memory:', result['memory'])


def _print_quality(result: Dict) -> None:
    for s in result['summary']:
        print(f'{s["family"]:22s} {s["method"]:16s} {s["profile"]:6s} n={s["worlds"]:3d} '
              f'success '
              f'{s["success_rate"]:.2f} collisions {s["collision_rate"]:.2f} path ratio '
              f'{s["path_ratio_median"]} (p90 {s["path_ratio_p90"]}) time '
              f'{s["time_to_goal_median_s"]} s  min clearance {s["min_clearance_m"]}  '
              f'contacts {s["contacts"]}  virtual goals {s["virtual_goals_mean"]}')


def _print_plant(result: Dict) -> None:
    for r in result['plant']:
        print(f'{r["world"]:24s} {r["geoms"]:4d} geoms: plant + sensors '
              f'{r["real_time_factor"]:6.1f}x real time (plant alone '
              f'{r["plant_only_factor"]:6.1f}x)')
    for r in result['sensor_step']:
        print(f'{r["medium"]:5s} {r["sensor"]} ({r["beams"]} beams, {r["points_median"]} '
              f'returns): step median {r["median_ms"]} ms p99 {r["p99_ms"]} ms; with the '
              f'ingest (clearing, terrain filter, obstacle set) {r["total_median_ms"]} ms')


def _print_loop(result: Dict) -> None:
    for r in result['loop']:
        print(f'{r["medium"]:5s} {r["rate_hz"]:4g} Hz {r["points"]} pts: latency p50 '
              f'{r["latency_p50_ms"]} ms p99 {r["latency_p99_ms"]} ms max '
              f'{r["latency_max_ms"]} ms (at the Python callback: p99 '
              f'{r["callback_latency_p99_ms"]} ms); dropped {r["dropped_cycles"]}/'
              f'{r["cycles"]}; CPU share {r["cpu_share"]}; host steal {r["host_steal_ms"]} ms')


def _run_suite(suite: str, args) -> Dict:
    if suite == 'quality':
        from .bench_quality import quality_suite
        result = quality_suite(args)
        printer = _print_quality
    elif suite == 'loop':
        from .bench_loop import loop_suite
        result = loop_suite(args)
        printer = _print_loop
    elif suite == 'plant':
        from .bench_plant import run_plant
        from .bench_worlds import barn_data_arg
        result = run_plant(args.quick, progress, barn_data_arg(args.barn_data))
        result['files'] = [write_csv(result[key], os.path.join(args.out, f'{key}.csv'))
                           for key in ('plant', 'sensor_step')]
        printer = _print_plant
    else:
        from .bench_step import run_step, write_step_outputs
        result = run_step(args.quick, args.reps, False)   # progress goes to stderr
        result['files'] = write_step_outputs(result, args.out)
        printer = _print_step
    if not args.json:
        printer(result)
        print('figures:', result['figures'])
        print('written:', ', '.join(result['files']))
    return result


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``bench`` executable."""
    args = build_parser().parse_args(argv)
    try:
        if args.reps is not None and args.reps < 1:
            raise UsageError('--reps must be >= 1')
        if args.cycles is not None and args.cycles < 10:
            raise UsageError('--cycles must be >= 10')
        # before the run, not after an hour of it
        try:
            os.makedirs(args.out, exist_ok=True)
        except OSError as e:
            raise UsageError(f'--out {args.out}: cannot create the folder ({e.strerror})') \
                from None
        if not os.access(args.out, os.W_OK):
            raise UsageError(f'--out {args.out}: the folder is not writable')
        require_matplotlib('bench')         # every suite writes its plot
    except UsageError as e:
        fail('bench', e)
    t0 = time.perf_counter()
    suites = ('step', 'plant', 'quality', 'loop') if args.suite == 'all' else (args.suite,)
    parts = {}
    for suite in suites:
        ts = time.perf_counter()
        try:
            parts[suite] = _run_suite(suite, args)
        except UsageError as e:
            fail('bench', e)
        parts[suite]['wall_time_s'] = round(time.perf_counter() - ts, 1)
    result = parts[suites[0]] if len(suites) == 1 else dict(parts)
    result['machine'] = {'python': platform.python_version(), 'numpy': np.__version__,
                         'cpu': platform.processor() or platform.machine(),
                         'cores': os.cpu_count()}
    result['wall_time_s'] = round(time.perf_counter() - t0, 1)
    result['suite'] = args.suite
    result['quick'] = args.quick
    if args.json:
        print(json.dumps(result))
    failed = [f'{name}: {part["artefact_error"]}' for name, part in parts.items()
              if part.get('artefact_error')]
    for line in failed:
        sys.stderr.write(f'bench: error: could not write the output of {line}\n')
    return 1 if failed else 0


if __name__ == '__main__':
    sys.exit(main())
