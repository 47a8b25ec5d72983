"""Pytest configuration for arm_sim: import the package from source when it is not installed."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

_PKG_ROOT = Path(__file__).resolve().parents[1]  # ros2_ws/src/arm_sim

if importlib.util.find_spec('arm_sim') is None:
    sys.path.insert(0, str(_PKG_ROOT))
