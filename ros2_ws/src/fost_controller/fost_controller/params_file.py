"""The one reader and writer of controller parameters files (``--params-file`` YAML).

A controller parameters file configures ``controller_node`` (node name ``fost_controller``)::

    # optional header comment lines
    fost_controller:
      ros__parameters:
        controller_type: fostfpid
        h: 0.001            # optional: sample time (s)
        memory: 100         # optional: Grunwald-Letnikov memory (samples)
        alpha_integral: inside  # optional: place of alpha on the integral path (fuzzy)
        effort_limit: 200.0 # optional: torque limit (N*m)
        joint1:
          kp: 144.6...
          ...
          lambda: 0.81...

The controller names, the per-joint gain fields of each controller and their ROS names come
from the controller registry (:mod:`fost_controller.registry`): in code a field is ``lam``, in
the file ``lambda``. Doubles are always written with a decimal
point (:func:`yaml_float`), because ROS 2 types ``1e-05`` as a string and ``200`` as an
integer. The scripts that tune, run and plot (``fost_study``) read and write gains only here.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from numbers import Integral, Real
from pathlib import Path
from typing import Any

from fost_controller import registry
from fost_controller.core.controllers import ALPHA_INTEGRAL, JointGains
from fost_controller.core.gains import JOINTS

__all__ = [
    'NODE_NAME',
    'ControllerParams',
    'ParamsFileError',
    'check_params_file',
    'format_params',
    'gains_summary',
    'gains_block',
    'joint_gain_dicts',
    'read_params_file',
    'write_params_file',
    'yaml_float',
]

#: Top-level key of the files: the node name of ``controller_node``.
NODE_NAME = 'fost_controller'
#: Optional scalar settings, in the order they are written (after ``controller_type``).
_SETTINGS = ('h', 'memory', 'alpha_integral', 'effort_limit')


def _ros_names(controller: str) -> dict[str, str]:
    """ROS name of each gain field of ``controller`` (``lam`` -> ``lambda``)."""
    return {g.name: g.ros_name for g in registry.get(controller).gains}


def _gain_ros_names() -> set[str]:
    """Every ROS gain name of every registered controller."""
    return {g.ros_name for s in registry.specs() for g in s.gains}


def _check_controller(controller: object) -> tuple[str, ...]:
    """Return the gain fields of ``controller``; ParamsFileError unless it is registered."""
    known = registry.names()
    if controller not in known:
        raise ParamsFileError(f'controller_type = {controller!r} is not one of {known}')
    return registry.get(controller).fields


class ParamsFileError(ValueError):
    """A file that is not a controller parameters file, or values that cannot be written."""


def yaml_float(value: float) -> str:
    """Return ``repr(value)`` with a decimal point always present (``1e-05`` -> ``1.0e-05``).

    Raises
    ------
    ParamsFileError
        If ``value`` is not finite.

    """
    v = float(value)
    if not math.isfinite(v):
        raise ParamsFileError(f'cannot write the non-finite value {value!r}')
    mantissa, _, exponent = repr(v).partition('e')
    if '.' not in mantissa:
        mantissa += '.0'
    return mantissa + ('e' + exponent if exponent else '')


def _field_value(joint: Any, name: str) -> float:
    """Gain ``name`` of one joint given as a mapping or an object with attributes."""
    raw = joint[name] if isinstance(joint, Mapping) else getattr(joint, name)
    if isinstance(raw, bool) or not isinstance(raw, Real):
        raise ParamsFileError(f'gain {name} = {raw!r} is not a real number')
    return float(raw)


def joint_gain_dicts(controller: str, gains: Sequence[Any]) -> tuple[dict[str, float], ...]:
    """Per-joint ``{code field: value}`` of ``gains`` (mappings or :class:`JointGains`).

    Parameters
    ----------
    controller : str
        A registered controller (:mod:`fost_controller.registry`); selects the fields.
    gains : sequence of 3 mappings or objects
        One entry per joint with (at least) the gain fields of its spec.

    Raises
    ------
    ParamsFileError
        Unknown controller, wrong joint count, a missing or non-real field.

    """
    fields = _check_controller(controller)
    if len(gains) != len(JOINTS):
        raise ParamsFileError(f'expected gains of {len(JOINTS)} joints, got {len(gains)}')
    try:
        return tuple({f: _field_value(g, f) for f in fields} for g in gains)
    except (KeyError, AttributeError) as exc:
        raise ParamsFileError(
            f'{controller} gains need the fields {fields}: missing {exc}'
        ) from None


def gains_block(controller: str, gains: Sequence[Any]) -> dict[str, dict[str, float]]:
    """``{'joint1': {'kp': ..., 'lambda': ...}, ...}`` (ROS names) of per-joint ``gains``."""
    dicts = joint_gain_dicts(controller, gains)
    ros = _ros_names(controller)
    return {j: {ros[f]: v for f, v in g.items()} for j, g in zip(JOINTS, dicts, strict=True)}


@dataclass(frozen=True)
class ControllerParams:
    """Content of a controller parameters file.

    Parameters
    ----------
    controller_type : str
        A registered controller (:mod:`fost_controller.registry`).
    gains : tuple of 3 dicts
        Per joint ``{code field: value}`` with exactly the fields of
        the gain fields of its registry spec (with their units).
    h : float, optional
        Sample time (s), finite > 0.
    memory : int, optional
        Grunwald-Letnikov memory (samples), >= 1.
    alpha_integral : {'outside', 'inside'}, optional
        Place of the self-tuning factor on the integral path that the gains were tuned with
        (:attr:`~fost_controller.core.controllers.ControllerConfig.alpha_integral`; fuzzy
        controllers only).
    effort_limit : float, optional
        Torque limit (N·m), finite > 0.
    header : tuple of str
        Comment lines above the YAML (without the leading ``'# '``).

    Raises
    ------
    ValueError
        (:class:`ParamsFileError`) naming the parameter, its value and the valid range.

    """

    controller_type: str
    gains: tuple[dict[str, float], ...]
    h: float | None = None
    memory: int | None = None
    effort_limit: float | None = None
    header: tuple[str, ...] = field(default=())
    alpha_integral: str | None = None

    def __post_init__(self) -> None:
        gains = joint_gain_dicts(self.controller_type, self.gains)
        valid = registry.get(self.controller_type).fields
        ros = _ros_names(self.controller_type)
        for j, given, g in zip(JOINTS, self.gains, gains, strict=True):
            extra = sorted(set(given) - set(valid)) if isinstance(given, Mapping) else []
            if extra:
                raise ParamsFileError(
                    f'{j}: fields {extra} are not gains of {self.controller_type} '
                    f'(valid: {valid})')
            for name, v in g.items():
                if not math.isfinite(v):
                    raise ParamsFileError(f'{j}.{ros[name]} = {v!r} must be finite')
        for name in ('h', 'effort_limit'):
            v = getattr(self, name)
            if v is not None and (isinstance(v, bool) or not isinstance(v, Real)
                                  or not math.isfinite(v) or v <= 0.0):
                raise ParamsFileError(f'{name} = {v!r} must be a finite number > 0')
        m = self.memory
        if m is not None and (isinstance(m, bool) or not isinstance(m, Integral) or m < 1):
            raise ParamsFileError(f'memory = {m!r} must be an integer >= 1')
        a = self.alpha_integral
        if a is not None:
            if a not in ALPHA_INTEGRAL:
                raise ParamsFileError(f'alpha_integral = {a!r} is not one of {ALPHA_INTEGRAL}')
            if self.controller_type not in registry.fuzzy_names():
                raise ParamsFileError(f'alpha_integral = {a!r}: only the fuzzy controllers '
                                      f'{registry.fuzzy_names()} have it, not '
                                      f'{self.controller_type}')
        object.__setattr__(self, 'gains', gains)
        object.__setattr__(self, 'header', tuple(str(h) for h in self.header))

    def joint_gains(self) -> tuple[JointGains, ...]:
        """Return the gains as :class:`JointGains` (fuzzy controllers only, else an error)."""
        if self.controller_type not in registry.fuzzy_names():
            raise ParamsFileError(f'{self.controller_type} gains are not fuzzy JointGains')
        return tuple(JointGains(**g) for g in self.gains)


def format_params(params: ControllerParams) -> str:
    """Return the YAML text of ``params`` (header comments, then the node's parameters)."""
    lines = [f'# {h}' if h else '#' for h in params.header]
    lines += [f'{NODE_NAME}:', '  ros__parameters:',
              f'    controller_type: {params.controller_type}']
    for name in _SETTINGS:
        v = getattr(params, name)
        if v is not None:
            text = (int(v) if name == 'memory' else v if name == 'alpha_integral'
                    else yaml_float(v))
            lines.append(f'    {name}: {text}')
    for joint, block in gains_block(params.controller_type, params.gains).items():
        lines.append(f'    {joint}:')
        lines += [f'      {key}: {yaml_float(value)}' for key, value in block.items()]
    return '\n'.join(lines) + '\n'


def write_params_file(path: Path, params: ControllerParams) -> Path:
    """Write ``params`` to ``path`` atomically (temporary file, then ``os.replace``)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    tmp.write_text(format_params(params), encoding='utf8')
    os.replace(tmp, path)
    return path


def _node_parameters(doc: Any) -> Mapping[str, Any]:
    """Return the ``ros__parameters`` of ``fost_controller`` (else of the first node)."""
    if not isinstance(doc, Mapping):
        raise ParamsFileError('expected a mapping node: {ros__parameters: ...}')
    nodes = [doc[NODE_NAME]] if isinstance(doc.get(NODE_NAME), Mapping) else list(doc.values())
    for node in nodes:
        if isinstance(node, Mapping) and isinstance(node.get('ros__parameters'), Mapping):
            return node['ros__parameters']
    raise ParamsFileError('no ros__parameters mapping found')


def _joint_block(params: Mapping[str, Any], joint: str) -> Mapping[str, Any]:
    """Return the gains of ``joint``: a nested block, or flattened ``joint1.kp`` keys."""
    block = params.get(joint)
    if isinstance(block, Mapping):
        return block
    return {k.split('.', 1)[1]: v for k, v in params.items()
            if isinstance(k, str) and k.startswith(f'{joint}.')}


def read_params_file(path: Path, controller: str | None = None) -> ControllerParams:
    """Read a controller parameters file.

    Parameters
    ----------
    path : Path
        The YAML file.
    controller : str, optional
        The controller the gains are for when the file has no ``controller_type``; when both
        are given they must agree.

    Returns
    -------
    ControllerParams
        With the leading ``#`` comment lines as ``header``. Gains the file does not name for
        the controller are an error; other parameters (``joints``, ``lockstep``, ...) are
        ignored.

    Raises
    ------
    ParamsFileError
        Unreadable file, invalid YAML, missing ``ros__parameters``, gain or controller type.

    """
    import yaml

    path = Path(path)
    try:
        text = path.read_text(encoding='utf8')
        doc = yaml.safe_load(text) or {}
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as exc:
        raise ParamsFileError(f'{path}: cannot read a params file ({exc})') from None
    try:
        params = _node_parameters(doc)
        ctype = params.get('controller_type', controller)
        if ctype is None:
            raise ParamsFileError('no controller_type in the file and none given')
        if controller is not None and ctype != controller:
            raise ParamsFileError(f'controller_type {ctype!r} != expected {controller!r}')
        fields = _check_controller(ctype)
        ros = _ros_names(ctype)
        gains = []
        for j in JOINTS:
            block = _joint_block(params, j)
            missing = [ros[f] for f in fields if ros[f] not in block]
            if missing:
                raise ParamsFileError(f'{j}: missing {", ".join(missing)} (for {ctype})')
            gains.append({f: block[ros[f]] for f in fields})
        header = []
        for line in text.splitlines():
            if not line.startswith('#'):
                break
            header.append(line[2:] if line.startswith('# ') else line[1:])
        return ControllerParams(ctype, tuple(gains), h=params.get('h'),
                                memory=params.get('memory'),
                                effort_limit=params.get('effort_limit'), header=tuple(header),
                                alpha_integral=params.get('alpha_integral'))
    except ParamsFileError as exc:
        raise ParamsFileError(f'{path}: not a gains params file: {exc}') from None


def _doubles(tree: Mapping[str, Any], prefix: str = '') -> list[tuple[str, Any]]:
    """Return ``(name, value)`` of the gains and scalar doubles that are not YAML floats."""
    bad = []
    gains = _gain_ros_names()
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            bad += _doubles(value, name + '.')
        elif (str(key).rsplit('.', 1)[-1] in gains or key in ('h', 'effort_limit')) and (
                isinstance(value, bool) or not isinstance(value, float)):
            bad.append((name, value))
    return bad


def check_params_file(path: Path, controller: str | None = None,
                      node: str = NODE_NAME) -> dict[str, dict[str, float]]:
    """Check a params file as ``controller_node`` will read it; return the gains it sets.

    For the tools that start the node with it (``scripts/run_graph``, ``run_study``): before
    anything starts, so the error is one message and not a node failing seconds later inside
    rcl. A file may set only some gains (the node keeps its defaults for the others);
    :func:`read_params_file` is the reader that needs them all.

    Returns
    -------
    dict
        ``{joint: {ROS gain name: value}}`` of the gains the file sets (nested or flattened
        ``joint1.kp`` keys).

    Raises
    ------
    ParamsFileError
        The file is missing or unreadable; not YAML (the message gives the file, line and
        column); has no ``<node>: ros__parameters:`` block (a file for another node name would
        be ignored by ROS and the node would run its defaults); a ``controller_type`` other
        than ``controller``; a gain, ``h`` or ``effort_limit`` that is not a YAML float
        (``250`` instead of ``250.0``: ROS types it as an integer and the node refuses it) or
        not finite.

    """
    import yaml

    path = Path(path)
    if not path.is_file():
        raise ParamsFileError(f'params file {str(path)!r} does not exist')
    try:
        doc = yaml.safe_load(path.read_text(encoding='utf8')) or {}
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f'{path}, line {mark.line + 1}, column {mark.column + 1}' if mark else str(path)
        problem = getattr(exc, 'problem', None) or str(exc)
        raise ParamsFileError(f'{where}: not valid YAML: {problem}') from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ParamsFileError(f'{path}: cannot read it: {exc}') from None
    block = doc.get(node) if isinstance(doc, Mapping) else None
    params = block.get('ros__parameters') if isinstance(block, Mapping) else None
    if not isinstance(params, Mapping):
        keys = list(doc) if isinstance(doc, Mapping) else type(doc).__name__
        raise ParamsFileError(f'{path}: no "{node}: ros__parameters:" block (top-level keys '
                              f'{keys}); ROS would ignore the file and the node run its '
                              'default gains')
    bad = _doubles(params)
    if bad:
        name, value = bad[0]
        raise ParamsFileError(f'{path}: {name} = {value!r} must be a floating-point number '
                              f'written with a decimal point (e.g. {name}: '
                              f'{float(value) if isinstance(value, (int, float)) else 1.0!r})'
                              ', as ROS types it by its spelling')
    ctype = params.get('controller_type', controller)
    if controller is not None and ctype != controller:
        raise ParamsFileError(f'{path}: controller_type {ctype!r} != expected {controller!r}')
    gains: dict[str, dict[str, float]] = {}
    for key, value in params.items():
        block = value if isinstance(value, Mapping) else None
        if block is None and isinstance(key, str) and '.' in key:
            key, leaf = key.split('.', 1)
            block = {leaf: value}
        for name, v in (block or {}).items():
            if name in _gain_ros_names():
                if not math.isfinite(v):
                    raise ParamsFileError(f'{path}: {key}.{name} = {v!r} must be finite')
                gains.setdefault(str(key), {})[name] = float(v)
    return gains


def gains_summary(gains: Mapping[str, Mapping[str, float]]) -> str:
    """Return ``{joint: {name: value}}`` on one line: ``joint1: kp=... kd=...; joint2: ...``."""
    return '; '.join(f'{j}: ' + ' '.join(f'{k}={v:.10g}' for k, v in block.items())
                     for j, block in gains.items())
