"""The controller registry: one :class:`ControllerSpec` per controller type, found by name.

Every layer (the node's parameters and law, the simulator, the tuner, the graph plan, the
studies, the figures and reports) asks this module which controllers exist and what differs
between them; none keeps a list of its own. The five built-in types are declared in
:mod:`fost_controller.builtin_controllers`; another package adds one through the entry-point
group :data:`ENTRY_POINT_GROUP` (``fost_controller.controllers``), each entry point naming a
:class:`ControllerSpec` (or a callable without arguments returning one) whose ``name`` is the
entry point's name::

    [project.entry-points.'fost_controller.controllers']
    pd_gravity = 'my_package.pd_gravity:SPEC'

A spec without a batch kernel (``kernel = None``) runs in the simulator through a Python loop
over its core object (:attr:`ControllerSpec.make_law`), so an outside controller needs no numba
code. ROS-free: numpy, the standard library and the core's arm model only.
"""

from __future__ import annotations

import importlib.metadata
import math
import re
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any

from fost_controller.core.arm_model import DEFAULT_G

__all__ = [
    'ENTRY_POINT_GROUP',
    'FAMILIES',
    'SCALES',
    'STATE_FIELDS',
    'ControllerSpec',
    'EntryPointError',
    'GainSpec',
    'KernelSpec',
    'LawContext',
    'baseline_names',
    'fuzzy_names',
    'get',
    'is_builtin',
    'names',
    'origin',
    'refresh',
    'specs',
]

#: Entry-point group of controllers from other packages.
ENTRY_POINT_GROUP = 'fost_controller.controllers'
#: ``fuzzy``: the paper's family (3 :class:`~fost_controller.core.controllers.JointGains`, the
#: GL memory, live gains); ``baseline``: gains an ``(n_joints, F)`` array fixed at start-up.
FAMILIES = ('fuzzy', 'baseline')
#: How the tuner searches a gain: on ``log10`` of its value or linearly.
SCALES = ('log10', 'linear')
#: Rows of a law's internals (:meth:`ControlLaw.step` of :mod:`fost_controller.control_laws`)
#: = the fields of ``fost_msgs/JointControllerState``, in order.
STATE_FIELDS = ('error', 'error_derivative', 'fuzzy_e', 'fuzzy_de', 'layer1_output', 'alpha',
                'integral', 'effort_unsaturated')

_NAME = re.compile(r'^[a-z][a-z0-9_]*$')
_ROS_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')


class EntryPointError(ValueError):
    """An entry point of :data:`ENTRY_POINT_GROUP` that cannot be registered (names its dist)."""


def _finite(what: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ValueError(f'{what} = {value!r} must be a finite number')
    return float(value)


def _pair(what: str, value: object) -> tuple[float, float]:
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ValueError(f'{what} = {value!r} must be a pair (lower, upper)')
    lo, hi = _finite(f'{what}[0]', value[0]), _finite(f'{what}[1]', value[1])
    if not lo < hi:
        raise ValueError(f'{what} = {value!r}: lower must be < upper')
    return lo, hi


@dataclass(frozen=True)
class GainSpec:
    """One per-joint gain of a controller.

    Parameters
    ----------
    name : str
        Field name in code and in the gain vectors (``lam``; a Python identifier).
    ros_name : str
        ROS parameter suffix (``<joint>.<ros_name>``, e.g. ``lambda``).
    unit : str
        Unit of the value (``N*m/rad``; ``1`` when dimensionless).
    bounds : (float, float)
        Valid range ``[lower, upper]`` (the node's ``FloatingPointRange``, the simulator's
        check).
    default : tuple of float
        Default per joint: joint ``i`` takes ``default[min(i, len - 1)]`` (one value: every
        joint); each inside ``bounds``.
    description : str
        What the gain does, with its equation (the ROS descriptor: ``<joint>: <description>.``).
    search : (float, float) or None
        Tuning box in natural units (searched as ``log10`` of it when ``scale = 'log10'``,
        both ends then > 0); None: the gain is not searched (see :attr:`ControllerSpec.fixed`).
    scale : {'log10', 'linear'}
        How the tuner searches it.
    rationale : str
        Why the search box is where it is (recorded with every tuning).

    """

    name: str
    ros_name: str
    unit: str
    bounds: tuple[float, float]
    default: tuple[float, ...]
    description: str
    search: tuple[float, float] | None = None
    scale: str = 'log10'
    rationale: str = ''

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ValueError(f'GainSpec name = {self.name!r} must be a Python identifier')
        if not isinstance(self.ros_name, str) or not _ROS_NAME.match(self.ros_name):
            raise ValueError(f'GainSpec {self.name}: ros_name = {self.ros_name!r} must match '
                             f'{_ROS_NAME.pattern}')
        for attr in ('unit', 'description', 'rationale'):
            if not isinstance(getattr(self, attr), str):
                raise ValueError(f'GainSpec {self.name}: {attr} must be a str')
        if not self.description:
            raise ValueError(f'GainSpec {self.name}: description must not be empty')
        lo, hi = _pair(f'GainSpec {self.name}: bounds', self.bounds)
        object.__setattr__(self, 'bounds', (lo, hi))
        default = self.default
        if isinstance(default, (int, float)):
            default = (default,)
        if not isinstance(default, (tuple, list)) or not default:
            raise ValueError(f'GainSpec {self.name}: default = {self.default!r} must be a '
                             'number or a non-empty tuple of numbers (per joint)')
        vals = tuple(_finite(f'GainSpec {self.name}: default', v) for v in default)
        for v in vals:
            if not lo <= v <= hi:
                raise ValueError(f'GainSpec {self.name}: default {v!r} is outside bounds '
                                 f'[{lo:g}, {hi:g}]')
        object.__setattr__(self, 'default', vals)
        if self.scale not in SCALES:
            raise ValueError(f'GainSpec {self.name}: scale = {self.scale!r} is not one of '
                             f'{SCALES}')
        if self.search is not None:
            a, b = _pair(f'GainSpec {self.name}: search', self.search)
            if a < lo or b > hi:
                raise ValueError(f'GainSpec {self.name}: search [{a:g}, {b:g}] is outside '
                                 f'bounds [{lo:g}, {hi:g}]')
            if self.scale == 'log10' and a <= 0.0:
                raise ValueError(f'GainSpec {self.name}: a log10 search needs a lower end > 0, '
                                 f'got {a!r}')
            object.__setattr__(self, 'search', (a, b))

    def default_for(self, joint: int) -> float:
        """Default of joint ``joint`` (0-based; joints past the tuple take its last entry)."""
        return self.default[min(joint, len(self.default) - 1)]


@dataclass(frozen=True)
class KernelSpec:
    """The batch simulator's accelerated form of a controller (numba, fused with the plant).

    ``pack(configs)`` returns the packed state of the controller's core configurations;
    ``step`` is the numba step on that state. The simulator drives the kernels it knows by
    ``step`` (:mod:`fost_study.simulation.baselines`); a spec with ``kernel = None`` runs
    through the Python loop over :attr:`ControllerSpec.make_law` instead.
    """

    pack: Callable[..., Any]
    step: Callable[..., Any]

    def __post_init__(self) -> None:
        if not callable(self.pack) or not callable(self.step):
            raise ValueError('KernelSpec: pack and step must be callables')


@dataclass(frozen=True)
class LawContext:
    """What a core factory gets: the loop, the gains, the limits and the nominal arm.

    Parameters
    ----------
    controller_type : str
        The spec's name (one factory may serve several types, as the fuzzy family's does).
    h : float
        Sample time (s).
    memory : int
        Grunwald-Letnikov memory (samples; the fuzzy family).
    joints : tuple of str
        Joint names, the order of every vector.
    gains : tuple of dict
        Per joint ``{GainSpec.name: value}``.
    effort_limit : float
        Output bound ``+-effort_limit`` (N*m) the core may saturate against.
    model : ArmModel or None
        Nominal arm (:mod:`fost_controller.core.arm_model`) when the spec ``needs_model``.
    alpha_integral, gl_scheme : str
        The fuzzy family's options (``ControllerConfig``).
    antiwindup : str
        Anti-windup strategy of the cores that have one (``core.pid.ANTIWINDUP``).
    tt : float or None
        Back-calculation tracking time (s).
    rdd_source : str
        Computed torque's acceleration feedforward.
    g : float
        Nominal gravity (m/s^2).

    """

    controller_type: str
    h: float
    memory: int
    joints: tuple[str, ...]
    gains: tuple[Mapping[str, float], ...]
    effort_limit: float
    model: Any = None
    alpha_integral: str = 'inside'
    gl_scheme: str = 'direct'
    antiwindup: str = 'conditional'
    tt: float | None = None
    rdd_source: str = 'finite_difference'
    g: float = DEFAULT_G

    def per_joint(self, name: str) -> tuple[float, ...]:
        """Gain ``name`` of every joint."""
        return tuple(float(g[name]) for g in self.gains)


@dataclass(frozen=True)
class ControllerSpec:
    """Everything that differs between controller types (one registry entry).

    Parameters
    ----------
    name : str
        ``controller_type`` as the node, the tuner and the studies spell it
        (``[a-z][a-z0-9_]*``).
    label : str
        Name in figures and reports.
    summary : str
        One sentence with the control law (the node's ``controller_type`` description).
    family : {'fuzzy', 'baseline'}
        See :data:`FAMILIES`.
    gains : tuple of GainSpec
        Per-joint gains, in the order of the gain vectors.
    make_law : callable
        Core factory ``make_law(LawContext) -> ControlLaw``: an object with ``step(r, rd, y,
        yd) -> (u_unsaturated (n,), internals (8, n))`` (rad, rad/s, N*m; rows
        :data:`STATE_FIELDS`, NaN where the law has none), ``reset()``, ``set_gains(i, dict)``
        and the flags ``needs_velocity``, ``live_gains`` (see
        :class:`fost_controller.control_laws.ControlLaw`).
    log_rows : tuple of str
        The rows of :data:`STATE_FIELDS` the law fills.
    kernel : KernelSpec or None
        The batch simulator's packed layout and numba step; None: the Python loop.
    needs_model : bool
        The core needs the nominal arm (``robot_description`` on the node).
    needs_velocity : bool
        The law uses the measured and reference joint velocities.
    saturates : bool
        The core saturates (and winds up) against ``+-effort_limit``, so the node makes
        ``effort_limit`` read-only.
    fixed : mapping
        Gains the type fixes (not searched), ``{GainSpec.name: value}``.
    fixed_reason : str
        Why (recorded in the tuner's search space).
    color, linestyle :
        Matplotlib colour and line style of the figures (None: a spare colour, solid).

    """

    name: str
    label: str
    summary: str
    family: str
    gains: tuple[GainSpec, ...]
    make_law: Callable[[LawContext], Any]
    log_rows: tuple[str, ...]
    kernel: KernelSpec | None = None
    needs_model: bool = False
    needs_velocity: bool = False
    saturates: bool = True
    fixed: Mapping[str, float] = field(default_factory=dict)
    fixed_reason: str = ''
    color: str | None = None
    linestyle: Any = '-'

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f'ControllerSpec name = {self.name!r} must match {_NAME.pattern}')
        who = f'ControllerSpec {self.name}'
        for attr in ('label', 'summary'):
            if not isinstance(getattr(self, attr), str) or not getattr(self, attr):
                raise ValueError(f'{who}: {attr} must be a non-empty str')
        if self.family not in FAMILIES:
            raise ValueError(f'{who}: family = {self.family!r} is not one of {FAMILIES}')
        gains = tuple(self.gains) if isinstance(self.gains, (tuple, list)) else ()
        if not gains or not all(isinstance(g, GainSpec) for g in gains):
            raise ValueError(f'{who}: gains must be a non-empty tuple of GainSpec')
        for attr in ('name', 'ros_name'):
            seen = [getattr(g, attr) for g in gains]
            if len(set(seen)) != len(seen):
                raise ValueError(f'{who}: gain {attr}s {seen} are not unique')
        object.__setattr__(self, 'gains', gains)
        if not callable(self.make_law):
            raise ValueError(f'{who}: make_law must be callable (LawContext -> ControlLaw)')
        rows = tuple(self.log_rows) if isinstance(self.log_rows, (tuple, list)) else None
        if rows is None or not set(rows) <= set(STATE_FIELDS):
            raise ValueError(f'{who}: log_rows = {self.log_rows!r} must be rows of '
                             f'{STATE_FIELDS}')
        object.__setattr__(self, 'log_rows', rows)
        if self.kernel is not None and not isinstance(self.kernel, KernelSpec):
            raise ValueError(f'{who}: kernel must be a KernelSpec or None')
        for attr in ('needs_model', 'needs_velocity', 'saturates'):
            if not isinstance(getattr(self, attr), bool):
                raise ValueError(f'{who}: {attr} = {getattr(self, attr)!r} must be True or False')
        if not isinstance(self.fixed, Mapping):
            raise ValueError(f'{who}: fixed must be a mapping gain name -> value')
        by_name = {g.name: g for g in gains}
        fixed = {}
        for k, v in self.fixed.items():
            if k not in by_name:
                raise ValueError(f'{who}: fixed gain {k!r} is not one of {tuple(by_name)}')
            fixed[k] = _finite(f'{who}: fixed[{k!r}]', v)
        for g in gains:
            if g.name not in fixed and g.search is None:
                raise ValueError(f'{who}: gain {g.name} has neither a search box nor a fixed '
                                 'value')
        object.__setattr__(self, 'fixed', MappingProxyType(fixed))
        if not isinstance(self.fixed_reason, str) or (fixed and not self.fixed_reason):
            raise ValueError(f'{who}: fixed gains need a fixed_reason (a non-empty str)')
        if self.color is not None and not isinstance(self.color, str):
            raise ValueError(f'{who}: color = {self.color!r} must be a str or None')

    @property
    def fields(self) -> tuple[str, ...]:
        """Gain names, in the order of the gain vectors."""
        return tuple(g.name for g in self.gains)

    def gain(self, name: str) -> GainSpec:
        """Return the :class:`GainSpec` called ``name`` (``ValueError`` naming the valid ones)."""
        for g in self.gains:
            if g.name == name:
                return g
        raise ValueError(f'{self.name} has no gain {name!r}; gains: {self.fields}')

    def default_gains(self, n_joints: int) -> list[dict[str, float]]:
        """Default gains of ``n_joints`` joints, ``[{name: value}, ...]``."""
        return [{g.name: g.default_for(i) for g in self.gains} for i in range(n_joints)]


# ---------------------------------------------------------------------------- the registry
_LOCK = threading.Lock()
_REGISTRY: dict[str, ControllerSpec] | None = None
_ORIGIN: dict[str, str] = {}
_BUILTIN = 'fost_controller (built in)'


def _dist_name(ep: importlib.metadata.EntryPoint) -> str:
    dist = getattr(ep, 'dist', None)
    if dist is None:
        return '<unknown distribution>'
    return f'{dist.metadata["Name"]} {dist.version}'


def _load_entry_point(ep: importlib.metadata.EntryPoint) -> ControllerSpec:
    where = (f'entry point {ep.name!r} = {ep.value!r} of distribution {_dist_name(ep)} '
             f'(group {ENTRY_POINT_GROUP})')
    try:
        obj = ep.load()
    except Exception as exc:  # noqa: BLE001 - any import error of a plugin is reported as such
        raise EntryPointError(f'{where}: cannot load it: {type(exc).__name__}: {exc}') from exc
    if not isinstance(obj, ControllerSpec) and callable(obj):
        try:
            obj = obj()
        except Exception as exc:  # noqa: BLE001 - a failing factory is a broken plugin
            raise EntryPointError(f'{where}: calling it failed: {type(exc).__name__}: '
                                  f'{exc}') from exc
    if not isinstance(obj, ControllerSpec):
        raise EntryPointError(f'{where}: gives a {type(obj).__name__}, not a ControllerSpec')
    if obj.name != ep.name:
        raise EntryPointError(f'{where}: its ControllerSpec is named {obj.name!r}; the entry '
                              'point must carry the same name')
    return obj


def _build() -> dict[str, ControllerSpec]:
    from fost_controller.builtin_controllers import BUILTIN_SPECS

    reg = {s.name: s for s in BUILTIN_SPECS}
    owners: dict[str, str] = {s.name: _BUILTIN for s in BUILTIN_SPECS}
    eps = sorted(importlib.metadata.entry_points(group=ENTRY_POINT_GROUP),
                 key=lambda e: (e.name, _dist_name(e)))
    for ep in eps:
        if ep.name in reg:
            raise EntryPointError(
                f'entry point {ep.name!r} = {ep.value!r} of distribution {_dist_name(ep)} '
                f'(group {ENTRY_POINT_GROUP}): controller {ep.name!r} is already registered by '
                f'{owners[ep.name]}')
        reg[ep.name] = _load_entry_point(ep)
        owners[ep.name] = f'distribution {_dist_name(ep)}'
    _ORIGIN.clear()
    _ORIGIN.update(owners)
    return reg


def _registry() -> dict[str, ControllerSpec]:
    global _REGISTRY
    reg = _REGISTRY
    if reg is None:
        with _LOCK:
            if _REGISTRY is None:
                _REGISTRY = _build()
            reg = _REGISTRY
    return reg


def refresh() -> None:
    """Forget the registry; the next look-up scans the entry points again."""
    global _REGISTRY
    with _LOCK:
        _REGISTRY = None


def names() -> tuple[str, ...]:
    """Every registered ``controller_type``: the built-ins in the paper's order, then plugins."""
    return tuple(_registry())


def specs() -> tuple[ControllerSpec, ...]:
    """Every registered :class:`ControllerSpec`, in the order of :func:`names`."""
    return tuple(_registry().values())


def get(name: object) -> ControllerSpec:
    """Return the spec of controller ``name``; ``ValueError`` naming the registered ones."""
    reg = _registry()
    if isinstance(name, str) and name in reg:
        return reg[name]
    value = getattr(name, 'value', None)  # a ControllerType
    if isinstance(value, str) and value in reg:
        return reg[value]
    raise ValueError(f'controller_type = {name!r} is not one of {tuple(reg)}')


def origin(name: str) -> str:
    """Return who registered ``name`` (``fost_controller (built in)``, ``distribution D V``)."""
    get(name)
    return _ORIGIN[name]


def is_builtin(name: str) -> bool:
    """Return whether ``name`` is one of the built-in controllers."""
    return origin(name) == _BUILTIN


def fuzzy_names() -> tuple[str, ...]:
    """Return the registered controllers of the fuzzy family."""
    return tuple(s.name for s in specs() if s.family == 'fuzzy')


def baseline_names() -> tuple[str, ...]:
    """Return the registered controllers of the baseline family (built-in and plugins)."""
    return tuple(s.name for s in specs() if s.family == 'baseline')
