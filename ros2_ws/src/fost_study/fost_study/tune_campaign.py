"""Entry point of ``scripts/tune_campaign`` (console script ``tune_campaign``).

Runs the tuning protocol (:mod:`fost_study.tuning.protocol`) resumably and writes its report
(:mod:`fost_study.tuning.protocol_report`). Exit status: 0 done (every run present), 3 stopped
by ``--max-minutes`` with runs missing (call again to continue), 4 ``--ship`` found no eligible
run for some group, 2 bad arguments, 130 interrupted (the run in progress is lost, the finished
ones are kept).
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ['DEFAULT_GROUPS', 'build_parser', 'console_main', 'main']

#: FOFPID has no alpha: one group serves both readings.
DEFAULT_GROUPS = ('fofpid:default,iostfpid:default,fostfpid:default,'
                  'iostfpid:as_printed,fostfpid:as_printed')
QUICK = {'groups': 'fofpid:default,iostfpid:default', 'runs': 3, 'budget': 48,
         'popsize': 8, 'duration': 0.2}


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(
        prog='scripts/tune_campaign',
        description='The tuning protocol: --runs independent IPOP-CMA-ES runs (seeds 0 .. '
                    'runs-1) per group at one episode budget, each run stored with its anytime '
                    'record; resumable; --report states convergence and rankings with '
                    'bootstrap intervals.',
        epilog='A group is controller[:reading[:objective]]; reading default (alpha inside '
               'the GL integral) or as_printed; objective paper (OBF) or deployable (OBF + '
               'chatter penalty) or delay (OBF without + with one step of loop delay). Exit '
               'status: 0 complete, 2 usage, 3 stopped by --max-minutes (run again to '
               'continue), 4 --ship found no eligible run, 130 interrupted.')
    p.add_argument('--out', type=Path, required=True, metavar='DIR')
    p.add_argument('--groups', default=None, help=f'comma list (default {DEFAULT_GROUPS})')
    p.add_argument('--runs', type=int, default=None, help='runs per group (default 10)')
    p.add_argument('--budget', type=int, default=None,
                   help='episodes per run (default 6000)')
    p.add_argument('--popsize', type=int, default=None,
                   help='CMA-ES population of the first run (default 24)')
    p.add_argument('--duration', type=float, default=None, help='episode length, s (10)')
    p.add_argument('--workers', type=int, default=None, help='threads (default: CPU count)')
    p.add_argument('--max-minutes', type=float, default=math.inf,
                   help='start no new run after this many minutes (exit 3 if runs remain)')
    p.add_argument('--report', action='store_true',
                   help='write report.md, summary.json and figures from the stored runs')
    p.add_argument('--report-only', action='store_true', help='report without running')
    p.add_argument('--no-run', action='store_true',
                   help='run nothing (with --ship: ship from the stored runs)')
    p.add_argument('--ship', type=Path, metavar='CONFIG_DIR',
                   help='write the best eligible run of each group as CONFIG_DIR/<name>.yaml and '
                        'CONFIG_DIR/tuning/<name>.json (non-chaotic; deployable: TV ratio <= 20; '
                        'name <controller>, or <controller>_delay for the delay objective)')
    p.add_argument('--quick', action='store_true',
                   help=f'a minute-long check: {QUICK}')
    p.add_argument('--quiet', action='store_true')
    return p


def main(argv: Sequence[str] | None = None) -> int:
    """Parse, run the missing runs, report; return the exit status."""
    from fost_study.cma_es import CMASettings
    from fost_study.executors import open_executor
    from fost_study.tuning.converged import OptimizerSpec
    from fost_study.tuning.protocol import parse_groups, run_group

    args = build_parser().parse_args(argv)
    q = QUICK if args.quick else {}

    def pick(name: str, default: object) -> object:
        v = getattr(args, name)
        return v if v is not None else q.get(name, default)

    try:
        groups = parse_groups(str(pick('groups', DEFAULT_GROUPS)))
        runs, budget = int(pick('runs', 10)), int(pick('budget', 6000))
        duration = float(pick('duration', 10.0))
        if runs < 1:
            raise ValueError(f'--runs {runs}: must be >= 1')
        if not (math.isfinite(duration) and duration > 0):
            raise ValueError(f'--duration {duration}: must be finite > 0 (s)')
        workers = args.workers or os.cpu_count() or 1
        if workers < 1:
            raise ValueError(f'--workers {workers}: must be >= 1')
        spec = OptimizerSpec('cma', CMASettings(popsize=int(pick('popsize', 24)),
                                                max_evaluations=budget))
    except ValueError as exc:
        print(f'scripts/tune_campaign: error: {exc}', file=sys.stderr)
        return 2
    if (args.report_only or args.no_run) and not (args.out / 'runs').is_dir():
        print(f'scripts/tune_campaign: error: --out {args.out}: no runs there (no runs/ '
              'directory); run the campaign without --report-only / --no-run first',
              file=sys.stderr)
        return 2
    deadline = time.monotonic() + 60.0 * args.max_minutes
    missing = 0
    if not (args.report_only or args.no_run):
        try:
            with open_executor('thread' if workers > 1 else 'serial', workers) as ex:
                for seed in range(runs):  # seed-major: a partial campaign stays balanced
                    for g in groups:
                        _, left = run_group(args.out, g, [seed], spec, duration,
                                            executor=ex if workers > 1 else None,
                                            chunks=workers, deadline=deadline,
                                            quiet=args.quiet)
                        missing += left
        except KeyboardInterrupt:
            print('[tune_campaign] interrupted; finished runs are kept, run again to continue',
                  file=sys.stderr)
            return 130
    if args.report or args.report_only:
        from fost_study.tuning.protocol_report import write_report

        path = write_report(args.out, groups, runs)
        print(f'[tune_campaign] report: {path}', file=sys.stderr)
    unshipped = 0
    if args.ship is not None:
        from fost_study.tuning.protocol import load_runs
        from fost_study.tuning.protocol_report import converged
        from fost_study.tuning.ship import ship_group

        for g in groups:
            try:
                info = ship_group(args.out, g, args.ship, converged(load_runs(args.out, g)))
            except ValueError as exc:
                print(f'[tune_campaign] not shipped: {exc}', file=sys.stderr)
                unshipped += 1
                continue
            print(f'[tune_campaign] shipped {g.label} seed {info["seed"]}: OBF '
                  f'{info["obf"]:.6g}, sensitivity {info["sensitivity"]:.2g} -> {info["file"]}',
                  file=sys.stderr)
    if missing:
        print(f'[tune_campaign] stopped by --max-minutes: {missing} runs missing; run the same '
              'command again to continue', file=sys.stderr)
        return 3
    if unshipped:
        print(f'[tune_campaign] {unshipped} groups without an eligible run: nothing shipped '
              'for them', file=sys.stderr)
        return 4
    return 0


def console_main() -> int:
    """Console script: restart once with pinned numerics (:mod:`fost_study.pinned_numerics`)."""
    from fost_study.pinned_numerics import exec_pinned

    if '-h' not in sys.argv[1:] and '--help' not in sys.argv[1:]:
        exec_pinned('fost_study.tune_campaign', sys.argv[1:])
    return main()


if __name__ == '__main__':
    sys.exit(console_main())
