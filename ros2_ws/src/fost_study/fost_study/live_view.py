"""The live view of ``scripts/run_graph --view``: its node in the plan, its port, its URL.

``run_graph --view`` starts ``viz_node`` (:mod:`fost_study.viz_node`, a Foxglove WebSocket
server) as one more process of the plan; this module says which node that is
(:func:`viz_spec`), checks its port before anything starts (:func:`check_port`) and finds the
``ws://`` URL the node announces in its log (:func:`announced_url`).
"""

from __future__ import annotations

import re
import socket
from collections.abc import Iterable, Sequence
from typing import Any

__all__ = ['VIEW_HOST', 'announced_url', 'check_port', 'viz_spec']

#: Address the live view's WebSocket server binds to (this computer only).
VIEW_HOST = '127.0.0.1'
_URL = re.compile(r'ws://[^\s,]+')


def viz_spec(specs: Sequence[Any], port: int, rate_hz: float) -> Any:
    """Return the live view node of the plan ``specs`` (its own process, never composed).

    Parameters
    ----------
    specs : sequence of NodeSpec
        The graph's nodes: the view forwards those of its default topics that they publish
        (and ``/plant/status``, ``/robot_description``), under the same absolute names.
    port : int
        TCP port of the WebSocket server (0: any free port).
    rate_hz : float
        Display rate (Hz): per topic at most one message every ``1 / rate_hz`` s of wall time.

    Returns
    -------
    NodeSpec
        Node ``viz`` of ``fost_study``'s ``viz_node`` with parameters ``host``, ``port``,
        ``rate_hz`` and ``topics``.

    """
    from fost_study.graph_container import NodeSpec
    from fost_study.viz_node import DEFAULT_VIZ_TOPICS

    produced = {t for s in specs for t in s.outputs.values()} | {'/plant/status',
                                                                  '/robot_description'}
    topics = [t for t in DEFAULT_VIZ_TOPICS if t in produced]
    return NodeSpec('viz', 'fost_study', 'viz_node', 'fost_study.viz_node', 'VizNode',
                    {'host': VIEW_HOST, 'port': int(port), 'rate_hz': float(rate_hz),
                     'topics': topics},
                    inputs={t.lstrip('/'): t for t in topics if t != '/robot_description'})


def check_port(port: int) -> None:
    """Raise ValueError when TCP ``port`` cannot be listened on at :data:`VIEW_HOST`.

    Port 0 (any free port) always passes. The check binds and releases the port, so another
    program may still take it before the view does (the view then fails at start-up).
    """
    if not 0 <= port <= 65535:
        raise ValueError(f'--view-port {port} is not a TCP port: valid range 1..65535 '
                         '(0: any free port)')
    if port == 0:
        return
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            sock.bind((VIEW_HOST, port))
        except OSError as exc:
            raise ValueError(f'--view-port {port}: cannot listen on {VIEW_HOST}:{port} '
                             f'({exc.strerror}); choose another port (0: any free one)') from None


def announced_url(lines: Iterable[str]) -> str | None:
    """Return the first ``ws://`` URL in the view's output ``lines`` (None before it logs it)."""
    for line in lines:
        m = _URL.search(line)
        if m:
            return m.group(0)
    return None
