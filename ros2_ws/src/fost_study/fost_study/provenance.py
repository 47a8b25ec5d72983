"""Where a result came from: the source revision and the machine that computed it.

Stored in tuning records, study summaries and bag metadata so that a figure can be traced to
the code and the CPU that produced it (the chaotic loops of the fuzzy controllers make the last
digits CPU-dependent, ``docs/results.md``).
"""

from __future__ import annotations

import os
import platform
import subprocess
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ['machine', 'revision', 'source_checkout']


def source_checkout() -> Path | None:
    """Return the git checkout this package's source lives in, or None (an installed copy)."""
    here = Path(__file__).resolve().parent
    for p in (here, *here.parents):
        if (p / '.git').exists():
            return p
    return None


def revision() -> str:
    """Return ``<sha12>[-dirty]`` of the source checkout, or ``'unknown'`` outside one."""
    root = source_checkout()
    if root is None:
        return 'unknown'
    try:
        def git(*args: str) -> str:
            return subprocess.run(['git', '-C', str(root), *args], capture_output=True,
                                  text=True, check=True, timeout=10).stdout.strip()

        sha = git('rev-parse', '--short=12', 'HEAD')
        dirty = git('status', '--porcelain', '--untracked-files=no')
        return sha + ('-dirty' if dirty else '')
    except (OSError, subprocess.SubprocessError):
        return 'unknown'


def _cpu_model() -> str:
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.startswith('model name'):
                return line.split(':', 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or ''


def _numpy_simd() -> list[str]:
    """Return the SIMD extensions numpy dispatches to on this CPU (e.g. AVX512F, AVX2)."""
    try:
        from numpy._core._multiarray_umath import __cpu_features__ as feats
    except ImportError:  # pragma: no cover - older numpy layout
        return []
    return sorted(k for k, v in feats.items() if v)


def machine() -> dict[str, Any]:
    """CPU count and model, numpy's SIMD extensions, platform, load averages, versions."""
    info: dict[str, Any] = {
        'cpu_count': os.cpu_count(),
        'cpu_model': _cpu_model(),
        'numpy_simd': _numpy_simd(),
        'npy_disable_cpu_features': os.environ.get('NPY_DISABLE_CPU_FEATURES', ''),
        'platform': platform.platform(),
        'python': platform.python_version(),
        'numpy': np.__version__,
        'nice': os.nice(0),
    }
    try:
        import numba

        info['numba'] = numba.__version__
    except ImportError:
        info['numba'] = None
    try:
        info['load_average'] = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        info['load_average'] = None
    return info
