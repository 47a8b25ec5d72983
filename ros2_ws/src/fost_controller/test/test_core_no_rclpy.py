"""The numerical core needs no ROS: import it with rclpy and the node plumbing (and numba) blocked.

Runs in a subprocess so that the blocked modules do not leak into the test session.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

PKG_ROOT = Path(__file__).resolve().parents[1]
SRC = PKG_ROOT.parent

_IMPORT_ALL = """
import importlib, pkgutil, sys
for blocked in ('rclpy', 'fost_ros'):
    sys.modules[blocked] = None
import fost_controller.core as core
names = sorted(m.name for m in pkgutil.iter_modules(core.__path__))
for name in names:
    importlib.import_module('fost_controller.core.' + name)
loaded = {k.split('.')[0] for k, v in sys.modules.items() if v is not None}
assert not loaded & {'rclpy', 'fost_ros'}, loaded
print(','.join(names))
"""

_NO_NUMBA = """
import sys
sys.modules['numba'] = None
sys.modules['rclpy'] = None
import numpy as np
from fost_controller.core import controllers, fuzzy, gl, jit, metrics
assert not jit.HAVE_NUMBA
g = [controllers.JointGains(5.0, 0.05, 50.0, 100.0, 0.5, 0.5)] * 3
a = controllers.FostController(controllers.ControllerConfig(), g)
b = controllers.FostController(controllers.ControllerConfig(), g, backend='numpy')
for k in range(5):
    r = np.sin([0.1 * k, 0.2 * k, 0.3 * k]); y = 0.9 * r
    assert np.allclose(a.step(r, y).array, b.step(r, y).array, rtol=1e-12, atol=1e-12)
print('ok')
"""


def _run(code: str) -> subprocess.CompletedProcess[str]:
    paths = [str(PKG_ROOT), os.environ.get('PYTHONPATH', '')]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(paths))
    return subprocess.run(
        [sys.executable, '-c', code],
        capture_output=True,
        text=True,
        env=env,
        timeout=180,
        check=False,
    )


def test_every_core_module_imports_without_rclpy() -> None:
    """Every module in fost_controller.core imports with rclpy and fost_ros blocked."""
    proc = _run(_IMPORT_ALL)
    assert proc.returncode == 0, proc.stderr
    names = proc.stdout.strip().split(',')
    assert {'jit', 'controllers', 'fuzzy', 'gl', 'metrics'} <= set(names)


def test_controller_core_runs_without_numba() -> None:
    """With numba blocked the njit shim is a no-op and the kernel still matches numpy."""
    proc = _run(_NO_NUMBA)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == 'ok'
