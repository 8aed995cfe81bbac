"""
``simulate``: one offline closed loop without ROS (README, "Run").

    simulate --world FILE --method {traditional_apf,improved_apf,dwa,hybrid}
             [--profile {robot,ideal}] [--json] [--plot OUT.png] [--seed N] [--params FILE]

``--profile robot`` (the default) runs the MuJoCo plant with the lidar, the sonar, drifting
odometry and the world's current; ``ideal`` the planner's own kinematic model with a
shadow-free sensor (the paper's setting; the point-robot APF methods run only there).

Prints a human summary, or with ``--json`` one JSON object (keys in the README, "Run",
plus a few more).  Exit 0 whenever the run itself worked, reached or not; 2 for a bad world file,
parameter file or argument, with a one-line error.
"""

import json
import sys
from typing import List, Optional

from .common import (add_config_arguments, ArgumentParser, check_output_file, fail,
                     load_configs, load_world_arg, UsageError, write_plot)
from ..sim.loop import METHODS, POINT_METHODS, simulate, SimulationSettings
from ..sim.mjcf import MjcfError
from ..sim.profiles import PROFILES


def build_parser() -> ArgumentParser:
    """Build the command-line interface."""
    p = ArgumentParser(prog='simulate', description=__doc__.split('\n\n')[0].strip('`'))
    p.add_argument('--world', default=None,
                   help='world file, or the name of a shipped world (default: amphibious_demo)')
    p.add_argument('--method', choices=METHODS, default='hybrid')
    p.add_argument('--profile', choices=PROFILES, default='robot',
                   help='robot (default): MuJoCo plant, lidar and sonar, drifting odometry; '
                        'ideal: the kinematic model and a shadow-free sensor')
    p.add_argument('--json', action='store_true', help='print one JSON object')
    p.add_argument('--plot', metavar='OUT.png', default=None, help='write a trajectory plot')
    p.add_argument('--seed', type=int, default=0, help='seed of sensor and pressure noise')
    p.add_argument('--max-time', type=float, default=None, metavar='S',
                   help='simulated time budget, s (default: 4x straight line at 0.13 m/s '
                        '+ 60 s)')
    p.add_argument('--transition-steps', type=int, default=None, metavar='N',
                   help='override dynamics transition_steps (paper: 0 or 20)')
    p.add_argument('--sensor-range', type=float, default=3.0, metavar='M')
    p.add_argument('--sensor-noise', type=float, default=0.0, metavar='M',
                   help='std of obstacle point noise, m')
    p.add_argument('--pressure-noise', type=float, default=0.0, metavar='PA',
                   help='std of pressure noise, Pa')
    add_config_arguments(p)
    return p


def main(argv: Optional[List[str]] = None) -> int:
    """Entry point of the ``simulate`` executable."""
    args = build_parser().parse_args(argv)
    try:
        for name in ('max_time', 'sensor_range'):
            v = getattr(args, name)
            if v is not None and not 0 < v < 1e9:
                raise UsageError(f'--{name.replace("_", "-")} must be a finite number > 0, '
                                 f'got {v}')
        for name in ('sensor_noise', 'pressure_noise'):
            v = getattr(args, name)
            if not 0 <= v < 1e9:
                raise UsageError(f'--{name.replace("_", "-")} must be a finite number >= 0, '
                                 f'got {v}')
        if not 0 <= args.seed < 2 ** 63:
            raise UsageError(f'--seed must be a non-negative integer, got {args.seed}')
        check_output_file('--plot', args.plot)
        if args.transition_steps is not None and args.transition_steps < 0:
            raise UsageError('--transition-steps must be >= 0')
        if args.profile != 'ideal' and args.method in POINT_METHODS:
            raise UsageError(f'--method {args.method} moves a point robot: use it with '
                             '--profile ideal')
        world = load_world_arg(args.world)
        cfg = load_configs(args)
    except UsageError as e:
        fail('simulate', e)
    settings = SimulationSettings(max_time_s=args.max_time, sensor_range=args.sensor_range,
                                  sensor_noise_std=args.sensor_noise,
                                  pressure_noise_std=args.pressure_noise, seed=args.seed,
                                  transition_steps=args.transition_steps,
                                  profile=args.profile)
    try:
        result = simulate(world, args.method, cfg['planner'], cfg['dynamics'],
                          cfg['detector'], settings)
    except MjcfError as e:
        fail('simulate', e)
    summary = result.summary()

    def plot():
        from .plotting import plot_run
        plot_run(world, result, args.plot)
    plotted = write_plot(summary, args.plot, plot)
    if args.json:
        print(json.dumps(summary))
    else:
        outcome = 'goal reached' if summary['reached'] else 'goal NOT reached'
        print(f'{world.name} / {args.method} ({args.profile} profile, {summary["plant"]} '
              f'plant): {outcome} (status {summary["status"]}), '
              f'collided={summary["collided"]}, '
              f'path {summary["path_length_m"]} m in {summary["sim_time_s"]} s simulated '
              f'({summary["steps"]} steps, {summary["mean_step_ms"]} ms/step), '
              f'min clearance {summary["min_clearance_m"]} m, '
              f'medium switches {summary["medium_switches"]}, '
              f'virtual goals {summary["virtual_goals"]}, contacts {summary["contacts"]}, '
              f'odometry error {summary["odometry_error_m"]} m')
        if args.plot and plotted:
            print(f'plot written to {args.plot}')
    if not plotted:
        sys.stderr.write(f'simulate: error: could not write the plot {summary["plot_error"]}\n')
    return 0 if plotted else 1


if __name__ == '__main__':
    sys.exit(main())
