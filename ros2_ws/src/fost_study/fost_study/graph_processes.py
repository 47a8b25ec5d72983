"""The child processes of ``scripts/run_graph``: start, watch, signal one node process.

:func:`executable` finds an installed console script where ``ros2 run`` looks for it;
:class:`Child` starts it in its own process group with ``PR_SET_PDEATHSIG`` (it dies with
run_graph), optionally ``SCHED_FIFO``, keeps the tail of its output (echoed ``[name] ...``) and
reads its CPU time (psutil).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ['Child', 'GraphError', 'executable', 'pin_by_default', 'pin_plan']

_PR_SET_PDEATHSIG = 1


class GraphError(RuntimeError):
    """A failure to report as one line (no traceback)."""


def executable(package: str, exe: str) -> Path:
    """Path of an installed console script, where ``ros2 run`` looks for it."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = Path(get_package_prefix(package))
    except PackageNotFoundError:
        raise GraphError(f'package {package} is not installed (no ament index entry): '
                         'run scripts/setup, or source the workspace') from None
    path = prefix / 'lib' / package / exe
    if not path.is_file():
        raise GraphError(f'{path} does not exist: run scripts/setup')
    return path


def _libc_prctl() -> Any:
    if not sys.platform.startswith('linux'):
        return None
    import ctypes

    try:
        return ctypes.CDLL(None).prctl
    except (OSError, AttributeError):
        return None


_PRCTL = _libc_prctl()


def _child_setup(rt_priority: int = 0, cpus: frozenset[int] = frozenset()) -> Any:
    """Return the pre-exec hook of a child: die with run_graph, optionally SCHED_FIFO, pinned.

    ``cpus``: the CPUs the child (every thread it will start) may run on; empty: inherited.
    """
    param = os.sched_param(rt_priority) if rt_priority > 0 else None

    def setup() -> None:  # runs in the child between fork and exec: no imports, no locks
        if _PRCTL is not None:
            _PRCTL(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
        if param is not None:
            os.sched_setscheduler(0, os.SCHED_FIFO, param)  # inherited by all its threads
        if cpus:
            os.sched_setaffinity(0, cpus)  # before exec: inherited by all its threads

    return setup


def pin_by_default(mode: str, n_loop: int, available: set[int] | None = None) -> bool:
    """Whether ``run_graph`` pins the loop's processes without ``--[no-]pin-cpus``.

    Yes in ``realtime`` mode for a loop of two or more processes on at least as many CPUs
    (``available``; default: those this process may use).

    Each process then keeps its threads (node, executor, DDS) on a core of its own, so the
    plant's and the controller's wake-ups never queue behind each other's
    (``scripts/trace_cycle``: the two DDS hops carry the split cycle's tail). One process
    (``in_driver``, ``composed``) is never pinned by default: its threads would share one core.
    Lockstep runs are not pinned by default.
    """
    if mode != 'realtime' or n_loop < 2 or not hasattr(os, 'sched_getaffinity'):
        return False
    cpus = os.sched_getaffinity(0) if available is None else available
    return len(cpus) >= n_loop


def pin_plan(names: list[str], available: set[int] | None = None) -> dict[str, frozenset[int]]:
    """CPUs for the loop's processes (``--pin-cpus``): one CPU each, in the plan's order.

    ``names``: the loop's processes, the plant's first. Each gets a CPU of its own from
    ``available`` (default: the CPUs this process may use, ``os.sched_getaffinity``), so that
    the plant's 1 kHz thread and the controller never wait for each other's core or migrate.
    With fewer CPUs than processes the last CPUs are shared (round robin). Empty on a platform
    without affinity.
    """
    if available is None:
        if not hasattr(os, 'sched_getaffinity'):
            return {}
        available = os.sched_getaffinity(0)
    cpus = sorted(available)
    if not cpus:
        return {}
    return {n: frozenset({cpus[i % len(cpus)]}) for i, n in enumerate(names)}


@dataclass
class Child:
    """A started node process (its own process group)."""

    name: str
    nodes: list[str]
    cmd: list[str]
    proc: subprocess.Popen[bytes] | None = None
    reader: threading.Thread | None = None
    cpu0: float = 0.0
    cpu1: float | None = None
    killed: str = ''
    tail: list[str] = field(default_factory=list)

    def start(self, env: dict[str, str], echo: bool, rt_priority: int = 0,
              cpus: frozenset[int] = frozenset()) -> None:
        """Start the process (own process group), its output prefixed ``[name]`` on stderr.

        ``rt_priority`` > 0: SCHED_FIFO; ``cpus``: pinned to those CPUs (see :func:`pin_plan`).
        """
        self.proc = subprocess.Popen(self.cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                     stdin=subprocess.DEVNULL, env=env, start_new_session=True,
                                     preexec_fn=_child_setup(rt_priority, cpus))
        self.reader = threading.Thread(target=self._pump, args=(echo,), daemon=True)
        self.reader.start()

    def _pump(self, echo: bool) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        for raw in self.proc.stdout:
            line = raw.decode('utf8', 'replace').rstrip()
            self.tail = (self.tail + [line])[-30:]
            if echo:
                print(f'[{self.name}] {line}', file=sys.stderr, flush=True)

    @property
    def pid(self) -> int:
        """Process id (also the process group id)."""
        assert self.proc is not None
        return self.proc.pid

    def alive(self) -> bool:
        """Return True while the process runs."""
        return self.proc is not None and self.proc.poll() is None

    def signal(self, sig: int) -> None:
        """Send ``sig`` to the child's process group."""
        if self.alive():
            try:
                os.killpg(self.pid, sig)
            except ProcessLookupError:
                pass

    def cpu_seconds(self) -> float | None:
        """User + system CPU time of the child so far (psutil), None if gone."""
        try:
            import psutil

            t = psutil.Process(self.pid).cpu_times()
            return float(t.user + t.system)
        except Exception:  # noqa: BLE001 - gone or psutil missing
            return None
