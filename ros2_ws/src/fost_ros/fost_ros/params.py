"""Parameter descriptors: the one way the nodes declare their parameters."""

from __future__ import annotations

from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor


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
