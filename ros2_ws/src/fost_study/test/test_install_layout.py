"""Workspace layout: every console script is installed where `ros2 run` looks for it."""

from __future__ import annotations

import ast
import os
import re
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2]
INSTALL = SRC.parent / 'install'


def console_scripts(package: str) -> list[tuple[str, str]]:
    """Return (executable, 'module:function') pairs declared in a package's setup.py."""
    tree = ast.parse((SRC / package / 'setup.py').read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == 'console_scripts':
                    entries = ast.literal_eval(value)
                    return [tuple(s.strip() for s in e.split('=')) for e in entries]
    raise AssertionError(f'{package}/setup.py declares no console_scripts')


#: Command-line tools (not nodes): executable -> module (the experiment package's, and the
#: controller package's ros2 param stand-in).
#: The searches start through ``console_main`` (a restart with pinned numerics, then ``main``).
TOOLS = {'run_graph': 'fost_study.run_graph:main', 'run_study': 'fost_study.run_study:main',
         'tune': 'fost_study.tune:console_main', 'analyze': 'fost_study.analysis.cli:main',
         'reproduce': 'fost_study.reproduce:main', 'param': 'fost_controller.param_cli:main',
         'tune_campaign': 'fost_study.tune_campaign:console_main',
         'delay_robustness': 'fost_study.delay_robustness:main',
         'tune_live': 'fost_study.tune_live:main'}


@pytest.mark.parametrize('package', ['arm_sim', 'fost_controller', 'fost_study'])
def test_executables_where_ros2_run_looks(package: str) -> None:
    """install/<pkg>/lib/<pkg>/<exe> exists, is executable and names the declared entry point."""
    scripts = console_scripts(package)
    assert scripts, package
    for exe, target in scripts:
        path = INSTALL / package / 'lib' / package / exe
        assert path.is_file(), f'{path} missing: run scripts/setup'
        assert os.access(path, os.X_OK), f'{path} is not executable'
        module, func = target.split(':')
        module_file = SRC / package / Path(*module.split('.')).with_suffix('.py')
        assert module_file.is_file(), f'{module_file} missing for {exe}'
        if exe in TOOLS:
            assert target == TOOLS[exe], target
            assert re.search(r'^def main\(argv', module_file.read_text(), re.M), module_file
            continue
        # nodes, and the processes that host nodes (graph_container, driver_host)
        assert exe.endswith(('_node', '_container', '_host')), f'{exe}: named <role>_node'
        assert module == f'{package}.{exe}' and func == 'main', target
        assert re.search(r'^def main\(args(: [^=]+)? ?= ?None\)', module_file.read_text(), re.M), (
            f'{module_file}: main(args=None)')


@pytest.mark.parametrize('package', ['fost_ros', 'arm_sim', 'fost_controller', 'fost_study',
                                     'fost_msgs'])
def test_package_share_and_index(package: str) -> None:
    """Each package is registered in the ament index and installs its package.xml to share/."""
    assert (INSTALL / package / 'share' / package / 'package.xml').is_file()
    index = INSTALL / package / 'share' / 'ament_index' / 'resource_index' / 'packages' / package
    assert index.exists(), index
