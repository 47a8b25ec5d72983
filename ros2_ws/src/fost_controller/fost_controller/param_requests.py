"""How ``controller_node`` judges a parameter set request, apart from the node that applies it.

* :func:`coerce_request` (pre-set callback): an integer sent for a declared double becomes a
  double (``ros2 param set ... joint1.kp 250``); a read-only or out-of-range value is logged
  with the reason (rclpy refuses it next, with a reason that does not name it).
* :func:`request_refusal` (on-set callback): the reason a request is refused, or None: gains
  through :class:`~fost_controller.core.controllers.JointGains` for the fuzzy family (all the
  joint's gains of one request together), finite ``>= 0`` for a baseline's;
  ``effort_limit`` and ``timeout_policy`` through their checks.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from rclpy.parameter import Parameter

from fost_controller.core.controllers import JointGains
from fost_controller.core.gains import check_effort_limit
from fost_controller.input_watchdog import check_timeout_policy

__all__ = ['check_baseline_gain', 'coerce_request', 'request_refusal']


def check_baseline_gain(value: Any) -> None:
    """Raise ``ValueError`` unless a baseline gain is a finite float >= 0."""
    if not isinstance(value, float) or not math.isfinite(value) or value < 0.0:
        raise ValueError(f'must be a finite float >= 0, got {value!r}')


def coerce_request(node: Any, params: list[Parameter]) -> list[Parameter]:
    """Return ``params`` with integers for declared doubles converted; log what rclpy refuses.

    ``node`` is the :class:`rclpy.node.Node` the request is for (its declarations and logger).
    """
    log = node.get_logger()
    unknown = [p.name for p in params if not node.has_parameter(p.name)]
    if unknown:  # rclpy refuses them next, with a reason that does not name them
        log.warning(f'parameter change rejected: undeclared {unknown}')
    out = []
    for p in params:
        if (p.type_ == Parameter.Type.INTEGER and node.has_parameter(p.name)
                and node.get_parameter(p.name).type_ == Parameter.Type.DOUBLE):
            p = Parameter(p.name, Parameter.Type.DOUBLE, float(p.value))
        out.append(p)
        if node.has_parameter(p.name):  # rclpy refuses these next: say it here too
            d = node.describe_parameter(p.name)
            fr = d.floating_point_range[0] if d.floating_point_range else None
            if d.read_only:
                why = 'read-only (set at start-up only)'
            elif (fr is not None and p.type_ == Parameter.Type.DOUBLE
                  and not fr.from_value <= p.value <= fr.to_value):
                why = f'out of range [{fr.from_value:g}, {fr.to_value:g}]'
            else:
                continue
            log.warning(f'parameter change rejected: {p.name}={p.value!r}: {why}')
    return out


def request_refusal(params: Sequence[Parameter], gain_specs: Mapping[str, tuple[int, str]],
                    gain_values: Sequence[Mapping[str, float]], live_gains: bool) -> str | None:
    """Return ``'<name>=<value>: <why>'`` for the first invalid parameter of a request, or None.

    ``gain_specs``: ``'<joint>.<suffix>' -> (joint index, field)``; ``gain_values``: the
    committed gains per joint; ``live_gains``: the fuzzy family (gains checked together as
    :class:`JointGains`), else a baseline's (each a finite float >= 0).
    """
    proposed: dict[int, dict[str, float]] = {}
    for p in params:
        spec = gain_specs.get(p.name)
        try:
            if spec is not None:
                i, cfield = spec
                candidate = proposed.setdefault(i, dict(gain_values[i]))
                candidate[cfield] = p.value
                if not live_gains:  # read-only at run time: the declared values
                    check_baseline_gain(p.value)
                else:
                    JointGains(**candidate)
            elif p.name == 'effort_limit':
                check_effort_limit(p.value)
            elif p.name == 'timeout_policy':
                check_timeout_policy(p.value)
        except ValueError as exc:
            return f'{p.name}={p.value!r}: {exc}'
    return None
