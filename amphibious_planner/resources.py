"""
Where the installed configuration lives: ``share/amphibious_planner`` or the source tree.

Order: a source checkout the package is imported from (editable installs, tests), the
ament index (colcon install or apt), then ``<prefix>/share/amphibious_planner`` of the
running interpreter (pip install).
"""

import os
import sys
from typing import Optional

PACKAGE = 'amphibious_planner'


def share_dir() -> str:
    """Return the package's share directory (the folder holding ``config/``)."""
    source = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    if os.path.isfile(os.path.join(source, 'package.xml')) and \
            os.path.isdir(os.path.join(source, 'config')):
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        path = get_package_share_directory(PACKAGE)
        if os.path.isdir(os.path.join(path, 'config')):
            return path
    except Exception:  # noqa: B902 - not installed through ament: fall through
        pass
    return os.path.join(sys.prefix, 'share', PACKAGE)


def config_path(*parts: str) -> str:
    """Return the path of a file below ``config/``."""
    return os.path.join(share_dir(), 'config', *parts)


def world_path(name_or_path: Optional[str]) -> str:
    """Resolve ``--world``: an existing path, or a shipped world's name (with or without .yaml)."""
    if name_or_path is None:
        name_or_path = 'amphibious_demo'
    if os.path.exists(name_or_path):
        return name_or_path
    name = name_or_path if name_or_path.endswith('.yaml') else name_or_path + '.yaml'
    return config_path('worlds', name)
