"""Running nodes: executor choice, the spin loop, exit requests and every node's ``main``.

:func:`make_executor` (``FOST_EXECUTOR=events|single``), :func:`run_nodes` (SIGINT/SIGTERM
stop it cleanly; a node may ask to exit with a code), :func:`node_main` (the body of every
``main(args=None)``; exit codes of ``docs/design.md``), :func:`node_help` (``<node> --help``:
the node's parameters, nothing started).
"""

from __future__ import annotations

import gc
import os
import signal
import sys
from collections.abc import Callable, Iterable
from typing import Any

from rclpy.clock import Clock, ClockType


def steady_clock() -> Clock:
    """Return a steady (monotonic wall) clock, for timers that run while sim time stands."""
    return Clock(clock_type=ClockType.STEADY_TIME)


class ExitRequest:
    """A node's exit code for the process (the worst code wins) and its request to stop.

    :meth:`set_code` records the code the process must end with (a FAILED run) without stopping
    it; :meth:`request` also asks the spin loop (:func:`run_nodes`) to stop.
    """

    def __init__(self) -> None:
        self.code: int | None = None
        self.requested = False
        self.reason = ''
        self._listeners: list[Callable[[int], None]] = []

    def set_code(self, code: int, reason: str = '') -> None:
        """Record ``code`` (!= 0: a failure) for the eventual exit; keep running."""
        if self.code is None or code > self.code:
            self.code = int(code)
            self.reason = reason

    def request(self, code: int, reason: str = '') -> None:
        """Ask the spin loop to stop; ``code`` != 0 marks a failure."""
        self.set_code(code, reason)
        self.requested = True
        for cb in list(self._listeners):
            cb(self.code if self.code is not None else code)

    def add_listener(self, cb: Callable[[int], None]) -> None:
        """Call ``cb(code)`` when a stop is requested (immediately if it already was)."""
        self._listeners.append(cb)
        if self.requested and self.code is not None:
            cb(self.code)


def _config_errors() -> tuple[type[BaseException], ...]:
    from rclpy.exceptions import InvalidParameterTypeException, ParameterException
    from rclpy.impl.implementation_singleton import rclpy_implementation

    return (ValueError, ParameterException, InvalidParameterTypeException,
            rclpy_implementation.RCLError)


#: What a bad configuration raises at start-up: a core config's ValueError, rclpy's parameter
#: exceptions (wrong type, out of the descriptor's range) and ``RCLError`` (a params file that
#: is missing or not YAML, raised by ``rclpy.init``). The nodes' ``main`` turns them into one
#: "configuration error" line and exit code 2.
CONFIG_ERRORS = _config_errors()


#: Executors :func:`make_executor` builds.
EXECUTORS = ('events', 'single')


def make_executor(kind: str | None = None, context: Any = None) -> Any:
    """Return an executor: ``'events'`` or ``'single'`` (default: ``$FOST_EXECUTOR``, events).

    ``events`` is ``rclpy.experimental.EventsExecutor`` (C++ event queue): about 10x less
    overhead per callback than the ``SingleThreadedExecutor`` here (``scripts/bench_graph``);
    it does not support guard conditions (the nodes use none) and must be spun with a timeout
    (:func:`run_nodes` does).
    """
    kind = kind or os.environ.get('FOST_EXECUTOR', 'events') or 'events'
    if kind not in EXECUTORS:
        raise ValueError(f'executor = {kind!r} is not one of {EXECUTORS} (FOST_EXECUTOR)')
    if kind == 'events':
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


class _StopFlag:
    """SIGINT/SIGTERM handler: remember the signal; a second one raises KeyboardInterrupt."""

    def __init__(self) -> None:
        self.signum: int | None = None

    def __call__(self, signum: int, frame: Any) -> None:
        if self.signum is not None:
            raise KeyboardInterrupt
        self.signum = signum


def run_nodes(nodes: Iterable[Any], *, executor: Any = None, slice_s: float = 0.1,
              handle_signals: bool = True, poll: bool = False) -> int:
    """Spin ``nodes`` under one executor until SIGINT/SIGTERM or a node's exit request.

    ``poll``: never wait in the executor (``spin_once`` with a zero timeout, in a loop): the
    thread stays on its CPU and takes each message without being woken (a core busy).

    Nodes may carry an ``exit_request`` (:class:`ExitRequest`) and a ``close()`` method (final
    counters, stop threads); ``close()`` is called for each before returning, while the context
    is still valid (call ``rclpy.init(..., signal_handler_options=SignalHandlerOptions.NO)`` so
    that rclpy does not shut the context down on the signal first). The nodes are not destroyed.

    Returns
    -------
    int
        The highest exit code a node recorded or requested (0 for a clean stop by a signal;
        a plant whose run FAILED returns 1 even when the signal came first).

    """
    nodes = list(nodes)
    if not nodes:
        raise ValueError('run_nodes needs at least one node')
    context = nodes[0].context
    ex = executor if executor is not None else make_executor(context=context)
    for n in nodes:
        ex.add_node(n)
    stop = _StopFlag()
    previous: dict[signal.Signals, Any] = {}
    if handle_signals:
        for s in (signal.SIGINT, signal.SIGTERM):
            previous[s] = signal.signal(s, stop)
    requests = [n.exit_request for n in nodes if isinstance(getattr(n, 'exit_request', None),
                                                              ExitRequest)]
    # what start-up built (modules, nodes, tables) lives as long as the process: move it out of
    # the collector's generations so that no full collection walks it inside a 1 ms cycle
    gc.collect()
    gc.freeze()
    try:
        while stop.signum is None and context.ok():
            if any(r.requested for r in requests):
                break
            ex.spin_once(timeout_sec=0.0 if poll else slice_s)
    finally:  # a signal arriving while closing only sets the flag (handlers restored last)
        for n in nodes:
            close = getattr(n, 'close', None)
            if callable(close):
                try:
                    close()
                except Exception as exc:  # noqa: BLE001 - report, keep closing the others
                    print(f'{n.get_name()}: error while closing: {exc!r}', file=sys.stderr)
        for n in nodes:
            try:
                ex.remove_node(n)
            except Exception:  # noqa: BLE001
                pass
        try:
            ex.shutdown(timeout_sec=1.0)
        except Exception:  # noqa: BLE001
            pass
        for s, h in previous.items():
            signal.signal(s, h)
    codes = [r.code for r in requests if r.code is not None]
    return max(codes) if codes else 0


def help_requested(args: list[str] | None = None) -> bool:
    """Whether ``-h``/``--help`` comes before ``--ros-args`` in ``args`` (None: ``sys.argv``)."""
    argv = list(sys.argv[1:] if args is None else args)
    head = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    return '-h' in head or '--help' in head


def _describe(name: str, value: Any, d: Any) -> list[str]:
    """Lines of one parameter for :func:`node_help`."""
    from rclpy.parameter import Parameter

    kind = Parameter.Type(d.type).name.lower() if d is not None and d.type else type(
        value).__name__
    flags = [kind] + (['read-only'] if d is not None and d.read_only else [])
    line = f'  {name} ({", ".join(flags)}) = {value!r}'
    if d is not None and d.floating_point_range:
        r = d.floating_point_range[0]
        line += f'  range [{r.from_value:g}, {r.to_value:g}]'
    if d is not None and d.integer_range:
        r = d.integer_range[0]
        line += f'  range [{r.from_value}, {r.to_value}]'
    out = [line]
    if d is not None and d.description:
        out.append(f'      {d.description}')
    if d is not None and d.additional_constraints:
        out.append(f'      constraints: {d.additional_constraints}')
    return out


def node_help(factory: Callable[..., Any], name: str, args: list[str] | None = None,
              file: Any = None) -> int:
    """Print the parameters of ``factory``'s node (``<name> --help``) and return 0.

    The node is constructed once in a private context with discovery off
    (``ROS_AUTOMATIC_DISCOVERY_RANGE=OFF``: nothing outside the process sees it) and destroyed
    without being spun; its declarations (name, type, value, read-only, range, description)
    are recorded as they happen, so a node that refuses its configuration (``--ros-args`` are
    applied) still lists what it declared before, with the reason.
    """
    import rclpy

    file = sys.stdout if file is None else file
    argv = list(sys.argv[1:] if args is None else args)
    ros_args = argv[argv.index('--ros-args'):] if '--ros-args' in argv else []
    declared: dict[str, tuple[Any, Any]] = {}

    # mypy cannot check a class whose base is only known at run time (factory): the ignore
    class Probe(factory):  # type: ignore[misc, valid-type]
        def declare_parameters(self, namespace: str, parameters: Any,
                               ignore_override: bool = False) -> Any:
            result = super().declare_parameters(namespace, parameters, ignore_override)
            for p in result:
                declared[p.name] = (p.value, self.describe_parameter(p.name))
            return result

    Probe.__name__ = Probe.__qualname__ = getattr(factory, '__name__', 'Node')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'OFF'
    context = rclpy.Context()
    error = ''
    node = None
    try:
        rclpy.init(args=['help', *(ros_args or ['--ros-args']), '--log-level', 'fatal'],
                   context=context)
        node = Probe(context=context)
    except Exception as exc:  # noqa: BLE001 - a refused configuration: say it, list the rest
        error = f'{type(exc).__name__}: {exc}'
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown(context=context)
    print(f'{name}: a ROS 2 node; run it with {name} [--ros-args -p NAME:=VALUE '
          '| --params-file FILE | -r FROM:=TO ...]\n\nParameters (name (type) = value'
          + (' given the --ros-args' if ros_args else ', the default') + '):', file=file)
    own = {k: v for k, v in declared.items() if not k.startswith('qos_overrides.')}
    for pname, (value, d) in own.items():
        print('\n'.join(_describe(pname, value, d)), file=file)
    if len(own) < len(declared):
        print(f'  ... and {len(declared) - len(own)} qos_overrides.* parameters (the QoS of '
              'its topics, settable at start-up)', file=file)
    if error:
        print(f'\n(configured like this the node would not start: {error})', file=file)
    return 0


def node_main(factory: Callable[[], Any], name: str, args: list[str] | None = None) -> int:
    """Run one node as a process: the body of every node's ``main(args=None)``.

    ``-h``/``--help`` (before ``--ros-args``): :func:`node_help`, nothing started. Else
    ``rclpy.init`` (without rclpy's own signal handlers), build the node, spin it with
    :func:`run_nodes` until SIGINT/SIGTERM or the node's exit request (polling when the node
    has a true ``busy_poll`` attribute), destroy it, shut down.

    Returns
    -------
    int
        0 on a clean stop, the node's requested code (a plant whose run FAILED: 1), or 2 on a
        configuration error (:data:`CONFIG_ERRORS`), reported as one line on stderr.

    """
    import rclpy
    from rclpy.executors import ExternalShutdownException
    from rclpy.signals import SignalHandlerOptions

    if help_requested(args):
        return node_help(factory, name, args)
    node: Any = None
    code = 0
    try:
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        node = factory()
        code = run_nodes([node], poll=bool(getattr(node, 'busy_poll', False)))
    except (KeyboardInterrupt, ExternalShutdownException):
        request = getattr(node, 'exit_request', None)
        if isinstance(request, ExitRequest) and request.code is not None:
            code = request.code  # e.g. a FAILED run stays a failure
    except CONFIG_ERRORS as exc:  # bad parameter value/type, unreadable params file
        print(f'{name}: configuration error: {exc}', file=sys.stderr)
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return code
