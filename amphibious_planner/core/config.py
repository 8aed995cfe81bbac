"""
Typed configuration from flat parameter values (the nodes' parameters or a YAML file).

The ROS nodes read one snapshot of their parameters per cycle and turn it into these
frozen structs with the same functions the offline tools use on ``config/*.yaml``.
"""

from typing import Any, Dict, Mapping, Optional

from .dynamic_window import DwaParams
from .dynamics import DynamicLimits, MEDIA
from .hybrid import PlannerConfig
from .improved_field import ApfParams
from .medium_detector import DetectorParams
from .navigation_field import GuideParams
from .parameters import (build, FILE_SPECS_BY_SECTION, load_params_file, resolve,
                         SPECS_BY_SECTION)
from .terrain import TerrainParams


def planner_config(values: Mapping[str, Any]) -> PlannerConfig:
    """Build a :class:`PlannerConfig` from resolved planner parameters."""
    return PlannerConfig(apf=build(ApfParams, values, 'apf.'),
                         dwa=build(DwaParams, values, 'dwa.'),
                         guide=build(GuideParams, values, 'guide.'),
                         terrain=build(TerrainParams, values, 'terrain.'),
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


def planner_problems(cfg: PlannerConfig) -> Optional[str]:
    """Cross-field checks of a planner configuration; None when usable."""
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
