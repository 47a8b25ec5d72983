"""Entry point of ``scripts/tune`` (console script ``tune``); the tuner: :mod:`fost_study.tuning`.

The public names of the tuner's modules are re-exported here for the callers of
``fost_study.tune``.
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

from fost_study.tuning import cli
from fost_study.tuning.apply import apply_to_node
from fost_study.tuning.converged import (
    ConvergedResult,
    OptimizerSpec,
    convergence,
    tune_converged,
)
from fost_study.tuning.errors import (
    EXIT_APPLY_FAILED,
    EXIT_INTERRUPTED,
    EXIT_STOPPED,
    EXIT_USAGE,
    StopRequestedError,
    TuneError,
)
from fost_study.tuning.objective import SpaceObjective, make_space_objective
from fost_study.tuning.progress import Progress
from fost_study.tuning.records import resimulate, vector_gains, write_params_yaml
from fost_study.tuning.space import (
    BOUND_UNITS,
    BOUNDS_RATIONALE,
    DEFAULT_BOUNDS,
    FIELDS,
    IOSTFPID_FIXED,
    SCALE_FIELDS,
    SearchSpace,
    build_space,
    load_bounds_file,
    natural_vector,
    param_names,
    parse_bound,
)

__all__ = [
    'BOUNDS_RATIONALE',
    'ConvergedResult',
    'OptimizerSpec',
    'BOUND_UNITS',
    'DEFAULT_BOUNDS',
    'EXIT_APPLY_FAILED',
    'EXIT_INTERRUPTED',
    'EXIT_STOPPED',
    'EXIT_USAGE',
    'FIELDS',
    'IOSTFPID_FIXED',
    'SCALE_FIELDS',
    'Progress',
    'SearchSpace',
    'SpaceObjective',
    'StopRequestedError',
    'TuneError',
    'apply_to_node',
    'build_parser',
    'build_space',
    'convergence',
    'load_bounds_file',
    'main',
    'make_space_objective',
    'natural_vector',
    'param_names',
    'parse_bound',
    'resimulate',
    'tune_converged',
    'vector_gains',
    'write_params_yaml',
]

build_parser = cli.build_parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` (default ``sys.argv[1:]``), tune, return the exit status.

    ``--controller pid`` or ``computed_torque`` tunes a baseline
    (:mod:`fost_study.tuning.baselines`); the fuzzy controllers go to :mod:`.tuning.cli`.
    """
    args = list(sys.argv[1:] if argv is None else argv)
    if _baseline_requested(args):
        from fost_study.tuning import baselines

        return baselines.main(args)
    return cli.main(argv)


def _baseline_requested(args: Sequence[str]) -> bool:
    from fost_controller.core.gains import BASELINES

    for i, a in enumerate(args):
        value = a.split('=', 1)[1] if a.startswith('--controller=') else (
            args[i + 1] if a == '--controller' and i + 1 < len(args) else None)
        if value is not None:
            return value in BASELINES
    return False


if __name__ == '__main__':
    sys.exit(main())
