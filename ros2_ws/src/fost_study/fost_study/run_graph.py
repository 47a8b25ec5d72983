"""Run one study case through the ROS 2 node graph (``scripts/run_graph``).

Every node of :func:`fost_study.graph_container.plan_graph` is started as its own process
from the installed executable (``ros2_ws/install/<pkg>/lib/<pkg>/<exe>``, exactly what
``ros2 run <pkg> <exe>`` starts) with ``--ros-args --params-file <generated yaml>`` and its
``-r from:=to`` remaps; ``--composed`` starts one ``graph_container`` process instead
(``--intra-process``: in-process delivery on the data path). ``--record BAG`` adds a
``recorder_node`` process (it is running and subscribed before the plant starts, and stopped
last so that it drains). ``--view`` adds a ``viz_node`` process (a Foxglove WebSocket server on
``--view-port``, forwarding at ``--view-rate`` Hz per topic; :mod:`fost_study.live_view`):
run_graph prints its ``ws://`` URL once it listens and stops it with the graph.

Sequence: every process is started at once, each in its own process group, with
``PR_SET_PDEATHSIG`` so that no child outlives this process. run_graph waits until every node
has published its latched ``~/counters`` (constructed, parameters valid) and ``/joint_states``
has its planned subscribers, then subscribes ``/joint_states`` itself: that "go" subscription is
the last one the plant waits for (``wait_for_subscribers``) before it publishes state 0, so the
imports of all processes overlap and nothing (a recorder) misses the start. Then it waits for
``/plant/status`` FINISHED or FAILED (or a child exiting, the timeout, SIGINT/SIGTERM), stops
the children (SIGINT to the graph, then to the recorder so that it drains; SIGTERM, then SIGKILL
after ``--grace`` seconds), collects their exit codes and last counters, and prints the summary.
Exit status: 0 only when the run FINISHED and every child exited 0; 1 when the run failed or a
node failed; 2 on a usage or configuration error; 130 when interrupted.

Gains: ``--params-file FILE``, else the shipped ``share/fost_controller/config/<controller>.yaml``
(what ``run_study`` runs), else with ``--default-gains`` the node's built-in
``DEFAULT_GAINS``. The file is checked before anything starts
(:func:`fost_controller.params_file.check_params_file`: exists, is YAML, has the
``fost_controller`` key, doubles written as doubles, the controller's gains); the summary, the
bag's run configuration and ``--json`` name it and give the gains.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from fost_study.graph_monitor import Monitor
from fost_study.graph_processes import Child, GraphError, executable, pin_by_default, pin_plan

_STATE_NAMES = {0: 'RUNNING', 1: 'FINISHED', 2: 'FAILED'}
#: Processes that watch the loop and are not part of it (never SCHED_FIFO, never pinned).
OBSERVERS = ('recorder', 'viz')


class _Interrupted:
    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        self.signum = signum


def build_children(args: argparse.Namespace, opts: Any, tmp: Path) -> tuple[list[Child],
                                                                             list[Any]]:
    """Return the processes to start (recorder first, plant last) and the node specs."""
    from fost_study.deployment import container_nodes, process_groups, wired_nodes
    from fost_study.graph_container import (
        KNOWN_NODES,
        RECORDER_WINDOW,
        params_yaml,
        plan_graph,
        recorder_spec,
    )

    deployment, intra = deployment_of(args)
    specs = plan_graph(opts, wired=wired_nodes(KNOWN_NODES, deployment, intra))
    extra = [recorder_spec(opts)] if opts.record else []
    if getattr(args, 'view', False):
        from fost_study.live_view import viz_spec

        extra.append(viz_spec(specs, args.view_port, args.view_rate))
    from fost_ros.input_guard import write_private

    from fost_study.writer_wiring import write_run_key

    key = write_run_key(specs + extra, tmp)  # per-run key, 0600 in the 0700 temp dir
    params = tmp / 'params.yaml'
    write_private(params, params_yaml(specs + extra))
    children: list[Child] = []
    by_name = {s.name: s for s in specs + extra}
    extra_names = {s.name for s in extra}  # the recorder and the view: always their own
    held = container_nodes(deployment)  # split / driver: the nodes of the graph_container
    for group in [(s.name,) for s in extra] + process_groups([s.name for s in specs],
                                                              deployment):
        if group[0] not in extra_names and (deployment == 'composed' or group[0] in held):
            # one graph_container: it plans the same graph and holds this group's nodes,
            # wired among themselves, pointed at this run's key (one key per run)
            cmd = [str(executable('fost_study', 'graph_container')),
                   *container_args(args, opts.extra_subscribers + (1 if opts.record else 0)),
                   '--auth-key-file', str(key)]
            if held:
                cmd += ['--nodes', ','.join(group)]
            if opts.record:
                cmd += ['--recorder-window', str(RECORDER_WINDOW)]
            if intra:
                cmd.append('--intra-process')
            if args.executor:
                cmd += ['--executor', args.executor]
            children.append(Child('graph_container', list(group), cmd))
        else:
            s = by_name[group[0]]
            children.append(Child(s.name, [s.name], [str(executable(s.package, s.executable)),
                                                      *s.ros_args(str(params))]))
    for item in args.exe or []:  # experiments: run a node through another command line
        name, _, command = item.partition('=')
        match = [c for c in children if c.name == name]
        if not match or not command:
            raise GraphError(f'--exe {item!r}: expected NODE=COMMAND with NODE one of '
                             f'{[c.name for c in children]}')
        match[0].cmd = [*shlex.split(command), *match[0].cmd[1:]]
    return children, specs + extra


def deployment_of(args: argparse.Namespace) -> tuple[str, bool]:
    """Return ``(deployment, intra_process)`` of run_graph's options (GraphError if they clash)."""
    from fost_study.deployment import resolve_deployment

    try:
        out = resolve_deployment(getattr(args, 'deployment', None),
                                 bool(getattr(args, 'composed', False)),
                                 bool(getattr(args, 'intra_process', False)))
    except ValueError as exc:
        raise GraphError(str(exc)) from None
    if getattr(args, 'busy_poll', False) and out[0] not in ('split', 'separate'):
        raise GraphError(f'--busy-poll needs the controller in a process of its own (deployment '
                         f'split or separate), not {out[0]}: a graph_container does not poll')
    return out


def view_url(child: Child, port: int, monitor: Monitor, wait: float) -> str:
    """Return the URL the viz child announced (waiting up to ``wait`` s for its log line)."""
    from fost_study.live_view import VIEW_HOST, announced_url

    end = time.monotonic() + wait
    while (url := announced_url(child.tail)) is None:
        if time.monotonic() > end or not child.alive():
            return f'ws://{VIEW_HOST}:{port}' if port else ''
        monitor.spin(0.05)
    return url


def container_args(args: argparse.Namespace, extra_subscribers: int) -> list[str]:
    """Return the study options as graph_container takes them."""
    out = ['--study', args.study, '--magnitude', repr(args.magnitude), '--controller',
           args.controller, '--mode', args.mode, '--duration', repr(args.duration), '--seed',
           str(args.seed), '--rate', str(getattr(args, 'rate', 1000)), '--extra-subscribers',
           str(extra_subscribers),
           '--realtime-loop', args.realtime_loop, '--realtime-spin', repr(args.realtime_spin)]
    if args.gains_file:
        out += ['--params-file', str(Path(args.gains_file).resolve())]
    if args.all_stages:
        out.append('--all-stages')
    if not args.use_sim_time:
        out.append('--no-sim-time')
    if args.busy_poll:
        out.append('--busy-poll')
    if args.reading:
        out += ['--reading', str(Path(args.reading).resolve())]
    for item in args.reading_set:
        out += ['--set', item]
    return out


def stop_children(children: list[Child], grace: float, monitor: Monitor | None) -> None:
    """SIGINT the graph, then the recorder; escalate to SIGTERM and SIGKILL after ``grace``.

    A process whose nodes have not all come up gets SIGTERM at once: it may still be
    importing, where SIGINT raises a KeyboardInterrupt traceback; SIGTERM ends it quietly
    (and stops it cleanly once its handler is installed).
    """
    groups = [[c for c in children if c.name != 'recorder'],
              [c for c in children if c.name == 'recorder']]
    for group in groups:
        for c in group:  # SIGTERM to one still starting: a SIGINT inside an import prints a trace
            up = monitor is not None and all(n in monitor.counters for n in c.nodes)
            c.signal(signal.SIGINT if up else signal.SIGTERM)
        for sig, label in ((signal.SIGTERM, 'SIGTERM'), (signal.SIGKILL, 'SIGKILL')):
            end = time.monotonic() + grace
            while any(c.alive() for c in group) and time.monotonic() < end:
                if monitor is not None:
                    monitor.spin(0.05)
                else:
                    time.sleep(0.05)
            for c in group:
                if c.alive():
                    c.killed = label
                    c.signal(sig)
        for c in group:
            if c.proc is not None:
                try:
                    c.proc.wait(timeout=grace)
                except subprocess.TimeoutExpired:
                    pass
    if monitor is not None:
        monitor.spin(0.1)


def resolve_gains(args: argparse.Namespace) -> tuple[str | None, str]:
    """Return ``(gains file or None, the gains on one line)`` of run_graph's options.

    Sets ``args.gains_file`` to the shipped ``config/<controller>.yaml`` when no file is given
    (``--default-gains``: None, the node's built-in gains). The gains are what the node runs:
    its defaults with what the file sets on top. GraphError: a file the node would refuse or
    ignore.
    """
    from fost_controller.params_file import ParamsFileError, gains_summary

    from fost_study.graph_container import effective_gains

    if getattr(args, 'default_gains', False):
        if args.gains_file:
            raise GraphError('--default-gains and --params-file exclude each other')
        return None, ('controller_node defaults (DEFAULT_GAINS): '
                      + gains_summary(effective_gains(None, args.controller)))
    if not args.gains_file:
        from fost_study.run_study import shipped_params_dir

        args.gains_file = str(shipped_params_dir() / f'{args.controller}.yaml')
    try:
        gains = effective_gains(args.gains_file, args.controller)
    except ParamsFileError as exc:
        raise GraphError(str(exc)) from None
    return str(Path(args.gains_file).resolve()), gains_summary(gains)


def run(args: argparse.Namespace) -> dict[str, Any]:
    """Start, supervise and stop the graph; return the summary (``summary['ok']``)."""
    from fost_study.graph_container import options_from_args

    gains_file, gains = resolve_gains(args)
    print(f'run_graph: gains {gains_file or "(none)"}: {gains}', file=sys.stderr, flush=True)
    try:
        opts = options_from_args(args, record=args.record)
    except ValueError as exc:
        raise GraphError(str(exc)) from None
    # run_graph's own "go" subscription is the last /joint_states subscriber the plant awaits;
    # the live view is one more (it sees the run from state 0)
    view = bool(getattr(args, 'view', False))
    opts = dataclasses.replace(opts, extra_subscribers=opts.extra_subscribers + 1 + int(view))
    deployment, intra = deployment_of(args)
    if not 0 <= args.rt_priority <= 99:
        raise GraphError(f'--rt-priority {args.rt_priority} is not in 0..99')
    if args.record and Path(args.record).exists():
        raise GraphError(f'--record {args.record} exists already; choose a new path')
    if view and not args.dry_run:
        from fost_study.live_view import check_port

        try:
            check_port(args.view_port)
        except ValueError as exc:
            raise GraphError(str(exc)) from None
    tmpdir = tempfile.TemporaryDirectory(prefix='run_graph_')
    tmp = Path(tmpdir.name)
    children, specs = build_children(args, opts, tmp)
    node_names = [s.name for s in specs]
    if args.dry_run:
        for c in children:
            print(' '.join(c.cmd))
        print(f'# {tmp / "params.yaml"}:\n' + (tmp / 'params.yaml').read_text())
        return {'ok': True, 'dry_run': True, 'gains_file': gains_file, 'gains': gains}

    env = dict(os.environ)
    if args.executor:
        env['FOST_EXECUTOR'] = args.executor
    env.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    interrupted = _Interrupted()
    previous = {s: signal.signal(s, interrupted) for s in (signal.SIGINT, signal.SIGTERM)}
    monitor = Monitor(node_names)
    t_launch = time.monotonic()
    failure = ''
    wall_run: float | None = None
    cpu_wall = 0.0
    t_go = t_end = t_stopped = t_launch
    url = ''
    pins: dict[str, frozenset[int]] = {}
    try:
        # all at once: the plant holds state 0 until run_graph's own "go" subscription
        loop = sorted((c for c in children if c.name not in OBSERVERS),
                      key=lambda c: 'plant' not in c.nodes)  # the plant's process first
        pin = getattr(args, 'pin_cpus', False)
        if pin is None:  # neither --pin-cpus nor --no-pin-cpus
            pin = pin_by_default(args.mode, len(loop))
        pins = pin_plan([c.name for c in loop]) if pin else {}
        for c in children:  # the recorder and the view never compete with the loop
            c.start(env, not args.quiet,
                    args.rt_priority if c.name not in OBSERVERS else 0,
                    pins.get(c.name, frozenset()))
        # ---- wait until every node is constructed (its latched ~/counters arrived)
        waiting = list(node_names)
        deadline = time.monotonic() + args.startup_timeout
        while waiting and not failure and interrupted.signum is None:
            monitor.spin(0.1)
            waiting = [n for n in waiting if n not in monitor.counters]
            dead = [c for c in children if not c.alive()]
            if dead:
                tail = '\n    '.join(dead[0].tail[-8:])
                failure = (f'{dead[0].name} exited with code {dead[0].proc.returncode} during '
                           f'start-up:\n    {tail}')
            elif time.monotonic() > deadline:
                failure = f'nodes {waiting} not up within {args.startup_timeout:g} s'
        if not failure and interrupted.signum is None:
            plant_spec = next(s for s in specs if s.name == 'plant')
            want = plant_spec.parameters['wait_for_subscribers'] - opts.extra_subscribers
            while (monitor.subscribers('/joint_states') < want and not failure
                   and time.monotonic() < deadline):
                monitor.spin(0.05)
            if opts.record:
                # the recorder must hear every node's first outputs, not only state 0: wait
                # until its readers are matched with every graph node's writer (what its
                # counters report; discovery alone does not mean the first messages reach it)
                produced = sorted({t for s in specs for t in s.outputs.values()})
                while not failure:
                    heard = monitor.counters.get('recorder', {})
                    deaf = [t for t in produced if heard.get(f'matched:{t}', 0) < 1]
                    if not deaf:
                        break
                    if time.monotonic() > deadline:
                        failure = (f'the recorder did not match the publishers of {deaf} '
                                   f'within {args.startup_timeout:g} s')
                    monitor.spin(0.05)
                monitor.spin(0.1)
            if view:
                url = view_url(next(c for c in children if c.name == 'viz'), args.view_port,
                               monitor, 5.0)
                print(f'run_graph: live view: open {url} in Foxglove (Open connection -> '
                      'Foxglove WebSocket)' if url else 'run_graph: live view: viz_node did '
                      'not announce its port (see its output)', file=sys.stderr, flush=True)
            monitor.spin(0.2)  # let the participants match each other too
            monitor.go()  # the plant's last awaited subscriber: it publishes state 0
        t_go = time.monotonic()
        t_start = time.monotonic()
        t_cpu: float | None = None  # CPU is measured from RUNNING (imports done) to the end
        timeout = args.timeout if args.timeout is not None else (
            0.0 if opts.duration == 0 else 120.0 + 20.0 * opts.duration)
        while not failure and interrupted.signum is None:
            monitor.spin(0.05)
            st = monitor.status
            if monitor.started:
                monitor.ungo()
            if st is not None and t_cpu is None:
                t_cpu = time.monotonic()
                for c in children:
                    c.cpu0 = c.cpu_seconds() or 0.0
            if st is not None and st[0] in (1, 2):
                break
            dead = [c for c in children if not c.alive()]
            if dead:
                tail = '\n    '.join(dead[0].tail[-8:])
                failure = (f'{dead[0].name} exited with code {dead[0].proc.returncode} before '
                           f'the run ended:\n    {tail}')
            elif timeout and time.monotonic() - t_start > timeout:
                failure = f'no FINISHED/FAILED status within --timeout {timeout:g} s'
        t_end = time.monotonic()
        for c in children:
            c.cpu1 = c.cpu_seconds()
        cpu_wall = (t_end - t_cpu) if t_cpu is not None else 0.0
        if monitor.status is not None and monitor.status[0] in (1, 2):
            monitor.spin(0.3)  # the plant's final counters
        wall_run = t_end - t_start
    finally:
        stop_children(children, args.grace, monitor)
        t_stopped = time.monotonic()
        monitor.close()
        for s, h in previous.items():
            signal.signal(s, h)
        tmpdir.cleanup()

    status = monitor.status
    state = _STATE_NAMES.get(status[0], '?') if status else 'NONE'
    plant_counters = monitor.counters.get('plant', {})
    sim_time = status[2] if status else 0.0
    wall = plant_counters.get('wall_us', 0) / 1e6 or (wall_run or 0.0)
    nodes: dict[str, Any] = {}
    for c in children:
        cpu = None
        if c.cpu1 is not None and cpu_wall > 0:
            cpu = 100.0 * (c.cpu1 - c.cpu0) / cpu_wall
        rc = c.proc.returncode if c.proc is not None else None
        for n in c.nodes:
            nodes[n] = {'process': c.name, 'pid': c.proc.pid if c.proc else None,
                        'exit_code': rc, 'killed': c.killed, 'cpu_pct': cpu,
                        'counters': monitor.counters.get(n, {}),
                        'last_rejection': monitor.last_rejection.get(n, '')}
    bad = [c.name for c in children if c.proc is None or c.proc.returncode != 0 or c.killed]
    if interrupted.signum is not None and not failure:
        failure = f'interrupted by signal {interrupted.signum}'
    if not failure and state != 'FINISHED':
        failure = f'plant status {state}' + (f': {status[3]}' if status else '')
    if not failure and bad:
        failure = f'nodes failed or had to be killed: {bad}'
    summary = {
        'ok': not failure, 'failure': failure, 'status': state,
        'detail': status[3] if status else '', 'steps': status[1] if status else 0,
        'sim_time': sim_time, 'wall_s': wall, 'startup_s': t_go - t_launch,
        'run_s': t_end - t_go, 'stop_s': t_stopped - t_end,
        'rtf': sim_time / wall if wall > 0 else 0.0,
        'study': opts.study, 'magnitude': opts.magnitude, 'controller': opts.controller,
        'mode': opts.mode, 'h': opts.h, 'rate_hz': round(1.0 / opts.h),
        'deployment': deployment, 'composed': deployment == 'composed',
        'intra_process': intra, 'all_stages': opts.all_stages,
        'record': opts.record, 'nodes': nodes,
        'interrupted': interrupted.signum is not None,
        'pinned_cpus': {name: sorted(cpus) for name, cpus in pins.items()},
        'gains_file': gains_file, 'gains': gains,
    }
    if view:
        summary['view_url'] = url
    return summary


def print_summary(s: dict[str, Any], file: Any = sys.stdout) -> None:
    """Human-readable summary: the run line, then one line per node."""
    how = {'split': 'split (plant process + controller process)',
           'driver': 'driver (plant alone + stages with the controller)',
           'in_driver': "in_driver (the controller in the plant's process)",
           'separate': 'separate processes'}.get(s.get('deployment', ''), 'composed')
    if s.get('deployment') == 'composed' and s['intra_process']:
        how += ' intra-process'
    print(f"run_graph: {s['status']} {s['study']} (magnitude {s['magnitude']:g}) "
          f"{s['controller']} {s['mode']} at {s.get('rate_hz', 1000)} Hz, {how}: "
          f"{s['steps']} steps, {s['sim_time']:.3f} s "
          f"simulated in {s['wall_s']:.3f} s wall, real-time factor {s['rtf']:.3f}", file=file)
    if s['detail']:
        print(f"  plant: {s['detail']}", file=file)
    if 'gains' in s:
        print(f"  gains: {s['gains_file'] or '(no file)'}: {s['gains']}", file=file)
    print(f"  wall clock: start-up {s['startup_s']:.2f} s, run {s['run_s']:.2f} s, stop "
          f"{s['stop_s']:.2f} s", file=file)
    print(f"  {'node':16s} {'pid':>7s} {'exit':>5s} {'cpu%':>6s}  counters (non-zero)",
          file=file)
    for name, n in s['nodes'].items():
        cpu = f"{n['cpu_pct']:.1f}" if n['cpu_pct'] is not None else '-'
        rc = '-' if n['exit_code'] is None else str(n['exit_code'])
        if n['killed']:
            rc += '!'
        nz = ' '.join(f'{k}={v}' for k, v in n['counters'].items() if v)
        print(f"  {name:16s} {n['pid'] or '-':>7} {rc:>5s} {cpu:>6s}  {nz}", file=file)
        if n['last_rejection']:
            print(f"  {'':16s} last rejection: {n['last_rejection']}", file=file)
    if not s['ok']:
        print(f"run_graph: FAILED: {s['failure']}", file=file)


def make_parser() -> argparse.ArgumentParser:
    """Return the command-line parser of scripts/run_graph."""
    from fost_study.deployment import DEFAULT_DEPLOYMENT, DEPLOYMENTS
    from fost_study.graph_container import add_graph_arguments

    p = argparse.ArgumentParser(prog='run_graph', description=__doc__.split('\n')[0])
    add_graph_arguments(p)
    p.add_argument('--deployment', choices=DEPLOYMENTS, default=None,
                   help=f'which nodes share a process (default {DEFAULT_DEPLOYMENT}): split = '
                        'the plant with the reference, disturbance and noise stages in one '
                        'graph_container (wired in-process), the controller its own process; '
                        'driver = the plant alone, the stages and the controller in one '
                        'graph_container (wired in-process); in_driver = the controller loaded '
                        "into the arm's process: plant, stages and controller in one "
                        'graph_container, the whole loop in-process, every topic still '
                        'published (the deployment for a real arm); separate = every node its '
                        'own process; composed = all in one process')
    p.add_argument('--composed', action='store_true',
                   help='alias of --deployment composed')
    p.add_argument('--intra-process', action='store_true',
                   help='composed: in-process delivery on the data path (alone: implies '
                        '--deployment composed; split, driver and in_driver always wire their '
                        'container process)')
    p.add_argument('--record', default=None, metavar='BAG',
                   help='record the run to this (new) bag directory with recorder_node')
    p.add_argument('--view', action='store_true',
                   help='watch the run live: also start viz_node, a Foxglove WebSocket server '
                        'on --view-port (its ws:// URL is printed)')
    p.add_argument('--view-port', type=int, default=8765, metavar='PORT',
                   help='TCP port of the live view on 127.0.0.1 (1-65535; 0: any free port)')
    p.add_argument('--view-rate', type=float, default=30.0, metavar='HZ',
                   help='live view display rate: messages per topic and second (0 < HZ <= '
                        '10000)')
    p.add_argument('--executor', choices=('events', 'single'), default=None,
                   help='executor of the arm_sim nodes and the container ($FOST_EXECUTOR)')
    p.add_argument('--timeout', type=float, default=None,
                   help='wall seconds for the run (default 120 + 20 x duration; 0 = none)')
    p.add_argument('--startup-timeout', type=float, default=90.0,
                   help='wall seconds for the nodes to come up')
    p.add_argument('--grace', type=float, default=5.0,
                   help='seconds between SIGINT, SIGTERM and SIGKILL when stopping')
    p.add_argument('--rt-priority', type=int, default=0, metavar='P',
                   help='run the graph processes SCHED_FIFO at priority P (1-99; 0 = normal), '
                        'as a real robot would; needs the privilege')
    p.add_argument('--pin-cpus', action=argparse.BooleanOptionalAction, default=None,
                   help="pin each of the loop's processes (plant side first, then the "
                        'controller) to a CPU of its own (sched_setaffinity; no privilege '
                        'needed); the recorder and the view stay unpinned. Default: pinned in '
                        'realtime mode when the loop has two or more processes and the machine '
                        'as many CPUs (split, driver), else not')
    p.add_argument('--exe', action='append', metavar='NODE=COMMAND',
                   help='experiments (profiling, another executor): start NODE with COMMAND '
                        'instead of its installed executable; its --ros-args are appended')
    p.add_argument('--quiet', action='store_true', help="do not echo the nodes' output")
    p.add_argument('--json', action='store_true',
                   help='print the summary as one JSON object on the last line')
    p.add_argument('--dry-run', action='store_true',
                   help='print the commands and the parameters file, start nothing')
    p.add_argument('--default-gains', action='store_true',
                   help="run the controller node's built-in DEFAULT_GAINS instead of the "
                        'shipped config/<controller>.yaml (the default without --params-file)')
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of scripts/run_graph."""
    parser = make_parser()
    args = parser.parse_args(argv)
    if args.duration < 0 or not math.isfinite(args.duration):
        parser.error(f'--duration {args.duration} must be finite >= 0')
    for flag, value, low in (('--timeout', args.timeout, 0.0), ('--grace', args.grace, None),
                             ('--startup-timeout', args.startup_timeout, None)):
        if value is None:
            continue
        ok = math.isfinite(value) and (value >= low if low is not None else value > 0)
        if not ok:
            parser.error(f'{flag} {value} must be finite and '
                         + ('>= 0 (0 = none)' if low is not None else '> 0') + ' (s)')
    if not 0 <= args.view_port <= 65535:
        parser.error(f'--view-port {args.view_port} is not a TCP port: valid range 1..65535 '
                     '(0: any free port)')
    if not (math.isfinite(args.view_rate) and 0.0 < args.view_rate <= 1e4):
        parser.error(f'--view-rate {args.view_rate} is out of range: valid range 0 < HZ <= '
                     '10000 (messages per topic and second)')
    try:
        summary = run(args)
    except GraphError as exc:
        print(f'run_graph: error: {exc}', file=sys.stderr)
        return 2
    if summary.get('dry_run'):
        return 0
    print_summary(summary, sys.stdout if not args.json else sys.stderr)
    if args.json:
        print(json.dumps(summary, sort_keys=True), flush=True)
    if summary['interrupted']:
        return 130
    return 0 if summary['ok'] else 1


if __name__ == '__main__':
    sys.exit(main())
