"""The node graph of a study in one process: the container of the nodes of a plan.

:func:`main` (console script ``graph_container``) creates all the nodes of
:func:`~fost_study.graph_plan.plan_graph` in one process under one executor::

    graph_container --study noise --magnitude 0.01 --controller fostfpid [--params-file F]
        [--mode lockstep|realtime] [--duration S] [--rate HZ] [--seed N] [--all-stages]
        [--intra-process]
        [--nodes reference,disturbance,noise,plant] [--auth-key-file KEY]
        [--executor events|single] [--ros-args ...]

``--nodes`` holds only some nodes of the plan (the plant's process of ``scripts/run_graph
--deployment split``, :mod:`fost_study.deployment`): with ``--intra-process`` they are wired
among themselves and reach the others over DDS; ``--auth-key-file`` gives them the run key of
the graph they belong to (else the container writes a key of its own).

With ``--intra-process`` the lockstep data path is wired directly: every node is created with
``wired_inputs`` naming the inputs another node of the process produces (no subscription is
made for them), and the producer's :class:`fost_ros.composition.Outlet` calls the consumer's input
handler (``on_command``, ``on_joint_state``, ``on_reference``) inside its
publish. Every topic is still published (recorders and other processes see the whole graph).
The plant never steps inside such a call chain (see :mod:`arm_sim.plant_node`).

The plan itself (:func:`plan_graph`, the stages of each study): :mod:`fost_study.graph_plan`,
re-exported here.
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fost_study.graph_plan import (
    CLOCK_PERIOD,
    HANDLERS,
    KNOWN_NODES,
    MODES,
    NOISE_PER_MAX,
    RATES,
    REALTIME_MAX_GAP,
    RECORDER_WINDOW,
    GraphOptions,
    NodeSpec,
    add_graph_arguments,
    arm_urdf,
    effective_gains,
    options_from_args,
    params_yaml,
    plan_graph,
    recorder_spec,
)
from fost_study.writer_wiring import use_run_key, write_run_key

#: The plan's names, re-exported for the callers of ``fost_study.graph_container``.
__all__ = [
    'CLOCK_PERIOD',
    'HANDLERS',
    'KNOWN_NODES',
    'MODES',
    'NOISE_PER_MAX',
    'RATES',
    'REALTIME_MAX_GAP',
    'RECORDER_WINDOW',
    'GraphOptions',
    'NodeSpec',
    'add_graph_arguments',
    'arm_urdf',
    'build_nodes',
    'effective_gains',
    'main',
    'options_from_args',
    'params_yaml',
    'plan_graph',
    'recorder_spec',
]


def _split_ros_args(argv: list[str]) -> tuple[list[str], list[str]]:
    if '--ros-args' in argv:
        i = argv.index('--ros-args')
        return argv[:i], argv[i:]
    return argv, []


def build_nodes(specs: Sequence[NodeSpec], context: Any) -> list[Any]:
    """Instantiate the spec'd node classes in ``context``; wire the in-process inputs."""
    nodes: dict[str, Any] = {}
    try:
        for s in specs:
            cls = getattr(importlib.import_module(s.module), s.cls)
            nodes[s.name] = cls(wired_inputs=s.wired_inputs, context=context)
    except BaseException:
        for n in nodes.values():
            n.destroy_node()
        raise
    # consumer s, input role -> producer outlet on the same topic; sinks run in the order they
    # are connected, and the reference node answers state k with r_{k+1}, needed one step
    # later: it is served last, after the measurement path to the controller (disturbance,
    # noise), which is then on the wire ~0.2 ms sooner
    for s in sorted(specs, key=lambda s: s.name == 'reference'):
        raw = bool(getattr(nodes[s.name], 'cdr_inputs', False))  # takes CDR bytes as well
        for role in s.wired_inputs:
            topic = s.inputs[role]
            handler = getattr(nodes[s.name], HANDLERS[role])
            for p in specs:
                for attr, t in p.outputs.items():
                    if t == topic:
                        outlet = getattr(nodes[p.name], attr)
                        if outlet.publisher.topic_name != topic:
                            raise RuntimeError(f'{p.name}.{attr} publishes '
                                               f'{outlet.publisher.topic_name}, planned {topic}')
                        outlet.connect(handler, raw=raw)
    return [nodes[s.name] for s in specs]


def main(args: list[str] | None = None) -> int:
    """Run a study's nodes in one process (see the module docstring); exit code 1 on failure."""
    import rclpy
    from fost_ros.runtime import CONFIG_ERRORS, make_executor, run_nodes
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    argv = list(sys.argv[1:] if args is None else args)
    ours, ros = _split_ros_args(argv)
    parser = argparse.ArgumentParser(prog='graph_container', description=__doc__.split('\n')[0])
    add_graph_arguments(parser)
    parser.add_argument('--intra-process', action='store_true',
                        help='deliver the data path in-process (Outlet.connect)')
    parser.add_argument('--executor', choices=('events', 'single'), default=None)
    parser.add_argument('--nodes', default=None, metavar='NAME,...',
                        help='hold only these nodes of the plan (comma separated; one the study '
                             'does not plan is skipped): in-process wiring only among them, DDS '
                             f'for the others; names: {",".join(KNOWN_NODES)} (default: all)')
    parser.add_argument('--auth-key-file', default=None, metavar='FILE',
                        help="the graph's run key (run_graph's, mode 0600) shared with the "
                             'nodes of other processes; default: a new key for this process')
    ns = parser.parse_args(ours)
    held: tuple[str, ...] | None = None
    if ns.nodes is not None:
        held = tuple(n.strip() for n in ns.nodes.split(',') if n.strip())
        bad = [n for n in held if n not in KNOWN_NODES]
        if bad or not held:
            parser.error(f'--nodes {ns.nodes!r}: {bad or "no node"} not in {list(KNOWN_NODES)}')
    try:
        opts = options_from_args(ns)
        plan = plan_graph(opts, composed=True, intra_process=ns.intra_process and held is None,
                          wired=held if ns.intra_process and held is not None else None)
    except ValueError as exc:
        parser.error(str(exc))
    specs = [s for s in plan if held is None or s.name in held]
    if not specs:
        parser.error(f'--nodes {ns.nodes!r}: none of them is in the plan '
                     f'{[s.name for s in plan]}')
    key_dir = tempfile.mkdtemp(prefix='graph_container_')  # mode 0700
    if ns.auth_key_file:
        use_run_key(specs, Path(ns.auth_key_file).resolve())
    else:
        write_run_key(specs, Path(key_dir))  # the nodes' auth_key_file (0600)
    fd, path = tempfile.mkstemp(prefix='graph_container_', suffix='.yaml')  # mode 0600
    with os.fdopen(fd, 'w') as f:
        f.write(params_yaml(specs))
    ctx_args = ['--ros-args', '--params-file', path]
    for s in specs:
        ctx_args += s.ros_args(targeted=True)[1:]
    if ros:
        ctx_args += ros[1:]
    context = rclpy.Context()
    nodes: list[Any] = []
    code = 0
    try:
        rclpy.init(args=['graph_container', *ctx_args], context=context,
                   signal_handler_options=SignalHandlerOptions.NO)
        nodes = build_nodes(specs, context)
        wiring = ({s.name: s.wired_inputs for s in specs} if ns.intra_process
                  else 'none (DDS between the nodes)')
        if held is not None:
            wiring = ({s.name: s.wired_inputs for s in specs} if ns.intra_process
                      else 'none (DDS between the nodes)')
            wiring = f'{wiring}, DDS to {[s.name for s in plan if s.name not in held]}'
        nodes[0].get_logger().info(f'graph_container: {[s.name for s in specs]} in one '
                                   f'process; in-process wiring {wiring}')
        code = run_nodes(nodes, executor=make_executor(ns.executor, context=context))
    except (KeyboardInterrupt, ExternalShutdownException):
        codes = [n.exit_request.code for n in nodes
                 if getattr(getattr(n, 'exit_request', None), 'code', None) is not None]
        code = max(codes, default=0)  # e.g. a FAILED run stays a failure
    except CONFIG_ERRORS as exc:
        print(f'graph_container: configuration error: {exc}', file=sys.stderr)
        code = 2
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=context)
        os.unlink(path)
        import shutil

        shutil.rmtree(key_dir, ignore_errors=True)
    return code


if __name__ == '__main__':
    sys.exit(main())
