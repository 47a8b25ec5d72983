"""Who may write to each node of a plan, and the per-run key their commands are signed with.

* :func:`wire_writers` sets every guarded node's ``allowed_writers`` to the nodes the plan wires
  to its inputs (:func:`fost_study.graph_plan.plan_graph` calls it): the writers of the
  topics in :attr:`NodeSpec.inputs`, plus ``recorder`` for a plant with a ``recorder_window``.
* :func:`write_run_key` writes a fresh run key (mode 0600) next to the graph's parameters file
  and points every guarded node's ``auth_key_file`` at it (``scripts/run_graph``,
  ``graph_container``); :func:`use_run_key` points the nodes of another process of the same
  graph at that key. README, "Reliability and security", describes the scheme.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fost_ros.command_auth import new_run_key
from fost_ros.input_guard import LOCKSTEP_INPUT_DEPTH, write_private

__all__ = ['GUARDED', 'use_run_key', 'wire_writers', 'write_run_key']


#: The nodes that check their writers (``fost_ros.input_guard``): the loop's data path. The
#: visualisation-side nodes (state publisher, recorder) command nothing and are not checked.
GUARDED = frozenset({'plant', 'fost_controller', 'reference', 'disturbance', 'noise'})


def wire_writers(specs: Sequence[Any]) -> None:
    """Set ``allowed_writers`` of every spec to the producers of its input topics.

    In lockstep the controller's input subscriptions also get a deep reader history
    (``qos_overrides``, :data:`fost_ros.input_guard.LOCKSTEP_INPUT_DEPTH`; the plant chooses its
    own from its mode): a flood from another writer must not displace the message in flight.
    """
    lockstep = any(s.name == 'plant' and s.parameters.get('mode') == 'lockstep' for s in specs)
    for s in specs:
        if s.name not in GUARDED:
            continue
        if lockstep and s.name == 'fost_controller':
            for topic in s.inputs.values():
                s.parameters[f'qos_overrides.{topic}.subscription.depth'] = LOCKSTEP_INPUT_DEPTH
        writers = {p.name for p in specs for t in p.outputs.values()
                   if p is not s and t in s.inputs.values()}
        if s.name == 'plant' and s.parameters.get('recorder_window'):
            writers.add('recorder')
        s.parameters['allowed_writers'] = sorted(writers)


def write_run_key(specs: Sequence[Any], directory: Path) -> Path:
    """Write a new run key to ``directory/run.key`` (0600); point the specs' nodes at it."""
    path = Path(directory) / 'run.key'
    write_private(path, new_run_key() + '\n')
    use_run_key(specs, path)
    return path


def use_run_key(specs: Sequence[Any], path: Path) -> None:
    """Point the guarded nodes of ``specs`` at the run key ``path`` (their ``auth_key_file``).

    A graph whose nodes run in several processes shares one key: each process's nodes are
    pointed at the file its launcher wrote (``graph_container --auth-key-file``).
    """
    for s in specs:
        if s.name in GUARDED:
            s.parameters['auth_key_file'] = str(path)
