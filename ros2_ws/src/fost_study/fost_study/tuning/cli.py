"""Command line of ``scripts/tune``: parse, tune (CMA-ES by default), write, apply.

See :mod:`fost_study.tuning` for the search space, the outputs and the exit statuses.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shlex
import sys
import textwrap
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fost_controller import registry
from fost_controller.params_file import gains_block

from fost_study.differential_evolution import STRATEGIES
from fost_study.executors import add_executor_arguments, open_executor
from fost_study.pinned_numerics import pinned_state
from fost_study.provenance import machine, revision
from fost_study.readings import (
    AS_PRINTED,
    ReadingError,
    add_reading_arguments,
    reading_from_args,
    simulation_config,
)
from fost_study.tuning.apply import apply_to_node, ask_terminal
from fost_study.tuning.converged import (
    DEFAULT_OPTIMIZER,
    OPTIMIZERS,
    OptimizerSpec,
    SeedRun,
    convergence,
    parse_seeds,
    run_optimizer,
)
from fost_study.tuning.errors import (
    EXIT_APPLY_FAILED,
    EXIT_INTERRUPTED,
    EXIT_STOPPED,
    EXIT_USAGE,
    StopRequestedError,
    TuneError,
)
from fost_study.tuning.objective import (
    CHATTER_WEIGHT,
    OBJECTIVE_DELAY,
    OBJECTIVES,
    make_chatter_objective,
    make_delay_objective,
    make_space_objective,
)
from fost_study.tuning.progress import Progress
from fost_study.tuning.records import (
    chatter_record,
    json_dump,
    resimulate,
    vector_gains,
    write_params_yaml,
)
from fost_study.tuning.sensitivity import SENSITIVITY_PATTERNS, obf_sensitivity
from fost_study.tuning.space import (
    BOUND_UNITS,
    BOUNDS_RATIONALE,
    DEFAULT_BOUNDS,
    FIELDS,
    SCALE_FIELDS,
    SEARCH_MAPPING,
    build_space,
    load_bounds_file,
    natural_vector,
    param_names,
    parse_bound,
)

__all__ = ['TUNE_BUDGET', 'build_parser', 'main', 'run']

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
    from fost_study.tuning.space import baseline_box

    rows = ['Search boxes of the baselines (natural units, every joint, searched as log10; '
            'fixed, see their registry specs):']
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
    p.add_argument('--quiet', action='store_true', help='no progress bar')
    add_reading_arguments(p)
    return p


def _settings(args: argparse.Namespace) -> Any:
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
        return OptimizerSpec('cuckoo', _settings(args))
    return OptimizerSpec('de', _de_settings(args))


def _seeds(args: argparse.Namespace) -> tuple[int, ...]:
    if args.seeds is None:
        if args.seed < 0:
            raise TuneError(f'--seed {args.seed}: must be >= 0')
        return (int(args.seed),)
    try:
        return parse_seeds(args.seeds)
    except ValueError as exc:
        raise TuneError(f'--seeds: {exc}') from None


def _case(args: argparse.Namespace) -> Any:
    from fost_study.simulator import StudyCase

    try:
        return StudyCase(args.case, args.magnitude, args.case_seed, args.duration)
    except ValueError as exc:
        raise TuneError(f'--case/--magnitude/--duration: {exc}') from None


def _check_meta(path: Path, meta: dict[str, Any], resume: bool) -> None:
    """Write (fresh run) or compare (resume) the checkpoint's sidecar description."""
    side = path.with_name(path.name + '.tune.json')
    if not resume:
        json_dump(side, meta)
        return
    try:
        saved = json.loads(side.read_text(encoding='utf8'))
    except FileNotFoundError:
        return  # a bare CSA checkpoint: its own settings/bounds check still applies
    except (OSError, ValueError) as exc:
        raise TuneError(f'cannot read {str(side)!r}: {exc}') from None
    diff = [f'{k}: checkpoint {saved.get(k)!r} != run {v!r}' for k, v in meta.items()
            if saved.get(k) != v]
    if diff:
        raise TuneError(f'cannot resume {str(path)!r}: ' + '; '.join(diff))


def run(args: argparse.Namespace, argv: Sequence[str]) -> int:
    """Tune, write the YAML and JSON, optionally apply; return the exit status."""
    from fost_study.cuckoo_search import CheckpointMismatchError
    from fost_study.simulator import make_objective

    if args.resume and args.checkpoint is None:
        raise TuneError('--resume needs --checkpoint FILE')
    if args.stop_after is not None and (args.checkpoint is None or args.stop_after < 0):
        raise TuneError('--stop-after K needs --checkpoint FILE and K >= 0')
    if args.out.suffix not in ('.yaml', '.yml'):
        raise TuneError(f'--out {str(args.out)!r}: expected a .yaml file name')
    record = args.record if args.record is not None else args.out.with_suffix('.json')
    workers = (os.cpu_count() or 1) if args.workers is None else args.workers
    if workers < 1:
        raise TuneError(f'--workers {workers}: must be >= 1')
    if args.scheduler is not None and args.executor != 'dask':
        raise TuneError(f'--scheduler {args.scheduler!r} needs --executor dask')
    if not (math.isfinite(args.chatter_weight) and args.chatter_weight >= 0.0):
        raise TuneError(f'--chatter-weight {args.chatter_weight!r}: must be finite >= 0')
    if args.sensitivity_patterns < 0:
        raise TuneError(f'--sensitivity-patterns {args.sensitivity_patterns}: must be >= 0')
    seeds = _seeds(args)
    if args.checkpoint is not None and (args.optimizer != 'cuckoo' or len(seeds) > 1):
        raise TuneError('--checkpoint needs --optimizer cuckoo and a single seed')
    if registry.get(args.controller).family != 'fuzzy':
        return _run_baseline(args, argv, seeds, workers)
    overrides = load_bounds_file(args.bounds) if args.bounds is not None else []
    overrides += [parse_bound(s) for s in args.bound]
    space = build_space(args.controller, overrides, args.gain_scale)
    spec = optimizer_spec(args)
    settings = spec.settings
    case = _case(args)
    try:
        reading = reading_from_args(args)
        config = simulation_config(reading, study=case.study, duration=case.duration, h=case.h,
                                   controller=args.controller)
    except ReadingError as exc:
        raise TuneError(str(exc)) from None
    chatter = make_chatter_objective(args.controller, case, config, args.chatter_weight)
    if args.objective == 'paper':
        inner = make_objective(args.controller, case, config)
    elif args.objective == 'delay':
        try:
            inner = make_delay_objective(args.controller, case, config)
        except ValueError as exc:
            raise TuneError(f'--objective delay: {exc}') from None
    else:
        inner = chatter
    objective = make_space_objective(space, inner)
    bounds = space.csa_bounds()
    meta: dict[str, Any] = {'controller': args.controller, 'case': case.case_id,
                            'gain_scale': args.gain_scale}
    if args.objective != 'paper':  # paper-objective sidecars stay as they were
        meta.update(objective=args.objective, chatter_weight=args.chatter_weight)
    if reading.changes_from(AS_PRINTED):
        meta.update(reading=reading.to_dict())
    if args.checkpoint is not None:
        _check_meta(args.checkpoint, meta, args.resume)

    if spec.name == 'cuckoo':
        n_first, per_iter, max_iter = settings.n_nests, 2 * settings.n_nests, settings.max_iter
    elif spec.name == 'cma':  # the callback counts episodes
        n_first, per_iter, max_iter = 0, 1, settings.max_evaluations
    else:
        n_first = per_iter = settings.popsize * len(bounds.names)
        max_iter = settings.maxiter
    load_start = machine()['load_average']
    t0 = time.perf_counter()
    c0 = time.process_time()
    serial = args.executor == 'serial' or (workers == 1 and args.executor != 'dask')
    runs: list[SeedRun] = []
    progress: Progress | None = None
    try:
        with open_executor('serial' if serial else args.executor, workers,
                           args.scheduler) as executor:
            for seed in seeds:
                label = args.controller if len(seeds) == 1 else f'{args.controller} s{seed}'
                progress = Progress(label, max_iter, n_first, args.stop_after, quiet=args.quiet,
                                    per_iteration=per_iter,
                                    unit='episodes' if spec.name == 'cma' else 'iter')
                res = run_optimizer(spec, objective, bounds, seed,
                                    executor=None if serial else executor, chunks=workers,
                                    callback=progress, checkpoint=args.checkpoint,
                                    resume=args.resume)
                progress.close()
                runs.append(SeedRun(seed, res, tuple(natural_vector(space, res.best_x))))
    except StopRequestedError as stop:
        if progress is not None:
            progress.close()
        print(f'[tune] stopped after iteration {stop.args[0]} (--stop-after); checkpoint '
              f'{args.checkpoint}; continue with --resume', file=sys.stderr)
        return EXIT_STOPPED
    except KeyboardInterrupt:
        if progress is not None:
            progress.close()
        hint = (f'; checkpoint {args.checkpoint}, continue with --resume' if args.checkpoint
                else '')
        print(f'[tune] interrupted{hint}', file=sys.stderr)
        return EXIT_INTERRUPTED
    except (CheckpointMismatchError, FileNotFoundError) as exc:
        raise TuneError(str(exc)) from None
    segment_s = time.perf_counter() - t0
    segment_cpu_s = time.process_time() - c0
    conv = convergence([r.best_f for r in runs], [r.seed for r in runs])
    best_run = min(runs, key=lambda r: r.best_f if math.isfinite(r.best_f) else math.inf)
    result = best_run.result

    x18 = natural_vector(space, result.best_x)
    metrics = resimulate(args.controller, x18, case, config)
    chatter_fig = chatter_record(metrics, case.h, chatter.tv_ref, args.chatter_weight)
    sensitivity = (obf_sensitivity(args.controller, x18, case, config,
                                   patterns=args.sensitivity_patterns)
                   if args.sensitivity_patterns > 0 else None)
    objective_value = (None if chatter_fig is None else
                       chatter_fig['paper_obf' if args.objective in ('paper', 'delay')
                                   else 'deployable_obf'])
    delay_fig = None
    if args.objective == 'delay':
        from fost_study.simulator import StudyCase

        late = StudyCase('loop_delay', float(OBJECTIVE_DELAY), case.seed, case.duration,
                         case.h)
        m_late = resimulate(args.controller, x18, late, config)
        delay_fig = {'delay_steps': OBJECTIVE_DELAY, 'obf_delay_free': metrics['obf'],
                     'obf_delayed': m_late['obf'], 'delayed': m_late}
        if objective_value is not None and not m_late['diverged']:
            objective_value = objective_value + float(m_late['obf'])
        else:
            objective_value = None
    mach = machine()
    mach['load_average_start'] = load_start
    mach['load_average_end'] = mach.pop('load_average')
    csa = result.to_dict()
    data: dict[str, Any] = {
        'format': 'fost-tune-record',
        'version': 1,
        'controller': args.controller,
        'case': {'study': case.study, 'magnitude': case.magnitude, 'seed': case.seed,
                 'duration': case.duration, 'h': case.h, 'case_id': case.case_id},
        'objective': 'OBF = 0.999 IAE + 0.001 IACCO (eqs. 46-47), IAE on the true position, '
                     'IACCO on the applied torque; diverged candidates cost inf'
                     + {'paper': '',
                        'deployable': f'; deployable: OBF + {args.chatter_weight:g} * mean_i '
                                      'max(0, TV_i / TV_ref,i - 1)',
                        'delay': f'; delay: OBF(d = 0) + OBF(d = {OBJECTIVE_DELAY}), the '
                                 'plant applying each torque d steps late in the second '
                                 'episode'}[args.objective],
        'objective_kind': args.objective,
        'search_mapping': SEARCH_MAPPING,
        'seed': best_run.seed,
        'optimizer': spec.name,
        'settings': csa['settings'],
        'reading': reading.to_dict(),
        'convergence': conv,
        'runs': [{'seed': r.seed, 'best_f': r.best_f if math.isfinite(r.best_f) else None,
                  'iterations': r.result.iterations, 'evaluations': r.result.n_evaluations,
                  'stopped_by': r.result.stopped_by, 'wall_time_s': r.result.wall_time_s,
                  'best_vector': list(r.x18)} for r in runs],
        'gain_scale': args.gain_scale,
        'bounds': space.to_dict(),
        'bounds_rationale': {f: BOUNDS_RATIONALE[f] for f in FIELDS},
        'search_space': csa['bounds'],
        'history': csa['history'],
        'anytime': csa.get('anytime'),
        'restarts': csa.get('restarts'),
        'best_f': csa['best_f'],
        'best_x_search_space': csa['best_x'],
        'best_vector': {n: float(v) for n, v in zip(param_names(), x18, strict=True)},
        'best_gains': gains_block(args.controller, vector_gains(x18)),
        'best': metrics,
        'chatter': chatter_fig,
        'delay_objective': delay_fig,
        'sensitivity': None if sensitivity is None else sensitivity['sensitivity'],
        'sensitivity_detail': sensitivity,
        'iterations': result.iterations,
        'stopped_by': result.stopped_by,
        'evaluations': result.n_evaluations,
        'wall_time_s': result.wall_time_s,
        'evaluations_per_s': result.n_evaluations / result.wall_time_s
        if result.wall_time_s > 0 else None,
        'resumed': bool(args.resume),
        'last_segment_s': segment_s,
        'last_segment_cpu_s': segment_cpu_s,
        'last_segment_parallelism': segment_cpu_s / segment_s if segment_s > 0 else None,
        'executor': 'serial' if serial else args.executor,
        'scheduler': args.scheduler,
        'workers': workers,
        'machine': mach,
        'numerics': pinned_state(),
        'revision': revision(),
        'command': 'scripts/tune ' + shlex.join(list(argv)),
        'params_file': str(args.out),
        'created': time.strftime('%Y-%m-%dT%H:%M:%S%z'),
    }
    if objective_value is not None and math.isfinite(result.best_f):
        data['best_f_minus_resimulated'] = result.best_f - objective_value
    try:
        rec_rel = os.path.relpath(record, args.out.parent)
    except ValueError:
        rec_rel = str(record)
    obf_text = ('diverged' if metrics['diverged'] else
                f'OBF {metrics["obf"]:.6g} (IAE {metrics["iae"]:.6g} rad*s, '
                f'IACCO {metrics["iacco"]:.6g} N*m*s)')
    if delay_fig is not None and objective_value is not None:
        obf_text += (f'; with {OBJECTIVE_DELAY} step of loop delay OBF '
                     f'{delay_fig["obf_delayed"]:.6g} (objective {objective_value:.6g})')
    if chatter_fig is not None and args.objective == 'deployable':
        obf_text += (f'; deployable objective {chatter_fig["deployable_obf"]:.6g} (chatter '
                     f'penalty {chatter_fig["penalty"]:.4g}, weight {args.chatter_weight:g})')
    if spec.name == 'cuckoo':
        how = (f'{settings.n_nests} nests, pa {settings.pa:g}, beta {settings.beta:g}, '
               f'{result.iterations} iterations')
        title = 'cuckoo search'
    elif spec.name == 'cma':
        how = (f'population {settings.popsize} doubled at each of {len(result.runs) - 1} '
               f'restarts, {result.iterations} generations')
        title = 'IPOP-CMA-ES'
    else:
        how = (f'popsize {settings.popsize}, {settings.strategy}, {result.iterations} '
               'generations')
        title = 'differential evolution'
    header = [
        f'Tuned gains of the {args.controller} controller (scripts/tune, {title}), '
        f'case {case.case_id} ({case.duration:g} s):',
        f'{obf_text}.',
        f'Seed {best_run.seed}; {how}, {result.n_evaluations} '
        f'evaluations, {result.wall_time_s:.0f} s on {mach["cpu_count"]} CPUs.',
        f'Bounds, history and per-link metrics: {rec_rel}',
        'Load: ros2 run fost_controller controller_node --ros-args --params-file <this file>',
    ]
    write_params_yaml(args.out, args.controller, x18, config, header)
    json_dump(record, data)
    print(f'[tune] {args.controller}: {obf_text}; {result.n_evaluations} evaluations in '
          f'{result.wall_time_s:.1f} s ({data["evaluations_per_s"] or 0:.1f}/s); wrote '
          f'{args.out} and {record}', file=sys.stderr)
    if len(runs) > 1:
        verdict = 'converged' if conv['converged'] else 'NOT converged'
        print(f'[tune] {args.controller}: seeds {list(seeds)} best '
              f'{[round(v, 8) if v is not None else None for v in conv["best"]]}: spread '
              f'{conv["spread"] if conv["spread"] is None else round(conv["spread"], 4)} -> '
              f'{verdict} (rule: {conv["rule"]})', file=sys.stderr)
    if args.apply:
        if not apply_to_node(args.apply, args.controller, x18, args.apply_timeout,
                             confirm=None if args.yes else ask_terminal):
            return EXIT_APPLY_FAILED
    return 0


def _run_baseline(args: argparse.Namespace, argv: Sequence[str], seeds: tuple[int, ...],
                  workers: int) -> int:
    """Tune a baseline (:func:`fost_study.tuning.baselines.tune_baseline`); write, apply."""
    from fost_controller.core.gains import JOINTS
    from fost_controller.params_file import ControllerParams, write_params_file

    from fost_study.simulator import StudyCase
    from fost_study.tuning.baselines import tune_baseline

    if len(seeds) > 1:
        raise TuneError('--seeds: a baseline is tuned one seed at a time (use --seed)')
    if (args.objective == 'deployable' or args.case != 'tracking' or args.bounds or args.bound
            or args.apply):
        raise TuneError('--objective deployable, --case, --bounds, --bound and --apply are for '
                        'the fuzzy controllers; a baseline is tuned on tracking (--objective '
                        'paper or delay) in its fixed box (load its YAML with --params-file)')
    spec = optimizer_spec(args)
    try:
        StudyCase('tracking', duration=args.duration)  # a whole number of steps
        reading = reading_from_args(args)
        args.out.parent.mkdir(parents=True, exist_ok=True)
    except (ValueError, ReadingError) as exc:
        raise TuneError(f'--duration/--reading: {exc}') from None
    except OSError as exc:
        raise TuneError(f'--out {str(args.out)!r}: cannot create its directory '
                        f'({exc.strerror})') from None
    if spec.name == 'cuckoo':
        n_first, per_iter, max_iter = (spec.settings.n_nests, 2 * spec.settings.n_nests,
                                       spec.settings.max_iter)
    elif spec.name == 'cma':
        n_first, per_iter, max_iter = 0, 1, spec.settings.max_evaluations
    else:
        n_first = per_iter = spec.settings.popsize * 3 * len(JOINTS)
        max_iter = spec.settings.maxiter
    progress = Progress(args.controller, max_iter, n_first, None, quiet=args.quiet,
                        per_iteration=per_iter, unit='episodes' if spec.name == 'cma' else 'iter')
    serial = args.executor == 'serial' or (workers == 1 and args.executor != 'dask')
    try:
        with open_executor('serial' if serial else args.executor, workers,
                           args.scheduler) as ex:
            rec = tune_baseline(args.controller, seed=seeds[0], duration=args.duration,
                                executor=None if serial else ex, chunks=workers,
                                reading=reading, progress=progress, spec=spec,
                                objective=args.objective)
    except KeyboardInterrupt:
        progress.close()
        print('[tune] interrupted', file=sys.stderr)
        return EXIT_INTERRUPTED
    progress.close()
    rec['command'] = 'scripts/tune ' + shlex.join(list(argv))
    rec['numerics'] = pinned_state()
    gains = tuple(rec['best_gains'][j] for j in JOINTS)
    header = (f'{args.controller} gains tuned by scripts/tune ({spec.name}, seed '
              f'{seeds[0]}): OBF {rec["best"]["obf"]:.6g} on {args.duration:g} s tracking',
              f'record: {args.out.with_suffix(".json").name}')
    record = args.record if args.record is not None else args.out.with_suffix('.json')
    write_params_file(args.out, ControllerParams(args.controller, gains, header=header))
    json_dump(record, rec)
    print(f'[tune] {args.controller}: OBF {rec["best"]["obf"]:.6g}, sensitivity '
          f'{rec["sensitivity"]:.2g}, tv ratio '
          f'{[round(v, 2) for v in rec["chatter"]["tv_ratio"]]}; {rec["evaluations"]} '
          f'evaluations in {rec["wall_time_s"]:.0f} s; wrote {args.out} and {record}',
          file=sys.stderr)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv`` (default ``sys.argv[1:]``), run, return the exit status."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        return run(args, argv)
    except TuneError as exc:
        print(f'scripts/tune: error: {exc}', file=sys.stderr)
        return EXIT_USAGE


if __name__ == '__main__':
    sys.exit(main())
