"""The controller inside a driver's process: load it by name and hand over states and commands.

What ros2_control's controller manager does for a hardware driver, for a Python driver node:
:func:`load_controller` builds the controller node of a ``controller_type`` (the law that
:func:`fost_controller.control_laws.make_law` builds for that name) in the driver's
``rclpy.Context``, with its joint-state input handed over in-process (no subscription);
:func:`attach` connects the driver's joint-state :class:`fost_ros.composition.Outlet` to the
controller's :meth:`~fost_controller.controller_node.ControllerNode.on_joint_state` and the
controller's ``commands_out`` to the driver's command handler. Both outlets still publish on
their topics while they have readers in other processes (``/joint_states``, the commands,
``~/state`` for observers); the controller keeps its ``state_timeout`` watchdog, the driver its
command timeout. The process spins both nodes (:func:`fost_ros.runtime.run_nodes`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import Any

from fost_controller import registry

__all__ = ['CONTROLLER_TYPES', 'attach', 'check_controller_type', 'load_controller']

#: Every name :func:`fost_controller.control_laws.make_law` builds a law for (the registry's,
#: read at import; :func:`check_controller_type` asks the registry).
CONTROLLER_TYPES: tuple[str, ...] = registry.names()


def check_controller_type(name: str) -> str:
    """Return ``name`` if a law of that ``controller_type`` exists, else ``ValueError``."""
    known = registry.names()
    if name not in known:
        raise ValueError(f'controller {name!r} is not a controller_type of fost_controller; '
                         f'valid: {", ".join(known)}')
    return name


def load_controller(controller_type: str, *, context: Any,
                    wired_inputs: Sequence[str] = ('joint_states',),
                    parameter_overrides: Sequence[Any] = (), **node_kwargs: Any) -> Any:
    """Build the controller node of ``controller_type`` in ``context`` (a driver's process).

    Its other parameters (gains, ``state_timeout``, ...) come from the context's arguments
    (``--params-file`` with a ``fost_controller:`` section) as for a controller process;
    ``controller_type`` is set over them. ``wired_inputs``: the inputs the driver hands over
    (:func:`attach`); the others are subscribed, with their writer checks. ``ValueError``: an
    unknown name, or a configuration the node refuses.
    """
    from rclpy.parameter import Parameter

    from fost_controller.controller_node import ControllerNode

    check_controller_type(controller_type)
    overrides = [*parameter_overrides, Parameter('controller_type', value=controller_type)]
    return ControllerNode(wired_inputs=tuple(wired_inputs), context=context,
                          parameter_overrides=overrides, **node_kwargs)


def attach(controller: Any, states: Any, on_command: Callable[[Any], None]) -> None:
    """Hand the driver's states to ``controller`` and its commands to ``on_command``.

    ``states``: the driver's joint-state :class:`~fost_ros.composition.Outlet` (message objects
    or CDR bytes, the controller takes both); ``on_command``: the driver's command handler, which
    gets ``std_msgs/Float64MultiArray`` objects (built once per command). Synchronous: the
    command answering a state is handed over inside the driver's publish of that state.
    """
    states.connect(controller.on_joint_state, raw=True)
    controller.commands_out.connect(on_command, raw=False)
