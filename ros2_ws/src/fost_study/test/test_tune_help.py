"""``scripts/tune --help`` is one parser: every optimizer's options and every controller's box."""

from __future__ import annotations

import re

from fost_controller import registry
from fost_study.tuning.arguments import build_parser
from fost_study.tuning.space import DEFAULT_BOUNDS, baseline_box


def _help() -> str:
    return re.sub(r'\s+', ' ', build_parser().format_help())


def test_help_lists_every_optimizers_options() -> None:
    """The options of CMA-ES, differential evolution and the cuckoo search are all listed."""
    text = _help()
    for flag in ('--budget', '--cma-popsize', '--restarts', '--refine', '--popsize',
                 '--generations', '--strategy', '--iterations', '--nests', '--pa', '--beta'):
        assert f'{flag} ' in text, flag


def test_help_lists_every_controllers_search_box() -> None:
    """Each fuzzy bound and each baseline's searched gain appears with its box in one help."""
    text = _help()
    for name, (lo, hi) in DEFAULT_BOUNDS.items():
        assert f'{name} [{lo:g}, {hi:g}]' in text, name
    for controller in registry.baseline_names():
        box = ', '.join(f'{f} [{lo:g}, {hi:g}]'
                        for f, (lo, hi) in baseline_box(controller).items())
        assert f'{controller}: {box}' in text, controller
