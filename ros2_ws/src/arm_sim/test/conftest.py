"""Pytest configuration: import the workspace's packages from source when not installed.

Each package directory is put on ``sys.path`` only if the package cannot be imported already
(for example from a colcon install), so an installed copy wins.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[2]  # ros2_ws/src

for _name in ('arm_sim', 'fost_ros'):
    _path = _SRC / _name
    if importlib.util.find_spec(_name) is None and _path.is_dir():
        sys.path.insert(0, str(_path))
