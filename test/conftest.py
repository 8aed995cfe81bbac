"""Shared fixtures: shipped config and worlds, resolved once per session."""

import os

from amphibious_planner.core.config import load_section
from amphibious_planner.resources import config_path
from hypothesis import settings
import pytest

# Property tests draw from a fixed seed: a CI failure reproduces on every machine.
settings.register_profile('repeatable', derandomize=True)
settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'repeatable'))

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
WORLDS = os.path.join(ROOT, 'config', 'worlds')


def world_file(name: str) -> str:
    """Path of a shipped world."""
    return os.path.join(WORLDS, name + '.yaml')


def shipped_worlds():
    """Names of every shipped world."""
    return sorted(f[:-5] for f in os.listdir(WORLDS) if f.endswith('.yaml'))


@pytest.fixture(scope='session')
def params():
    """Load the three parameter sections exactly as the tools do."""
    return {
        'planner': load_section(config_path('planner.yaml'), 'planner'),
        'dynamics': load_section(config_path('dynamics.yaml'), 'dynamics_server'),
        'detector': load_section(config_path('environment_detector.yaml'),
                                 'environment_detector'),
    }
