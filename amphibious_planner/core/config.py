"""
Typed configuration from flat parameter values (the nodes' parameters or a YAML file).

The ROS nodes read one snapshot of their parameters per cycle and turn it into these
frozen structs with the same functions the offline tools use on ``config/*.yaml``.
"""

from dataclasses import dataclass, field
import math
from typing import Any, Dict, Mapping, Optional

import numpy as np

from .dynamic_window import DwaParams
from .dynamics import DynamicLimits, MEDIA
from .improved_field import ApfParams
from .medium_detector import DetectorParams
from .navigation_field import GuideParams
from .obstacles import ObstacleSet
from .parameters import (build, defaults, FILE_SPECS_BY_SECTION, load_params_file,
                         PLANNER_SPECS, resolve, spec_defaults, SPECS_BY_SECTION)
from .terrain import TerrainParams
from .tracking import TrackingParams


@dataclass(frozen=True)
@spec_defaults(PLANNER_SPECS)
class PlannerConfig:
    """Everything the planner needs besides the limits; built from the planner YAML."""

    apf: ApfParams = field(default_factory=ApfParams)
    dwa: DwaParams = field(default_factory=DwaParams)
    guide: GuideParams = field(default_factory=GuideParams)
    terrain: TerrainParams = field(default_factory=TerrainParams)
    tracking: TrackingParams = field(default_factory=TrackingParams)
    robot_radius: float
    goal_tolerance: float
    voxel_size: float
    land_height_band: float
    unreachable_after_s: float
    no_progress_timeout_s: float
    control_period: float = 1.0 / defaults(PLANNER_SPECS)['control_rate']

    def crop_radius(self, limits: DynamicLimits) -> float:
        """Obstacles beyond this distance cannot affect the APF or any rollout, m."""
        reach = math.hypot(limits.max_speed, limits.max_heave_speed) * self.dwa.horizon_s
        return (max(self.apf.rho0, reach + self.dwa.clearance_cap) + self.robot_radius
                + 2.0 * self.voxel_size)

    def obstacle_set(self, cloud: np.ndarray, centre: np.ndarray, radius: float,
                     planar: bool) -> ObstacleSet:
        """
        Return the planner's view of ``cloud`` within ``radius`` of ``centre``.

        Voxelised at ``voxel_size``, grouped at ``apf.obstacle_merge_distance``; on land
        (``planar``) the points within ``land_height_band`` of the centre's height,
        flattened onto it.
        """
        return ObstacleSet(cloud, self.voxel_size, self.apf.obstacle_merge_distance,
                           center=centre, crop_radius=radius,
                           plane_band=self.land_height_band if planar else None)


def planner_config(values: Mapping[str, Any]) -> PlannerConfig:
    """Build a :class:`PlannerConfig` from resolved planner parameters."""
    return PlannerConfig(apf=build(ApfParams, values, 'apf.'),
                         dwa=build(DwaParams, values, 'dwa.'),
                         guide=build(GuideParams, values, 'guide.'),
                         terrain=build(TerrainParams, values, 'terrain.'),
                         tracking=build(TrackingParams, values, 'tracking.'),
                         robot_radius=float(values['robot_radius']),
                         goal_tolerance=float(values['goal_tolerance']),
                         voxel_size=float(values['voxel_size']),
                         land_height_band=float(values['land_height_band']),
                         unreachable_after_s=float(values['unreachable_after_s']),
                         no_progress_timeout_s=float(values['no_progress_timeout_s']),
                         control_period=1.0 / float(values['control_rate']))


def medium_limits(values: Mapping[str, Any]) -> Dict[str, DynamicLimits]:
    """Per-medium :class:`DynamicLimits` from resolved dynamics parameters."""
    return {m: DynamicLimits.from_mapping(values, m + '.') for m in MEDIA}


def detector_params(values: Mapping[str, Any]) -> DetectorParams:
    """Build a :class:`DetectorParams` from resolved detector parameters."""
    return build(DetectorParams, values)


#: Rollout steps (candidates x horizon / rollout_dt) the window may evaluate per second of
#: control period: 200 000 a cycle at 10 Hz.  On the 2-core bench machine 60 000 steps
#: (2 000 rollouts over 3 s) cost 3.5 ms of a step with 10 000 points (``bench step``), so a
#: cycle at the budget spends about an eighth of its period on the window.
ROLLOUT_STEPS_PER_S = 2_000_000
#: Wavefront cells ((2 guide.radius / guide.resolution)^2) of one replan: the default grid
#: (6 400 cells) replans in about 4 ms; 50 000 (an 11 m radius at 10 cm) in about half a
#: 10 Hz period, which the node spends after the command is out.
GUIDE_CELL_BUDGET = 50_000


def compute_problems(cfg: PlannerConfig) -> Optional[str]:
    """
    Tell whether a configuration fits the compute budget of its control period.

    Each value may lie inside its declared range while the set as a whole cannot run in real
    time (200 x 200 candidates: 1.2 million rollout steps, a cycle of about a second); such
    a set is refused with the figures.  None when it fits.
    """
    d = cfg.dwa
    steps = max(1, int(round(d.horizon_s / d.rollout_dt)))
    budget = int(ROLLOUT_STEPS_PER_S * cfg.control_period)
    for where, candidates in (('land', d.v_samples * d.w_samples),
                              ('water', d.v_samples_3d * d.w_samples_3d * d.vz_samples)):
        if candidates * steps > budget:
            return (f'{where}: {candidates} rollouts x {steps} steps = {candidates * steps} '
                    f'exceeds the compute budget of {budget} rollout steps a cycle at '
                    f'{1.0 / cfg.control_period:g} Hz (fewer samples, a shorter '
                    'dwa.horizon_s or a longer dwa.rollout_dt)')
    g = cfg.guide
    if g.enabled:
        cells = int(math.ceil(2.0 * g.radius / g.resolution)) ** 2
        if cells > GUIDE_CELL_BUDGET:
            return (f'guide: {cells} wavefront cells (guide.radius {g.radius:g} m at '
                    f'guide.resolution {g.resolution:g} m) exceed the budget of '
                    f'{GUIDE_CELL_BUDGET} (a smaller radius or coarser cells)')
    return None


def planner_problems(cfg: PlannerConfig) -> Optional[str]:
    """Cross-field checks of a planner configuration, the compute budget too; None when usable."""
    problem = compute_problems(cfg)
    if problem:
        return problem
    d = cfg.dwa
    if d.heading_weight + d.distance_weight + d.velocity_weight <= 0.0:
        return 'dwa weights are all zero: nothing to choose a trajectory by'
    if d.rollout_dt > d.horizon_s:
        return f'dwa.rollout_dt ({d.rollout_dt}) exceeds dwa.horizon_s ({d.horizon_s})'
    if cfg.apf.virtual_goal_tolerance >= cfg.apf.virtual_goal_offset:
        return 'apf.virtual_goal_tolerance must be below apf.virtual_goal_offset'
    return None


def load_section(path: Optional[str], section: str, strict: bool = True) -> Dict[str, Any]:
    """
    Resolve one node's parameters from a YAML file (or the defaults when ``path`` is None).

    :param section: 'planner', 'dynamics_server' or 'environment_detector'.
    """
    specs = SPECS_BY_SECTION[section]
    values = load_params_file(path) if path else {}
    # the node-only parameters a file may hold are checked too, then left to the node
    checked = resolve(FILE_SPECS_BY_SECTION[section], values, path or '<defaults>',
                      strict=strict)
    return {s.name: checked[s.name] for s in specs}
