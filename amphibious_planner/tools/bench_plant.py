"""
``bench plant``: the robot profile's simulator speed, and the planner's step on its data.

How fast the plant and its sensors run without a planner, and what a planner step costs
on the lidar and sonar data they give.

Plant + sensors: per world, the MuJoCo fish is driven for ``seconds`` of simulated time by
a scripted command (surge with a slow weave, heave under water) at the 10 Hz control rate,
with odometry at 50 Hz and the lidar and the sonar at 10 Hz each, as ``simulate --profile
robot`` runs them; the real-time factor is simulated over wall time on this one process.
The sensor step: one 720-beam lidar sweep in the first BARN world (real or generated)
and one 2 048-beam sonar ping in an underwater forest, turned into planner input (mounts,
terrain filter) and planned on, timed per cycle.
"""

import math
import time
from typing import Callable, Dict, List, Optional

import numpy as np

from .bench_worlds import barn_keys, barn_world, generate
from .common import shipped_section
from ..core.config import medium_limits, planner_config
from ..core.hybrid import HybridPlanner
from ..core.sensor_points import scan_points
from ..resources import world_path
from ..sim.profiles import RobotRig
from ..sim.world import load_world


def _barn(barn: Optional[str]):
    return barn_world(barn, barn_keys(barn, 1)[0])


def _worlds(barn: Optional[str]) -> List:
    return [load_world(world_path('amphibious_demo')), generate('underwater_forest', 0),
            generate('shore_crossing', 0), generate('cluttered_forest', 0), _barn(barn)]


def _script(t: float, wet: bool) -> np.ndarray:
    """Return the scripted command: cruise with a slow weave; gentle heave under water."""
    return np.array([0.2 if wet else 0.12, 0.1 * math.sin(0.3 * t),
                     0.05 * math.sin(0.2 * t) if wet else 0.0])


def plant_speed(seconds: float, progress: Callable, barn: Optional[str]) -> List[Dict]:
    """Real-time factor of plant + sensors per world."""
    rows = []
    worlds = _worlds(barn)
    for i, world in enumerate(worlds):
        progress(i, len(worlds), world.name)
        rig = RobotRig(world, seed=0)
        dt = 0.1
        sensors = plant = 0.0
        for k in range(int(round(seconds / dt))):
            truth = rig.truth()
            t0 = time.perf_counter()
            rig.lidar.scan(truth)
            rig.sonar.ping(truth)
            t1 = time.perf_counter()
            rig.advance(_script(k * dt, truth.medium == 'water'), dt)
            t2 = time.perf_counter()
            sensors += t1 - t0
            plant += t2 - t1
        rows.append({'world': world.name, 'geoms': int(rig.plant.model.ngeom),
                     'sim_s': seconds, 'plant_wall_s': round(plant, 3),
                     'sensors_wall_s': round(sensors, 3),
                     'real_time_factor': round(seconds / (plant + sensors), 1),
                     'plant_only_factor': round(seconds / plant, 1)})
    progress(len(worlds), len(worlds), 'done')
    return rows


def sensor_step(reps: int, barn: Optional[str]) -> List[Dict]:
    """
    Planner work per sensor message, split as the planner node does it.

    *Ingest* is what the node does when a scan or a ping arrives (the mount, the memory
    cleared of what the beams saw through, the terrain filter, the obstacle set built
    ahead of the cycle: ``prepare_obstacles``); the *step*
    is its control cycle on that set (``plan`` and the work put off until after the
    command, ``finish_cycle``), what its diagnostics report as ``cycle_ms``; per message
    the two add up to the *total*.
    """
    values = shipped_section('planner')
    cfg = planner_config(values)
    limits = medium_limits(shipped_section('dynamics_server'))
    land_world = _barn(barn)
    cases = (('land', land_world, 'lidar'), ('water', generate('underwater_forest', 0), 'sonar'))
    rows = []
    for medium, world, sensor in cases:
        rig = RobotRig(world, seed=0)
        ingest, step, points = [], [], []
        planner = HybridPlanner(cfg)
        planner.set_goal(world.goal)
        for k in range(reps):
            truth = rig.truth()
            o = rig.odometry
            if sensor == 'lidar':
                spec = rig.lidar.spec
                raw = scan_points(rig.lidar.scan(truth), spec.angle_min,
                                  spec.angle_increment, spec.range_min, spec.range_max)
                frame = rig.lidar.mount.frame
            else:
                raw = rig.sonar.ping(truth)
                frame = rig.sonar.mount.frame
            t = 0.1 * k
            t0 = time.perf_counter()
            pts, origin = rig.frames.to_odom(frame, raw, o.position, o.rotation)
            planner.clear_seen_through(pts, origin, o.position, medium)
            pts = planner.terrain_filter(pts, origin, o.position, o.rotation, medium, t,
                                         planar_scan=sensor == 'lidar')
            planner.prepare_obstacles(pts, o.position, medium, limits[medium], t)
            t1 = time.perf_counter()
            res = planner.plan(rig.state(), pts, medium, limits[medium], t)
            planner.finish_cycle()
            t2 = time.perf_counter()
            ingest.append(1e3 * (t1 - t0))
            step.append(1e3 * (t2 - t1))
            points.append(len(raw))
            rig.advance(res.command, 0.1)
        a, b = np.array(step), np.array(ingest)
        rows.append({'medium': medium, 'world': world.name, 'sensor': sensor,
                     'beams': 720 if sensor == 'lidar' else 2048,
                     'points_median': int(np.median(points)),
                     'median_ms': round(float(np.median(a)), 3),
                     'p90_ms': round(float(np.percentile(a, 90)), 3),
                     'p99_ms': round(float(np.percentile(a, 99)), 3),
                     'ingest_median_ms': round(float(np.median(b)), 3),
                     'total_median_ms': round(float(np.median(a + b)), 3),
                     'total_p99_ms': round(float(np.percentile(a + b, 99)), 3),
                     'cycles': reps})
    return rows


def run_plant(quick: bool, progress: Callable, barn: Optional[str] = None) -> Dict:
    """
    Run the plant suite; return its JSON-ready result.

    :param barn: the BARN file, or None for the generated BARN worlds.
    """
    speed = plant_speed(20.0 if quick else 60.0, progress, barn)
    step = sensor_step(50 if quick else 300, barn)
    return {'plant': speed, 'sensor_step': step,
            'figures': {'slowest_real_time_factor': min(r['real_time_factor'] for r in speed),
                        'lidar_step_median_ms': step[0]['median_ms'],
                        'sonar_step_median_ms': step[1]['median_ms'],
                        'lidar_total_median_ms': step[0]['total_median_ms'],
                        'sonar_total_median_ms': step[1]['total_median_ms']}}
