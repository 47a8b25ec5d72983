"""Parameter declaration: the one way every node of the graph declares its parameters.

:func:`declare` declares a parameter with a :func:`descriptor` (description with the unit,
read-only flag, range) and returns its value; the ``limits`` are an ``IntegerRange`` when the
default is an ``int`` and a ``FloatingPointRange`` otherwise.
"""

from __future__ import annotations

from typing import Any

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor

__all__ = ['declare', 'descriptor']


def descriptor(description: str, *, read_only: bool = False,
               fp: tuple[float, float] | None = None, ir: tuple[int, int] | None = None,
               constraints: str = '') -> ParameterDescriptor:
    """Return a ``ParameterDescriptor`` (``fp``: FloatingPointRange, ``ir``: IntegerRange).

    The ranges are what ``ros2 param describe`` shows and what rclpy enforces before the node's
    own on-set validation (which goes through the core's config dataclasses).
    """
    d = ParameterDescriptor(description=description, read_only=read_only,
                            additional_constraints=constraints)
    if fp is not None:
        d.floating_point_range = [FloatingPointRange(from_value=float(fp[0]),
                                                     to_value=float(fp[1]), step=0.0)]
    if ir is not None:
        d.integer_range = [IntegerRange(from_value=int(ir[0]), to_value=int(ir[1]), step=1)]
    return d


def declare(node: Any, name: str, default: Any, description: str, *, read_only: bool = False,
            limits: tuple[float, float] | None = None,
            constraints: str = '') -> Any:
    """Declare parameter ``name`` of ``node`` and return its value (override or default).

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    name : str
        Parameter name (dots make namespaces, ``joint1.kp``).
    default
        Default value; its type is the parameter's type.
    description : str
        What it is, with its unit (``ros2 param describe`` shows it).
    read_only : bool
        Structural: set at start-up only.
    limits : (low, high) or None
        Inclusive range rclpy enforces: ``IntegerRange`` for an ``int`` default (not ``bool``),
        ``FloatingPointRange`` otherwise.
    constraints : str
        Further constraints in words (``additional_constraints``).

    """
    fp = ir = None
    if limits is not None:
        if isinstance(default, int) and not isinstance(default, bool):
            ir = (int(limits[0]), int(limits[1]))
        else:
            fp = (float(limits[0]), float(limits[1]))
    d = descriptor(description, read_only=read_only, fp=fp, ir=ir, constraints=constraints)
    return node.declare_parameter(name, default, d).value
