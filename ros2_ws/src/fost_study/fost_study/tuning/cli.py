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
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from fost_controller import registry
from fost_controller.params_file import gains_block

from fost_study.executors import open_executor
from fost_study.pinned_numerics import pinned_state
from fost_study.provenance import machine, revision
from fost_study.readings import (
    AS_PRINTED,
    ReadingError,
    reading_from_args,
    simulation_config,
)
from fost_study.tuning.apply import apply_to_node, ask_terminal
from fost_study.tuning.arguments import TUNE_BUDGET, build_parser, optimizer_spec
from fost_study.tuning.converged import (
    SeedRun,
    convergence,
    parse_seeds,
    run_optimizer,
)
from fost_study.tuning.eligible import Incumbent, pick_eligible
from fost_study.tuning.errors import (
    EXIT_APPLY_FAILED,
    EXIT_INTERRUPTED,
    EXIT_STOPPED,
    EXIT_USAGE,
    StopRequestedError,
    TuneError,
)
from fost_study.tuning.objective import (
    OBJECTIVE_DELAY,
    make_chatter_objective,
    make_delay_objective,
    make_space_objective,
)
from fost_study.tuning.progress import Progress
from fost_study.tuning.records import (
    chatter_record,
    gains_vector,
    json_dump,
    resimulate,
    vector_gains,
    write_params_yaml,
)
from fost_study.tuning.sensitivity import obf_sensitivity
from fost_study.tuning.space import (
    BOUNDS_RATIONALE,
    FIELDS,
    SEARCH_MAPPING,
    build_space,
    load_bounds_file,
    natural_vector,
    param_names,
    parse_bound,
)

__all__ = ['TUNE_BUDGET', 'build_parser', 'main', 'optimizer_spec', 'run']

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


def _watching(progress: Any, found: list[Incumbent], space: Any) -> Any:
    """Return a callback that feeds ``progress`` and appends each new best to ``found``."""
    def callback(episodes: int, best_f: float, best_x: Any) -> None:
        if math.isfinite(best_f) and (not found or best_f < found[-1].f):
            found.append(Incumbent(int(episodes), float(best_f),
                                   tuple(float(v) for v in natural_vector(space, best_x))))
        progress(episodes, best_f, best_x)
    return callback


def _pick(args: argparse.Namespace, runs: Sequence[SeedRun],
          incumbents: dict[int, list[Incumbent]], case: Any, config: Any,
          tv_ref: Sequence[float]) -> dict[str, Any]:
    """``--pick eligible``: every seed's best eligible incumbent and the lowest of them."""
    per_seed = []
    for r in runs:
        got = pick_eligible(args.controller, incumbents.get(r.seed, []), case, config, tv_ref)
        per_seed.append({'seed': r.seed, 'best_f': r.best_f, **got})
    ok = [p for p in per_seed if p['pick'] is not None]
    best = min(ok, key=lambda p: p['pick']['f']) if ok else None
    if best is None:
        print('[tune] warning: --pick eligible: no eligible incumbent in any seed; the YAML '
              'holds the best point found, which is not eligible', file=sys.stderr)
    return {'rule': per_seed[0]['rule'] if per_seed else None,
            'seed': None if best is None else best['seed'],
            'pick': None if best is None else best['pick'],
            'seeds': [{k: v for k, v in p.items() if k != 'rule'} for p in per_seed]}


def _start_point(args: argparse.Namespace, space: Any) -> dict[str, Any] | None:
    """Return the ``--start`` gains as ``{'params_file', 'vector', 'search_space'}`` (or None)."""
    if args.start is None:
        return None
    from fost_controller.params_file import ParamsFileError, read_params_file

    if args.optimizer != 'cma':
        raise TuneError(f'--start is for --optimizer cma, not {args.optimizer}')
    try:
        params = read_params_file(args.start, args.controller)
    except ParamsFileError as exc:
        raise TuneError(f'--start {str(args.start)!r}: {exc}') from None
    x18 = gains_vector(params.gains)
    try:
        z = space.coordinates(x18)
    except ValueError as exc:
        raise TuneError(f'--start {str(args.start)!r}: {exc}') from None
    return {'params_file': str(args.start), 'vector': x18, 'search_space': [float(v) for v in z]}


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
        if args.start is not None:
            raise TuneError('--start is for the fuzzy controllers')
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
    start = _start_point(args, space)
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
    incumbents: dict[int, list[Incumbent]] = {}
    progress: Progress | None = None
    try:
        with open_executor('serial' if serial else args.executor, workers,
                           args.scheduler) as executor:
            for seed in seeds:
                label = args.controller if len(seeds) == 1 else f'{args.controller} s{seed}'
                progress = Progress(label, max_iter, n_first, args.stop_after, quiet=args.quiet,
                                    per_iteration=per_iter,
                                    unit='episodes' if spec.name == 'cma' else 'iter')
                found: list[Incumbent] = []
                res = run_optimizer(spec, objective, bounds, seed,
                                    executor=None if serial else executor, chunks=workers,
                                    callback=_watching(progress, found, space),
                                    checkpoint=args.checkpoint, resume=args.resume,
                                    x0=None if start is None else start['search_space'])
                progress.close()
                runs.append(SeedRun(seed, res, tuple(natural_vector(space, res.best_x))))
                incumbents[seed] = found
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
    if start is not None:  # every seed from one point: agreement says nothing of the optimum
        conv['scope'] = 'local'
        conv['scope_note'] = ('every seed starts from the --start gains: a local search; '
                              'its agreement is not a converged tuning')
    best_run = min(runs, key=lambda r: r.best_f if math.isfinite(r.best_f) else math.inf)
    result = best_run.result

    x18 = natural_vector(space, result.best_x)
    picked = None
    if args.pick == 'eligible':
        picked = _pick(args, runs, incumbents, case, config, chatter.tv_ref)
        if picked['pick'] is not None:
            x18 = np.array(picked['pick']['x18'])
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
        'start': start,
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
    if picked is not None:
        data['pick'] = picked
        if picked['pick'] is not None:
            data['best_f_search'] = data['best_f']
            data['best_f'] = picked['pick']['f']
    if objective_value is not None and math.isfinite(data['best_f'] or math.inf):
        data['best_f_minus_resimulated'] = data['best_f'] - objective_value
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
        restarts = sum(r.get('kind') == 'restart' for r in result.runs)
        how = (f'population {settings.popsize} doubled at each of {restarts} '
               f'restarts, {result.iterations} generations')
        if start is not None:
            how = f'from the gains of {start["params_file"]}, {how}'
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
        *([] if picked is None else [
            'No eligible point found (--pick eligible): these are the best found.'
            if picked['pick'] is None else
            f'--pick eligible: seed {picked["seed"]}\'s best non-chaotic point (sensitivity '
            f'{picked["pick"]["sensitivity"]:.2g}, TV ratios <= 20) after '
            f'{picked["pick"]["episodes"]} episodes; the best found: '
            f'{data["best_f_search"]:.6g}.']),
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
