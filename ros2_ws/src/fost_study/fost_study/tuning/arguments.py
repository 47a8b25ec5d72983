"""The parser of ``scripts/tune`` (every controller's options in one) and its optimizer settings.

:func:`build_parser` lists the options of all optimizers and the search boxes of every
registered controller (``scripts/tune --help``); :func:`optimizer_spec` turns the parsed
options into the :class:`~fost_study.tuning.converged.OptimizerSpec` of the run, with errors
naming the flag. The run itself: :mod:`fost_study.tuning.cli`.
"""

from __future__ import annotations

import argparse
import textwrap
from pathlib import Path
from typing import Any

from fost_controller import registry

from fost_study.differential_evolution import STRATEGIES
from fost_study.executors import add_executor_arguments
from fost_study.readings import add_reading_arguments
from fost_study.tuning.converged import DEFAULT_OPTIMIZER, OPTIMIZERS, OptimizerSpec
from fost_study.tuning.errors import TuneError
from fost_study.tuning.objective import CHATTER_WEIGHT, OBJECTIVE_DELAY, OBJECTIVES
from fost_study.tuning.sensitivity import SENSITIVITY_PATTERNS
from fost_study.tuning.space import (
    BOUND_UNITS,
    BOUNDS_RATIONALE,
    DEFAULT_BOUNDS,
    SCALE_FIELDS,
    baseline_box,
)

__all__ = ['TUNE_BUDGET', 'build_parser', 'optimizer_spec']

#: Default episodes of one ``scripts/tune`` run (CMA-ES): a single tuning has no other runs to
#: fall back on, and doubling the protocol's 6,000 still improved every group's best.
TUNE_BUDGET = 12000


def _bounds_help() -> str:
    rows = []
    for f, (lo, hi) in DEFAULT_BOUNDS.items():
        scale = 'log10' if f in SCALE_FIELDS else 'linear'
        text = f'{f:<5} [{lo:g}, {hi:g}] {BOUND_UNITS[f]} ({scale}): {BOUNDS_RATIONALE[f]}'
        rows.append(textwrap.fill(text, 92, initial_indent='  ', subsequent_indent='        '))
    return '\n'.join(rows)


def _baseline_bounds_help() -> str:
    rows = [textwrap.fill('Search boxes of the baselines (natural units, every joint, searched '
                          'as log10; fixed, see their registry specs):', 94)]
    for c in registry.baseline_names():
        box = ', '.join(f'{f} [{lo:g}, {hi:g}]' for f, (lo, hi) in baseline_box(c).items())
        rows.append(textwrap.fill(f'{c}: {box}', 92, initial_indent='  ',
                                  subsequent_indent='        '))
    return '\n'.join(rows)


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of ``scripts/tune``."""
    controllers = registry.names()
    p = argparse.ArgumentParser(
        prog='scripts/tune',
        formatter_class=argparse.RawDescriptionHelpFormatter,
        description='Tune the gains of one controller (' + ', '.join(controllers) + ') on '
                    'the batched offline simulator with IPOP-CMA-ES (default), the paper\'s '
                    'cuckoo search (Yang & Deb 2009) or differential evolution; write a '
                    'controller_node params YAML and a JSON record (with the anytime curve: '
                    'best OBF against episodes).',
        epilog=textwrap.fill(
            'Default search bounds of the fuzzy controllers (natural units, every joint; kp, '
            'kd, kupd, kupi searched as log10, mu and lambda linearly; iostfpid fixes mu = '
            'lambda = 1 and searches 12 gains):', 94) + '\n' + _bounds_help() + '\n\n'
        + textwrap.fill(
            'Override with --bounds FILE.yaml ("kp: [10.0, 1e5]" per line, optionally under '
            '"bounds:") and/or --bound NAME=LO:HI (NAME: kp ... lambda for all joints, or kp1, '
            'lambda3 for one joint).', 94) + '\n\n' + _baseline_bounds_help() + '\n\n'
        + textwrap.fill(
            'Exit status: 0 done, 1 --apply failed, 2 bad arguments, 3 stopped by --stop-after, '
            '130 interrupted.', 94))
    p.add_argument('--controller', required=True, choices=controllers,
                   help='controller to tune: ' + ', '.join(controllers))
    p.add_argument('--out', required=True, type=Path, metavar='FILE.yaml',
                   help='params file to write (controller_node --ros-args --params-file)')
    p.add_argument('--record', type=Path, metavar='FILE.json',
                   help='tuning record (default: the --out path with suffix .json)')
    p.add_argument('--optimizer', choices=OPTIMIZERS, default=DEFAULT_OPTIMIZER,
                   help=f'{DEFAULT_OPTIMIZER} (default): IPOP-CMA-ES of the cma package '
                        "(--budget, --cma-popsize, ...); cuckoo: the paper's cuckoo search "
                        "(--iterations, --nests, ...); de: scipy's differential evolution "
                        '(--popsize, --generations, ...)')
    p.add_argument('--seed', type=int, default=0, help='optimizer seed (default 0)')
    p.add_argument('--seeds', default=None, metavar='0,1,2',
                   help='run several seeds (comma list or range 0-4; overrides --seed); the '
                        'record gets a convergence block: converged when >= 3 seeds agree '
                        'within 5 %% (max/min - 1); the YAML holds the best seed')
    cm = p.add_argument_group('CMA-ES (--optimizer cma, the default)')
    cm.add_argument('--budget', type=int, default=TUNE_BUDGET, metavar='EPISODES',
                    help='episodes of the run, restarts and --refine included (default '
                         f'{TUNE_BUDGET}: twice the protocol\'s per-run budget, at which no '
                         'group had converged)')
    cm.add_argument('--cma-popsize', type=int, default=24,
                    help='population of the first run, doubled at each restart (default 24)')
    cm.add_argument('--cma-sigma', type=float, default=0.25,
                    help='initial step as a fraction of the box width (default 0.25)')
    cm.add_argument('--restarts', type=int, default=9,
                    help='restarts with a doubled population after the first run (default 9)')
    cm.add_argument('--start', type=Path, default=None, metavar='GAINS.yaml',
                    help='start the first run from these gains (a controller_node params file, '
                         'e.g. config/fostfpid.yaml; scored first) instead of a random point: '
                         'with a small --cma-sigma and --restarts 0, a local search from them')
    cm.add_argument('--refine', type=int, default=0, metavar='EPISODES',
                    help='episodes kept at the end of --budget for a local CMA-ES from the best '
                         'point, step --refine-sigma (default 0: none)')
    cm.add_argument('--refine-sigma', type=float, default=0.005,
                    help='step of --refine as a fraction of the box width (default 0.005)')
    de = p.add_argument_group('differential evolution (--optimizer de)')
    de.add_argument('--popsize', type=int, default=10,
                    help='population per dimension (default 10; population popsize * D)')
    de.add_argument('--generations', type=int, default=200, help='max generations (default 200)')
    de.add_argument('--mutation', default='0.5:1.0', metavar='LO:HI',
                    help='dithered differential weight range (default 0.5:1.0)')
    de.add_argument('--recombination', type=float, default=0.7,
                    help='crossover probability (default 0.7)')
    de.add_argument('--de-tol', type=float, default=1e-6,
                    help="scipy's relative population-spread tolerance (default 1e-6)")
    de.add_argument('--strategy', choices=STRATEGIES, default='best1bin',
                    help='DE strategy (default best1bin)')
    cs = p.add_argument_group("the paper's cuckoo search (--optimizer cuckoo)")
    cs.add_argument('--iterations', type=int, default=100, help='max iterations (default 100)')
    cs.add_argument('--nests', type=int, default=25, help='number of nests (default 25)')
    cs.add_argument('--pa', type=float, default=0.25,
                    help='discovery probability (default 0.25)')
    cs.add_argument('--beta', type=float, default=1.5, help='Levy exponent (default 1.5)')
    cs.add_argument('--step-scale', type=float, default=0.01,
                    help="Yang's alpha0 of the Levy step (default 0.01)")
    cs.add_argument('--tol', type=float, default=1e-9,
                    help='stop when the best OBF is <= tol (default 1e-9)')
    p.add_argument('--bounds', type=Path, metavar='FILE.yaml', help='bounds file (see below)')
    p.add_argument('--bound', action='append', default=[], metavar='NAME=LO:HI',
                   help='override one bound (natural units); repeatable; after --bounds')
    p.add_argument('--gain-scale', choices=('log10', 'linear'), default='log10',
                   help='search kp, kd, kupd, kupi as log10 (default) or linearly')
    add_executor_arguments(p, default='thread')
    p.add_argument('--checkpoint', type=Path, metavar='FILE.npz',
                   help='rewrite a resumable checkpoint after every iteration')
    p.add_argument('--resume', action='store_true', help='continue from --checkpoint')
    p.add_argument('--stop-after', type=int, metavar='K',
                   help='stop after iteration K, leaving the checkpoint (exit status 3)')
    p.add_argument('--case', default='tracking',
                   help='study of the tuning case (default tracking, as the paper)')
    p.add_argument('--magnitude', type=float, default=0.0,
                   help='magnitude of a non-tracking --case (see simulator.STUDY_UNITS)')
    p.add_argument('--case-seed', type=int, default=0, help='sensor-noise seed of the case')
    p.add_argument('--duration', type=float, default=10.0, help='episode length, s (default 10)')
    p.add_argument('--apply', metavar='NODE',
                   help='push the result to this running controller node (set atomically)')
    p.add_argument('--apply-timeout', type=float, default=10.0, metavar='S',
                   help='timeout of each --apply service call (default 10 s)')
    p.add_argument('--yes', action='store_true',
                   help='--apply without asking (it shows current -> new gains and asks first)')
    p.add_argument('--objective', choices=OBJECTIVES, default='paper',
                   help="paper (default): the paper's OBF; deployable: OBF + W * mean over "
                        'links of max(0, TV ratio - 1), the torque total variation over that '
                        "of the reference's inverse dynamics (the record has both); delay: "
                        'OBF of the delay-free loop + OBF with the plant applying each torque '
                        f'{OBJECTIVE_DELAY} step late (two episodes a candidate; the gains '
                        'for an arm)')
    p.add_argument('--chatter-weight', type=float, default=CHATTER_WEIGHT, metavar='W',
                   help=f'weight W of the chatter penalty (default {CHATTER_WEIGHT:g})')
    p.add_argument('--sensitivity-patterns', type=int, default=SENSITIVITY_PATTERNS,
                   metavar='K', help='random sign patterns of the 1e-12 gain perturbation '
                   f'of the sensitivity figure (default {SENSITIVITY_PATTERNS}; 0: skip)')
    p.add_argument('--pick', choices=('best', 'eligible'), default='best',
                   help='best (default): the YAML holds the best point found; eligible: the '
                        'best point a run found with OBF sensitivity <= 1e-9 (non-chaotic) and '
                        'every torque-TV ratio <= 20, checked among its successive bests from '
                        'the best backwards (the shipping rule; the record lists the checks)')
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    add_reading_arguments(p)
    return p


def _cuckoo_settings(args: argparse.Namespace) -> Any:
    from fost_study.cuckoo_search import CuckooSettings

    try:
        return CuckooSettings(n_nests=args.nests, pa=args.pa, beta=args.beta,
                              step_scale=args.step_scale, max_iter=args.iterations,
                              tol=args.tol, seed=args.seed)
    except ValueError as exc:
        flag = {'n_nests': '--nests', 'max_iter': '--iterations', 'step_scale': '--step-scale'}
        msg = str(exc)
        for k, v in flag.items():
            msg = msg.replace(k, v)
        raise TuneError(msg) from None


def _de_settings(args: argparse.Namespace) -> Any:
    from fost_study.differential_evolution import DESettings

    lo, sep, hi = str(args.mutation).partition(':')
    try:
        mutation = (float(lo), float(hi)) if sep else (float(lo), float(lo))
    except ValueError:
        raise TuneError(f'--mutation {args.mutation!r}: expected LO:HI, e.g. 0.5:1.0') from None
    try:
        return DESettings(popsize=args.popsize, maxiter=args.generations, mutation=mutation,
                          recombination=args.recombination, tol=args.de_tol,
                          strategy=args.strategy)
    except ValueError as exc:
        msg = str(exc).replace('maxiter', '--generations').replace('popsize', '--popsize')
        raise TuneError(msg.replace('tol =', '--de-tol =')) from None


def _cma_settings(args: argparse.Namespace) -> Any:
    from fost_study.cma_es import CMASettings

    try:
        return CMASettings(popsize=args.cma_popsize, sigma0=args.cma_sigma,
                           max_evaluations=args.budget, max_restarts=args.restarts,
                           refine_evaluations=args.refine, refine_sigma=args.refine_sigma)
    except ValueError as exc:
        flag = {'max_evaluations': '--budget', 'refine_evaluations': '--refine',
                'refine_sigma': '--refine-sigma', 'popsize': '--cma-popsize',
                'sigma0': '--cma-sigma', 'max_restarts': '--restarts'}
        msg = str(exc)
        for k, v in flag.items():
            msg = msg.replace(k, v)
        raise TuneError(msg) from None


def optimizer_spec(args: argparse.Namespace) -> OptimizerSpec:
    """Return the optimizer and settings selected on the command line."""
    if args.optimizer == 'cma':
        return OptimizerSpec('cma', _cma_settings(args))
    if args.optimizer == 'cuckoo':
        return OptimizerSpec('cuckoo', _cuckoo_settings(args))
    return OptimizerSpec('de', _de_settings(args))
