"""Pytest configuration: make ``fost_controller`` and ``arm_sim`` importable from the source tree.

Each package directory is put on ``sys.path`` only if the package cannot be imported already
(for example from a colcon install or an editable install), so an installed copy wins.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[2]  # ros2_ws/src

for _name, _path in (('fost_controller', _SRC / 'fost_controller'), ('arm_sim', _SRC / 'arm_sim')):
    if importlib.util.find_spec(_name) is None and _path.is_dir():
        sys.path.insert(0, str(_path))
