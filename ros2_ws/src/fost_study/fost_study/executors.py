"""Where population evaluations and campaign runs execute: serial, threads, processes or Dask.

Every optimizer and the reproduction campaign submit work through an object with
``submit(fn, *args) -> future`` (``future.result()``); the results never depend on which one
(each evaluation is a deterministic function of its arguments, and blocks are re-joined in
submission order). Serial and threads need nothing; ``dask`` uses ``distributed``: a running
scheduler at ``--scheduler ADDRESS`` (``tcp://host:8786``), or a ``LocalCluster`` started for
the run when no address is given.
"""

from __future__ import annotations

import argparse
import contextlib
import os
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor, ThreadPoolExecutor
from typing import Any

__all__ = ['EXECUTORS', 'SerialExecutor', 'add_executor_arguments', 'open_executor']

EXECUTORS = ('serial', 'thread', 'process', 'dask')


class SerialExecutor:
    """Run each submitted call at once in the caller's thread (the reference behaviour)."""

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> Future:
        """Call ``fn(*args)`` now; return a completed future with its result or exception."""
        fut: Future = Future()
        try:
            fut.set_result(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - delivered through the future
            fut.set_exception(exc)
        return fut


class _DaskSubmitter:
    """``submit`` on a ``distributed.Client`` with pure=False (no result caching by key)."""

    def __init__(self, client: Any) -> None:
        self.client = client

    def submit(self, fn: Callable[..., Any], /, *args: Any) -> Any:
        """Submit ``fn(*args)`` to the cluster; the returned future has ``result()``."""
        return self.client.submit(fn, *args, pure=False)


@contextlib.contextmanager
def open_executor(kind: str, workers: int | None = None,
                  scheduler: str | None = None) -> Iterator[Any]:
    """Yield an executor of ``kind`` (one of :data:`EXECUTORS`), closed on exit.

    Parameters
    ----------
    kind : str
        ``'serial'``, ``'thread'``, ``'process'`` or ``'dask'``.
    workers : int, optional
        Threads/processes/local Dask workers (default: the CPU count).
    scheduler : str, optional
        Address of a running Dask scheduler (``kind='dask'`` only); without it a
        ``LocalCluster`` of ``workers`` single-threaded worker processes is started.

    """
    if kind not in EXECUTORS:
        raise ValueError(f'executor {kind!r} is not one of {EXECUTORS}')
    if scheduler is not None and kind != 'dask':
        raise ValueError(f'--scheduler {scheduler!r} needs --executor dask')
    n = (os.cpu_count() or 1) if workers is None else workers
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ValueError(f'workers = {workers!r} must be an integer >= 1')
    if kind == 'serial':
        yield SerialExecutor()
    elif kind == 'thread':
        with ThreadPoolExecutor(n) as ex:
            yield ex
    elif kind == 'process':
        with ProcessPoolExecutor(n) as ex:
            yield ex
    else:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:  # pragma: no cover - pinned in requirements/python.txt
            raise ValueError('--executor dask needs the distributed package '
                             '(requirements/python.txt)') from exc
        if scheduler:
            with Client(scheduler) as client:
                yield _DaskSubmitter(client)
        else:
            with LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                yield _DaskSubmitter(client)


def add_executor_arguments(parser: argparse.ArgumentParser, default: str = 'thread') -> None:
    """Add ``--executor``, ``--workers`` and ``--scheduler`` to a command line."""
    parser.add_argument('--executor', choices=EXECUTORS, default=default,
                        help=f'where evaluations run (default {default}; results are identical '
                             'whatever the choice)')
    parser.add_argument('--workers', type=int, default=None,
                        help='threads/processes/local Dask workers (default: CPU count)')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='a running Dask scheduler, e.g. tcp://10.0.0.5:8786 (with '
                             '--executor dask; without it a LocalCluster is started)')
