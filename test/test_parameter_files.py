"""config/*.yaml: generated from the specs, listing every parameter each node declares."""

from amphibious_planner.core.config import load_section
from amphibious_planner.core.parameters import (FILE_SPECS_BY_SECTION, load_params_file,
                                                OFFLINE_SPECS, PARAMETER_FILES,
                                                render_parameter_file)
from amphibious_planner.resources import config_path
import pytest
import yaml


def _declared(section):
    # what the node declares, from the node module itself (rclpy imports, no node runs)
    if section == 'planner':
        from amphibious_planner.nodes.planner import NODE_SPECS
    elif section == 'dynamics_server':
        from amphibious_planner.nodes.dynamics_server import NODE_SPECS
    else:
        from amphibious_planner.nodes.environment_detector import NODE_SPECS
    return NODE_SPECS


@pytest.mark.parametrize('section', sorted(PARAMETER_FILES))
def test_each_shipped_file_is_its_rendering_and_names_every_declared_parameter(section):
    name = PARAMETER_FILES[section][0]
    with open(config_path(name), encoding='utf-8') as f:
        text = f.read()
    assert text == render_parameter_file(section), \
        f'config/{name} is stale: python -m amphibious_planner.core.parameters --write config'
    in_file = set(load_params_file(config_path(name)))
    declared = {s.name for s in _declared(section)}
    written_by_node = {n for n in declared if n.startswith('active.')}
    empty_lists = {s.name for s in _declared(section) if s.kind == 'strings' and not s.default}
    offline = {s.name for s in OFFLINE_SPECS} if section == 'planner' else set()
    assert not declared & offline       # the node does not declare the tools' parameters
    assert in_file == (declared - written_by_node - empty_lists) | offline
    for s in FILE_SPECS_BY_SECTION[section]:
        assert s.description in text
        if s.low is not None:
            assert f'[{s.low:g} .. {s.high:g}]' in text, s.name


def test_rendered_values_are_the_given_ones_and_checked():
    text = render_parameter_file('planner', {'apf.k_att': 20.0, 'odom_timeout': 0.5})
    doc = yaml.safe_load(text)['/**']['ros__parameters']
    assert doc['apf']['k_att'] == 20.0 and doc['odom_timeout'] == 0.5
    with pytest.raises(ValueError, match='odom_timeout'):
        render_parameter_file('planner', {'odom_timeout': -1.0})


def test_offline_tools_accept_a_file_with_the_nodes_own_parameters(tmp_path):
    path = tmp_path / 'planner.yaml'
    path.write_text(render_parameter_file('planner', {'odom_timeout': 0.5, 'apf.k_att': 18.0}))
    values = load_section(str(path), 'planner')
    assert values['apf.k_att'] == 18.0 and 'odom_timeout' not in values
    path.write_text(render_parameter_file('planner').replace('odom_timeout: 0.25',
                                                             'odom_timeout: -2.0'))
    with pytest.raises(ValueError, match='odom_timeout'):
        load_section(str(path), 'planner')


def test_the_structs_take_every_default_from_the_specs():
    from dataclasses import fields
    from amphibious_planner.core.dynamic_window import DwaParams
    from amphibious_planner.core.config import PlannerConfig
    from amphibious_planner.core.improved_field import ApfParams
    from amphibious_planner.core.medium_detector import DetectorParams
    from amphibious_planner.core.navigation_field import GuideParams
    from amphibious_planner.core.parameters import (defaults, DETECTOR_SPECS, PLANNER_SPECS,
                                                    spec_defaults)
    from amphibious_planner.core.terrain import TerrainParams
    default = defaults(PLANNER_SPECS + OFFLINE_SPECS + DETECTOR_SPECS)
    for cls, prefix in ((ApfParams, 'apf.'), (DwaParams, 'dwa.'), (GuideParams, 'guide.'),
                        (TerrainParams, 'terrain.'), (DetectorParams, '')):
        made = cls()
        for f in fields(cls):
            assert getattr(made, f.name) == default[prefix + f.name], f.name
    cfg = PlannerConfig()
    assert cfg.robot_radius == default['robot_radius']
    assert cfg.control_period == 1.0 / default['control_rate']
    assert cfg.dwa == DwaParams() and cfg.apf == ApfParams()

    class Stray:
        __annotations__ = {'no_such_parameter': float}
    with pytest.raises(TypeError, match='no_such_parameter'):
        spec_defaults(PLANNER_SPECS)(Stray)
