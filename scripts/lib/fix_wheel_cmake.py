"""Point the ROS 2 wheels' exported CMake targets at this venv's interpreter.

The ``ros-jazzy-*`` wheels are built in a manylinux image whose CPython lives in
``/opt/python/cp312-cp312``; about a dozen ``share/*/cmake/*.cmake`` files keep that path for the
Python include directory and numpy's include directory, and CMake's generate step rejects
non-existent include paths. This rewrites them to ``sysconfig``'s include directory and
``numpy.get_include()`` of the running interpreter. Idempotent.

Usage: ``python fix_wheel_cmake.py VENV``
"""

from __future__ import annotations

import sys
import sysconfig
from pathlib import Path

import numpy

OLD_PY_INCLUDE = '/opt/python/cp312-cp312/include/python3.12'
OLD_NP_INCLUDE = '/opt/python/cp312-cp312/lib/python3.12/site-packages/numpy/_core/include'


def main(argv: list[str]) -> int:
    """Rewrite the paths under ``argv[1]/share``; print how many files changed."""
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    share = Path(argv[1]) / 'share'
    if not share.is_dir():
        print(f'error: {share} does not exist (is the venv set up?)', file=sys.stderr)
        return 1
    new_py = sysconfig.get_paths()['include']
    new_np = numpy.get_include()
    changed = 0
    for path in share.glob('*/cmake/*.cmake'):
        text = path.read_text()
        if '/opt/python/cp312-cp312' not in text:
            continue
        path.write_text(text.replace(OLD_NP_INCLUDE, new_np).replace(OLD_PY_INCLUDE, new_py))
        changed += 1
    left = [p for p in share.glob('*/cmake/*.cmake') if '/opt/python/cp' in p.read_text()]
    if left:
        print(f'error: paths left unrewritten in {left}', file=sys.stderr)
        return 1
    print(f'[setup]   {changed} CMake files rewritten to {new_py} and {new_np}')
    return 0


if __name__ == '__main__':
    sys.exit(main(sys.argv))
