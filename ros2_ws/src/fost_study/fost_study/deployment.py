"""Where the nodes of a plan run: the deployments of ``scripts/run_graph``.

A deployment groups the nodes of :func:`fost_study.graph_container.plan_graph` into processes
(:data:`DEPLOYMENTS`, default :data:`DEFAULT_DEPLOYMENT`):

* ``split``: the plant and the signal stages of :data:`PLANT_PROCESS` in one
  ``graph_container``, wired in-process; the controller a process of its own;
* ``driver``: the plant alone; the stages and the controller (:data:`CONTROLLER_PROCESS`) in
  one ``graph_container``;
* ``in_driver``: the plant, the stages and the controller (:data:`DRIVER_PROCESS`) in one
  ``graph_container``, so no message of the 1 kHz loop crosses DDS (the deployment for a real
  arm);
* ``separate``: every node its own process; ``composed``: every node in one
  ``graph_container`` (in-process delivery with ``intra_process``).

The recorder and the live view are always processes of their own. Entry points:
:func:`resolve_deployment`, :func:`container_nodes`, :func:`wired_nodes`,
:func:`process_groups`. What each deployment costs and keeps: ``docs/design.md``, "Deployments".
"""

from __future__ import annotations

from collections.abc import Sequence

__all__ = [
    'CONTROLLER_PROCESS',
    'DEFAULT_DEPLOYMENT',
    'DEPLOYMENTS',
    'DRIVER_PROCESS',
    'PLANT_PROCESS',
    'container_nodes',
    'process_groups',
    'resolve_deployment',
    'wired_nodes',
]

#: Every deployment, the default first.
DEPLOYMENTS = ('split', 'driver', 'in_driver', 'separate', 'composed')
DEFAULT_DEPLOYMENT = 'split'
#: ``split``: the nodes of the plant's process (those of them the plan has), wired in-process.
PLANT_PROCESS = ('reference', 'disturbance', 'noise', 'plant')
#: ``driver``: the nodes of the controller's process (those of them the plan has), wired.
CONTROLLER_PROCESS = ('reference', 'disturbance', 'noise', 'fost_controller')
#: ``in_driver``: the arm's process with the controller loaded into it, wired in-process.
DRIVER_PROCESS = ('reference', 'disturbance', 'noise', 'fost_controller', 'plant')


def container_nodes(deployment: str) -> tuple[str, ...]:
    """Return the nodes the ``graph_container`` of ``split``, ``driver`` or ``in_driver`` holds.

    () for the other deployments.
    """
    return {'split': PLANT_PROCESS, 'driver': CONTROLLER_PROCESS,
            'in_driver': DRIVER_PROCESS}.get(deployment, ())


def resolve_deployment(deployment: str | None, composed: bool,
                       intra_process: bool) -> tuple[str, bool]:
    """Return ``(deployment, intra_process)`` from run_graph's options.

    ``--composed`` is an alias of ``--deployment composed``; ``--intra-process`` wires the
    composed process in-process and is implied by ``split``, ``driver`` and ``in_driver``
    (their container process is always wired).
    No deployment given: :data:`DEFAULT_DEPLOYMENT` (``composed`` with ``--composed`` or
    ``--intra-process``). ValueError naming the conflict.
    """
    if deployment is not None and deployment not in DEPLOYMENTS:
        raise ValueError(f'deployment = {deployment!r} is not one of {DEPLOYMENTS}')
    if composed:
        if deployment not in (None, 'composed'):
            raise ValueError(f'--composed conflicts with --deployment {deployment}')
        deployment = 'composed'
    if deployment is None:
        deployment = 'composed' if intra_process else DEFAULT_DEPLOYMENT
    if intra_process and deployment == 'separate':
        raise ValueError('--intra-process needs --deployment composed, split, driver or '
                         'in_driver '
                         '(separate processes cannot deliver in-process)')
    return deployment, intra_process or bool(container_nodes(deployment))


def wired_nodes(names: Sequence[str], deployment: str, intra_process: bool) -> tuple[str, ...]:
    """Return the nodes of ``names`` that share a process with in-process wiring."""
    held = container_nodes(deployment)
    if held:
        return tuple(n for n in names if n in held)
    if deployment == 'composed' and intra_process:
        return tuple(names)
    return ()


def process_groups(names: Sequence[str], deployment: str) -> list[tuple[str, ...]]:
    """Return the processes of a plan (node names, in plan order), the plant's group last.

    Examples
    --------
    >>> process_groups(['reference', 'fost_controller', 'plant'], 'split')
    [('fost_controller',), ('reference', 'plant')]
    >>> process_groups(['reference', 'fost_controller', 'plant'], 'driver')
    [('reference', 'fost_controller'), ('plant',)]
    >>> process_groups(['reference', 'fost_controller', 'state_publisher', 'plant'], 'in_driver')
    [('state_publisher',), ('reference', 'fost_controller', 'plant')]

    """
    if deployment not in DEPLOYMENTS:
        raise ValueError(f'deployment = {deployment!r} is not one of {DEPLOYMENTS}')
    if deployment == 'separate':
        return [(n,) for n in names]
    if deployment == 'composed':
        return [tuple(names)]
    together = container_nodes(deployment)
    held = tuple(n for n in names if n in together)
    alone = [(n,) for n in names if n not in together]
    if deployment == 'driver':  # the plant's group last: it is alone, after the container
        return ([held] if held else []) + alone
    return alone + ([held] if held else [])
