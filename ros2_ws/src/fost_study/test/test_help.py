"""Every front end's ``--help`` names every controller of the project's one list.

The list is :func:`fost_controller.registry.names`. Each tool is run as a user runs it
(``scripts/<tool> --help``, all at once); its help must exit 0, name each controller (as a
word: ``pid`` inside ``fostfpid`` does not count) and never speak of three controllers. The
defaults behind the words are checked against the parsers: ``run_study`` runs them all by
default, ``run_graph`` accepts each one.
"""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest
from fost_controller import registry

ROOT = Path(__file__).resolve().parents[4]
#: Tools that take a controller (``analyze`` reads whatever a bag holds).
WITH_CONTROLLERS = ('run_graph', 'run_study', 'tune', 'reproduce', 'demo')
TOOLS = (*WITH_CONTROLLERS, 'analyze')


@pytest.fixture(scope='module')
def helps() -> dict[str, tuple[int, str]]:
    """``{tool: (exit status, stdout + stderr)}`` of ``scripts/<tool> --help``."""
    env = dict(os.environ, MPLBACKEND='Agg', COLUMNS='100')
    procs = {t: subprocess.Popen([str(ROOT / 'scripts' / t), '--help'], stdout=subprocess.PIPE,
                                 stderr=subprocess.STDOUT, text=True, env=env)
             for t in TOOLS}
    return {t: (p.wait(timeout=120), p.stdout.read()) for t, p in procs.items()}


def _names(text: str, name: str) -> bool:
    return re.search(rf'(?<![A-Za-z_]){re.escape(name)}(?![A-Za-z_])', text,
                     re.IGNORECASE) is not None


@pytest.mark.parametrize('tool', WITH_CONTROLLERS)
def test_help_lists_every_controller(helps: dict, tool: str) -> None:
    """``scripts/<tool> --help`` exits 0 and names every controller of the registry."""
    code, text = helps[tool]
    assert code == 0, text[-2000:]
    missing = [c for c in registry.names() if not _names(text, c)]
    assert not missing, f'{tool} --help does not name {missing}'


@pytest.mark.parametrize('tool', TOOLS)
def test_help_never_speaks_of_three_controllers(helps: dict, tool: str) -> None:
    """No help says 'three controllers' or '3 controllers' while five run."""
    code, text = helps[tool]
    assert code == 0, text[-2000:]
    assert not re.search(r'\b(three|3)\s+controllers\b', text, re.IGNORECASE), tool


def test_defaults_behind_the_words() -> None:
    """run_study runs every controller by default; run_graph's --controller takes each one."""
    from fost_study.run_graph import make_parser
    from fost_study.run_study import parse_args

    args = parse_args(['tracking', '--out', 'x'])
    assert args.controllers.split(',') == list(registry.names())
    action = next(a for a in make_parser()._actions if '--controller' in a.option_strings)
    assert tuple(action.choices) == registry.names()
