"""Entry point of ``scripts/tune_live`` (console script ``tune_live``): tune on the running arm.

::

    tune_live --params-file GAINS.yaml [--node /fost_controller] [--record live.json]
              [--search {cma,bayes}] [--episodes 100] [--seed 0] [--sigma 0.02]
              [--bound NAME=LO:HI ...] [--duration 10] [--max-error 0.1]
              [--max-velocity 5] [--max-saturation 0.05] [--gate TOPIC] [--out BEST.yaml]
              [--dry-run]

Episode by episode on a running ``controller_node`` (:mod:`fost_study.live_tuning`): set the
candidate's gains through the node's parameter services, play the tuning trajectory (the
paper's reference) through ``<node>/joint_trajectory``, score it from ``/joint_states`` and the
node's commands with the paper's OBF, and return the arm to the start with the best gains so
far. A crossed limit aborts the episode at once: the best gains are set again and the arm
holds; the candidate is discarded and the step shrinks. The record (JSON, written after every
episode) resumes a killed run when the same command is given again. ``--dry-run`` prints the
plan and touches nothing.

Exit status: 0 done; 1 the arm refused, stopped answering, or the run could not go on safely;
2 usage (a bad option, a record of another setup).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

__all__ = ['main', 'make_parser']

#: The default search (the better one of the sim-to-real measurement, README "Tuning on the
#: arm"); the other is ``--search``'s other choice.
DEFAULT_SEARCH = 'cma'


def make_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    from fost_study.live_tuning.config import SEARCHES, EpisodeConfig, Limits, SearchConfig

    e, lim, s = EpisodeConfig(), Limits(), SearchConfig()
    p = argparse.ArgumentParser(prog='tune_live', description=__doc__.split('\n')[0])
    p.add_argument('--params-file', type=Path, default=None, metavar='GAINS.yaml',
                   help="start gains (a controller_node params file); default: the node's "
                        'gains in force')
    p.add_argument('--node', default='/fost_controller', help='the controller node')
    p.add_argument('--joint-states', default='/joint_states', help="the arm's joint states")
    p.add_argument('--record', type=Path, default=Path('live_tuning.json'),
                   help='the JSON record; an existing one of the same setup is resumed')
    p.add_argument('--bag', type=Path, default=None, metavar='DIR',
                   help='write one rosbag2 (MCAP) per episode under DIR: joint states, '
                        'commands, the reference and the record entry')
    p.add_argument('--out', type=Path, default=None, metavar='BEST.yaml',
                   help='write the best gains as a params file at the end')
    g = p.add_argument_group('search')
    g.add_argument('--search', choices=SEARCHES, default=DEFAULT_SEARCH,
                   help=f'cma: CMA-ES around the start; bayes: optuna TPE in a trust region '
                        f'(default {DEFAULT_SEARCH})')
    g.add_argument('--episodes', type=int, default=s.episodes, help='candidates to try')
    g.add_argument('--seed', type=int, default=s.seed)
    g.add_argument('--sigma', type=float, default=s.sigma,
                   help='step of log10(kp, kd, kupd, kupi) (0.02 = 4.7 %%)')
    g.add_argument('--order-sigma', type=float, default=s.order_sigma,
                   help='step of the orders mu, lambda')
    g.add_argument('--popsize', type=int, default=s.popsize, help='cma: 0 = pycma default')
    g.add_argument('--radius', type=float, default=s.radius,
                   help='bayes: trust region half-width in steps')
    g.add_argument('--bound', action='append', default=[], metavar='NAME=LO:HI',
                   help='the box (natural units; as scripts/tune): never left')
    g = p.add_argument_group('episode')
    g.add_argument('--duration', type=float, default=e.duration, help='tuning trajectory (s)')
    g.add_argument('--lead', type=float, default=0.2,
                   help='a trajectory starts this long after the newest state the tuner has '
                        '(s; more than its lag behind the arm)')
    g.add_argument('--move', type=float, default=e.move, help='return move (s)')
    g.add_argument('--settle', type=float, default=e.settle, help='hold after the return (s)')
    g = p.add_argument_group('safety limits (abort the episode at once)')
    g.add_argument('--max-error', type=float, default=lim.max_error, help='|r - theta| (rad)')
    g.add_argument('--max-velocity', type=float, default=lim.max_velocity,
                   help='|thetadot| (rad/s)')
    g.add_argument('--max-saturation', type=float, default=lim.max_saturation,
                   help='time at the torque limit per episode (s)')
    g = p.add_argument_group('connection')
    g.add_argument('--timeout', type=float, default=10.0,
                   help='wall s to wait for the node, an answer or a state')
    g.add_argument('--gate', default=None, metavar='TOPIC',
                   help='lockstep plant with recorder_window: meter it through its progress '
                        'topic (e.g. /recorder/progress) so every action lands at a defined '
                        'cycle')
    p.add_argument('--dry-run', action='store_true', help='print the plan; touch nothing')
    return p


def _gains_of(path: Path) -> tuple[list[float], Any]:
    from fost_controller.params_file import read_params_file

    from fost_study.tuning.records import gains_vector

    params = read_params_file(path)
    return gains_vector(params.gains), params


def _plan(args: argparse.Namespace, space: Any, x: Sequence[float] | None,
          configs: tuple[Any, Any, Any]) -> str:
    from fost_study.tuning.space import param_names

    episode, limits, search = configs
    per = episode.duration + episode.move + episode.settle + 2 * episode.lead
    lines = [f'[tune_live] plan: {search.episodes} candidates + the start gains on '
             f'{args.node} ({space.controller}), search {search.search} (seed {search.seed}, '
             f'sigma {search.sigma:g} in log10, {search.order_sigma:g} on the orders)',
             f'  episode: the paper\'s reference for {episode.duration:g} s through '
             f'{args.node}/joint_trajectory, then back to its start in {episode.move:g} s '
             f'and {episode.settle:g} s held (about {per:g} s of the arm per episode, '
             f'{per * (search.episodes + 1) / 60:.1f} min in all)',
             f'  abort at |r - theta| > {limits.max_error:g} rad, |thetadot| > '
             f'{limits.max_velocity:g} rad/s, > {limits.max_saturation:g} s at '
             f'+-{limits.effort_limit:g} N*m; then: best gains, hold, candidate discarded, '
             f'step x{search.shrink:g}',
             f'  record: {args.record}' + (' (exists: resumed)' if args.record.exists()
                                           else '')
             + (f'; a bag per episode under {args.bag}' if args.bag else ''),
             '  box (never left) and start gains:']
    names = param_names(space.controller)
    for n in space.searched:
        lo, hi = space.bounds[n]
        start = '(the node\'s)' if x is None else f'{x[names.index(n)]:.6g}'
        lines.append(f'    {n:6s} [{lo:g}, {hi:g}] {"log10" if space.is_log(n) else "linear"}'
                     f'  start {start}')
    return '\n'.join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run live tuning (see the module docstring); returns the exit status."""
    from fost_study.live_tuning.config import EpisodeConfig, Limits, SearchConfig
    from fost_study.live_tuning.record import RecordError
    from fost_study.live_tuning.runner import LiveError, run_live
    from fost_study.tuning.errors import TuneError
    from fost_study.tuning.space import build_space, parse_bound

    args = make_parser().parse_args(argv)
    try:
        episode = EpisodeConfig(args.duration, args.lead, args.move, args.settle)
        search = SearchConfig(args.search, args.episodes, args.seed, args.sigma,
                              args.order_sigma, args.popsize, args.radius)
        limits0 = Limits(args.max_error, args.max_velocity, args.max_saturation)
        x, params = _gains_of(args.params_file) if args.params_file else (None, None)
        controller = params.controller_type if params else 'fostfpid'
        space = build_space(controller, [parse_bound(b) for b in args.bound])
        if x is not None:
            space.coordinates(x)  # the start must lie in the box
        if args.bag is not None and args.bag.exists() and not args.bag.is_dir():
            raise ValueError(f'--bag {str(args.bag)!r} is a file, not a directory')
    except (ValueError, TuneError, OSError) as exc:
        print(f'tune_live: {exc}', file=sys.stderr)
        return 2
    if args.dry_run:
        print(_plan(args, space, x, (episode, limits0, search)))
        return 0
    from fost_study.live_tuning.ros_arm import ArmError, RosArm

    try:
        arm = RosArm(args.node, args.joint_states, args.timeout, args.gate)
    except ArmError as exc:
        print(f'tune_live: {exc}', file=sys.stderr)
        return 1
    try:
        if params is not None and arm.controller_type != controller:
            print(f'tune_live: {args.node} runs {arm.controller_type}, the params file is '
                  f'for {controller}', file=sys.stderr)
            return 2
        if x is None:
            x = arm.gains()
            controller = arm.controller_type
            space = build_space(controller, [parse_bound(b) for b in args.bound])
        limits = Limits(args.max_error, args.max_velocity, args.max_saturation,
                        arm.effort_limit)
        print(_plan(args, space, x, (episode, limits, search)))
        rec = run_live(arm, space, x, episode, limits, search, args.record,
                       arm_info={'backend': 'ros', 'node': args.node,
                                 'joint_states': args.joint_states, 'h': arm.h},
                       bag=args.bag)
        if args.out is not None:
            _write_best(args.out, controller, rec, params)
        best = rec['best']
        print(f'[tune_live] done: best OBF {best["obf"]:.6g} (episode {best["index"]}, start '
              f'{rec["episodes"][0]["obf"]:.6g}); {len(rec.get("aborts", []))} aborted; the '
              f'node keeps the best gains; record {args.record}')
        return 0
    except (RecordError, TuneError, ValueError) as exc:
        print(f'tune_live: {exc}', file=sys.stderr)
        return 2
    except (ArmError, LiveError) as exc:
        print(f'tune_live: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f'tune_live: interrupted; the record {args.record} resumes the run',
              file=sys.stderr)
        return 130
    finally:
        arm.close()


def _write_best(path: Path, controller: str, rec: dict[str, Any], params: Any) -> None:
    from fost_controller.params_file import ControllerParams, write_params_file

    from fost_study.tuning.records import vector_gains

    best = rec['best']
    header = (f'Gains tuned live by tune_live: OBF {best["obf"]:.6g} in episode '
              f'{best["index"]} (start {rec["episodes"][0]["obf"]:.6g}); record in the run '
              'directory',)
    write_params_file(path, ControllerParams(
        controller, vector_gains(best['gains']),
        h=params.h if params else None, memory=params.memory if params else None,
        effort_limit=params.effort_limit if params else None, header=header,
        alpha_integral=params.alpha_integral if params else None))


if __name__ == '__main__':
    sys.exit(main())
