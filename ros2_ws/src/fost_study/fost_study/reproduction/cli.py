"""Command line of ``scripts/reproduce``: parse, run the campaign, write the report."""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fost_controller import registry

from fost_study.executors import add_executor_arguments, open_executor
from fost_study.readings import AS_PRINTED, Reading, ReadingError, reading_label
from fost_study.reproduction.campaign import (
    Campaign,
    CampaignOutcome,
    Progress,
    estimate,
    fmt_duration,
)
from fost_study.reproduction.plan import (
    ABLATIONS,
    DEFAULT_CONTROLLERS,
    CampaignSettings,
    ablation,
    campaign_reading_problems,
    default_readings,
    probe_baselines,
)
from fost_study.reproduction.report import rankings, write_csv, write_figures, write_summary

__all__ = ['build_parser', 'main', 'parse_readings', 'tuning_by_reading']

EXIT_USAGE = 2


def build_parser() -> argparse.ArgumentParser:
    """Return the parser of ``scripts/reproduce``."""
    p = argparse.ArgumentParser(
        prog='scripts/reproduce',
        description='One reproduction campaign: for each reading of the paper, tune every '
                    'controller on tracking (converged: >= 3 seeds within 5 %), run the five '
                    "studies with those gains and compare with the paper's tables. Writes "
                    'DIR/reproduction.csv, DIR/summary.md and figures; resumable (DIR/units/).')
    p.add_argument('--out', required=True, type=Path, metavar='DIR')
    p.add_argument('--quick', action='store_true',
                   help='reduced budget for tests and CI (2.5 s episodes, 2 cases per study, DE '
                        'popsize 1 x 1 generation); not comparable with the paper')
    p.add_argument('--readings', default=None, metavar='LIST',
                   help='comma list of readings: names (' + ', '.join(ABLATIONS) + ') or '
                        'KEY=VALUE[+KEY=VALUE] specs; default: every ablation the simulator '
                        'can compute, except gl_memory_full (cost)')
    p.add_argument('--no-best', action='store_true',
                   help='do not run the best combination of the improving ablations')
    p.add_argument('--controllers', default=None, metavar='LIST',
                   help=f'comma list of {", ".join(registry.names())} (default '
                        f'{",".join(DEFAULT_CONTROLLERS)} plus the baselines '
                        f'{", ".join(registry.baseline_names())} where the simulator and '
                        'tuner accept them)')
    p.add_argument('--studies', default=None, metavar='LIST', help='comma list (default all)')
    p.add_argument('--duration', type=float, default=None, help='episode length, s')
    p.add_argument('--cases-per-study', type=int, default=None, metavar='N',
                   help='cases per study, evenly spread (default all)')
    p.add_argument('--optimizer', choices=('de', 'cuckoo'), default='de',
                   help='de (default, converged tuning) or cuckoo (the paper-budget search, '
                        'reported as mean +- sd; use >= 5 seeds)')
    p.add_argument('--popsize', type=int, default=None, help='DE population per dimension')
    p.add_argument('--generations', type=int, default=None, help='DE generations')
    p.add_argument('--nests', type=int, default=None, help='cuckoo-search nests (default 25)')
    p.add_argument('--iterations', type=int, default=None,
                   help='cuckoo-search iterations (default 100)')
    p.add_argument('--seeds', default=None, metavar='0,1,2',
                   help='tuning seeds (default 0,1,2; cuckoo 0-4)')
    p.add_argument('--estimate', action='store_true',
                   help='print the episodes and the wall time estimated from a measured '
                        'episode cost, run nothing')
    p.add_argument('--quiet', action='store_true', help='no progress line')
    p.add_argument('--report-only', action='store_true',
                   help='compute nothing: write the report of the readings whose units are '
                        'all stored (e.g. while the campaign still runs elsewhere)')
    add_executor_arguments(p, default='thread')
    return p


def parse_readings(text: str | None, studies: Sequence[str]) -> list[Reading]:
    """Return the readings of ``--readings`` (names or ``KEY=VALUE+KEY=VALUE``).

    Raises
    ------
    ReadingError
        Unknown names or keys, duplicate names, or a reading the simulator cannot compute
        (naming the key and why).

    """
    from fost_study.readings import _parse_sets

    if text is None:
        return list(default_readings(studies))
    out: list[Reading] = []
    for item in (t.strip() for t in text.split(',')):
        if not item:
            continue
        if '=' in item:
            r = AS_PRINTED.with_values(**_parse_sets(item.split('+')))
            r = r.with_values(name=reading_label(r))
        else:
            r = ablation(item)
        problems = campaign_reading_problems(r, studies)
        if problems:
            raise ReadingError(f'reading {r.name!r} cannot be computed: '
                               + '; '.join(problems.values()))
        if any(o.name == r.name for o in out):
            raise ReadingError(f'reading {r.name!r} is listed twice')
        out.append(r)
    if not out:
        raise ReadingError(f'--readings {text!r} names no reading')
    return out


def _settings(args: argparse.Namespace) -> CampaignSettings:
    from fost_study.tuning.converged import parse_seeds

    kw: dict[str, Any] = {'optimizer': args.optimizer}
    if args.optimizer == 'cuckoo':
        kw['seeds'] = (0, 1, 2, 3, 4)
    for name in ('duration', 'cases_per_study', 'popsize', 'generations', 'nests',
                 'iterations'):
        if getattr(args, name) is not None:
            kw[name] = getattr(args, name)
    if args.seeds is not None:
        kw['seeds'] = parse_seeds(args.seeds)
    if args.studies is not None:
        kw['studies'] = tuple(s.strip() for s in args.studies.split(',') if s.strip())
    if args.controllers is not None:
        kw['controllers'] = tuple(c.strip() for c in args.controllers.split(',') if c.strip())
    return CampaignSettings.quick_preset(**kw) if args.quick else CampaignSettings(**kw)


def _controllers(settings: CampaignSettings, explicit: bool) -> tuple[CampaignSettings,
                                                                      list[str]]:
    baselines = registry.baseline_names()
    notes = []
    refused = probe_baselines()
    for name, why in refused.items():
        notes.append(f'baseline {name} not in the campaign: {why}')
    ctrls = list(settings.controllers)
    for c in ctrls:
        if c not in registry.fuzzy_names() + baselines:
            raise ValueError(f'unknown controller {c!r}')
        if c in refused:
            raise ValueError(f'controller {c!r} cannot be tuned: {refused[c]}')
    if not explicit:
        ctrls += [b for b in baselines if b not in refused and b not in ctrls]
    import dataclasses

    return dataclasses.replace(settings, controllers=tuple(ctrls)), notes


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse ``argv``, run (or resume) the campaign, write the outputs."""
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    try:
        settings = _settings(args)
        settings, notes = _controllers(settings, args.controllers is not None)
        readings = parse_readings(args.readings, settings.studies)
        workers = (os.cpu_count() or 1) if args.workers is None else args.workers
        if workers < 1:
            raise ValueError(f'--workers {workers}: must be >= 1')
    except ValueError as exc:  # ReadingError is a ValueError
        print(f'scripts/reproduce: error: {exc}', file=sys.stderr)
        return EXIT_USAGE
    if args.estimate:
        est = estimate(settings, readings, workers, not args.no_best)
        print(json.dumps(est, indent=2))
        print(f'[reproduce] estimated wall time {fmt_duration(est["wall_time_s"])} on '
              f'{workers} workers', file=sys.stderr)
        return 0
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    progress = Progress(quiet=args.quiet or args.report_only)
    sessions = _previous_sessions(out / 'campaign.json')
    camp: Campaign | None = None

    def report(outcome: CampaignOutcome) -> None:
        assert camp is not None
        write_outputs(out, settings, outcome, notes, camp, argv, args.executor, workers,
                      sessions + ([] if args.report_only else [{
                          'started': started, 'wall_time_s': time.perf_counter() - t0,
                          'command': 'scripts/reproduce ' + shlex.join(argv)}]))

    started = time.strftime('%Y-%m-%dT%H:%M:%S')
    try:
        with open_executor('serial' if args.report_only else args.executor, workers,
                           args.scheduler) as executor:
            camp = Campaign(out, settings, readings, executor, workers,
                            best_combination=not args.no_best, progress=progress,
                            stored_only=args.report_only, on_reading=report)
            outcome = camp.run()
    except KeyboardInterrupt:
        print(f'[reproduce] interrupted; finished units are in {out / "units"}; rerun the same '
              'command to continue', file=sys.stderr)
        return 130
    report(outcome)
    print(f'[reproduce] wrote {out / "reproduction.csv"} ({len(outcome.rows)} rows), '
          f'{out / "summary.md"} in {fmt_duration(time.perf_counter() - t0)}', file=sys.stderr)
    return 0


def _previous_sessions(path: Path) -> list[dict[str, Any]]:
    """Return the ``sessions`` of an earlier ``campaign.json`` (its runs of the campaign)."""
    try:
        doc = json.loads(path.read_text(encoding='utf8'))
    except (OSError, ValueError):
        return []
    sessions = doc.get('sessions') if isinstance(doc, dict) else None
    return [x for x in sessions if isinstance(x, dict)] if isinstance(sessions, list) else []


def tuning_by_reading(camp: Campaign,
                      outcome: CampaignOutcome) -> dict[str, dict[str, dict[str, Any]]]:
    """Return ``{reading: {controller: convergence}}`` of the tune units each reading used."""
    from fost_study.reproduction.plan import spec_hash

    by_hash = {t['hash']: t['convergence'] for t in outcome.tuning}
    out: dict[str, dict[str, dict[str, Any]]] = {}
    for name, reading in outcome.readings.items():
        out[name] = {}
        for c in camp.settings.controllers:
            conv = by_hash.get(spec_hash(camp.tune_spec(reading, c)))
            if conv is not None:
                out[name][c] = conv
    return out


def write_outputs(out: Path, settings: CampaignSettings, outcome: CampaignOutcome,
                  notes: Sequence[str], camp: Campaign, argv: Sequence[str], executor: str,
                  workers: int, sessions: Sequence[dict[str, Any]]) -> None:
    """Write ``reproduction.csv``, the figures, ``summary.md`` and ``campaign.json``.

    ``campaign.json`` keeps every run of the campaign (``sessions``: start, wall time and
    command of each, so that a campaign resumed over several runs states its total wall time)
    and the episodes of the stored units.
    """
    from fost_study.provenance import machine, revision
    from fost_study.tuning.records import json_dump

    all_notes = [*notes, *outcome.notes]
    write_csv(out / 'reproduction.csv', outcome.rows)
    figures = write_figures(out, outcome.stats, outcome.cells, outcome.rows)
    readings_doc = {n: r.changes_from(AS_PRINTED) for n, r in outcome.readings.items()}
    totals = camp.totals()
    wall = sum(float(x.get('wall_time_s', 0.0)) for x in sessions)
    write_summary(out / 'summary.md', settings=settings.to_dict() | {
        'optimizer': settings.optimizer, 'episodes': totals['episodes'], 'wall_time_s': wall,
        'sessions': len(sessions)}, readings=readings_doc, stats=outcome.stats,
        tuning=outcome.tuning, figures=figures, notes=all_notes,
        ranks=rankings(outcome.rows, tuning_by_reading(camp, outcome)))
    json_dump(out / 'campaign.json', {
        'settings': settings.to_dict(), 'readings': {n: r.to_dict() for n, r in
                                                     outcome.readings.items()},
        'stats': {n: {k: (v if v == v else None) for k, v in st.items()}
                  for n, st in outcome.stats.items()},
        'executor': executor, 'workers': workers, 'wall_time_s': wall,
        'sessions': list(sessions), 'episodes': totals['episodes'],
        'unit_wall_time_s': totals['unit_wall_time_s'], 'notes': all_notes,
        'machine': machine(), 'revision': revision(),
        'command': 'scripts/reproduce ' + shlex.join(argv)})
