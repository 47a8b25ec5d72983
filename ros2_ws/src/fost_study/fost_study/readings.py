"""Readings of the paper: every choice the paper leaves open, as one validated option set.

The paper (``paper-notes.md``, "Readings still open") fixes the plant, the controllers, the
metric and the protocol, but several details that decide the comparison are garbled or absent.
A :class:`Reading` names one value for each; the simulator, the graph nodes, the tuner, the
studies and the reproduction campaign all take it, and every result records it
(:meth:`Reading.to_dict`). The project runs :data:`DEFAULT`; :data:`AS_PRINTED` is the paper
as printed. Command-line tools take ``--reading FILE.yaml`` and repeated
``--set key=value`` (:func:`add_reading_arguments`, :func:`reading_from_args`).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, NamedTuple

__all__ = [
    'ALPHA_INTEGRAL',
    'AS_PRINTED',
    'DEFAULT',
    'NOISE_LAWS',
    'OUTPUT_METRICS',
    'READING_HELP',
    'Reading',
    'ReadingError',
    'SIMULATOR_OPTIONS',
    'add_reading_arguments',
    'gl_scheme_of',
    'node_parameters',
    'reading_from_args',
    'reading_label',
    'simulation_config',
    'unsupported',
]

ALPHA_INTEGRAL = ('outside', 'inside')
OUTPUT_METRICS = ('plant_output', 'true')
NOISE_LAWS = ('uniform_pm1', 'uniform_01')
INITIAL_STATES = ('reference', 'zero')

#: What each key means (``--help`` of every tool that runs episodes lists this).
READING_HELP: dict[str, str] = {
    'gl_memory': 'samples L of both Grünwald-Letnikov operators: an integer >= 1 (100 as '
                 'printed, 1000), or "full" (every sample since t = 0)',
    'alpha_integral': 'where the self-tuning factor acts on the integral path of eq. 41: '
                      '"outside" (alpha * kupi * I^lambda[U]) or "inside" '
                      '(kupi * I^lambda[alpha * U])',
    'output_metric': 'IAE of the output-disturbance study on "plant_output" (theta + d, what '
                     'the sensor reads) or "true" (theta)',
    'noise_hold': 'sensor-noise sample-and-hold time in s, a multiple of h (0.001 = a new draw '
                  'every step; Simulink random blocks default to 0.1)',
    'noise_law': 'sensor-noise law: "uniform_pm1" (rand on [-1, 1]) or "uniform_01" '
                 '(MATLAB rand on [0, 1])',
    'initial_state': 'arm at t = 0: "reference" (theta(0) = r(0), at rest) or "zero"',
}


class ReadingError(ValueError):
    """A reading key or value that is not valid (the message names both and the valid set)."""


@dataclass(frozen=True)
class Reading:
    """One reading of the paper's open choices (see :data:`READING_HELP` for each field).

    Parameters
    ----------
    gl_memory : int or 'full'
        GL memory ``L`` (samples); ``'full'`` keeps every sample since t = 0.
    alpha_integral : {'outside', 'inside'}
        Place of ``alpha`` on the integral path of eq. 41.
    output_metric : {'plant_output', 'true'}
        Signal whose IAE scores the output-disturbance study.
    noise_hold : float
        Sample-and-hold time of the sensor noise (s), > 0.
    noise_law : {'uniform_pm1', 'uniform_01'}
        Distribution of ``rand`` in eq. 50.
    initial_state : {'reference', 'zero'}
        Initial arm state.
    name : str
        A label for tables and file names (not part of the physics).

    """

    gl_memory: int | str = 100
    alpha_integral: str = 'outside'
    output_metric: str = 'plant_output'
    noise_hold: float = 0.001
    noise_law: str = 'uniform_pm1'
    initial_state: str = 'reference'
    name: str = 'as_printed'

    def __post_init__(self) -> None:
        m = self.gl_memory
        if isinstance(m, str) and m.strip().lower() == 'full':
            object.__setattr__(self, 'gl_memory', 'full')
        elif isinstance(m, bool) or not isinstance(m, int) or m < 1:
            raise ReadingError(f'gl_memory = {m!r} must be an integer >= 1 or "full"')
        for key, valid in (('alpha_integral', ALPHA_INTEGRAL), ('output_metric', OUTPUT_METRICS),
                           ('noise_law', NOISE_LAWS), ('initial_state', INITIAL_STATES)):
            if getattr(self, key) not in valid:
                raise ReadingError(f'{key} = {getattr(self, key)!r} is not one of {valid}')
        h = self.noise_hold
        if isinstance(h, bool) or not isinstance(h, (int, float)) or not math.isfinite(h) \
                or h <= 0.0:
            raise ReadingError(f'noise_hold = {h!r} must be a finite time > 0 (s)')
        object.__setattr__(self, 'noise_hold', float(h))
        if not isinstance(self.name, str) or not self.name:
            raise ReadingError(f'name = {self.name!r} must be a non-empty string')

    def memory_samples(self, n_steps: int) -> int:
        """Return ``L`` for an episode of ``n_steps`` steps (``'full'``: ``max(n_steps, 1)``)."""
        return max(int(n_steps), 1) if self.gl_memory == 'full' else int(self.gl_memory)

    def noise_hold_steps(self, h: float) -> int:
        """Return the noise hold in steps of ``h``; ``ReadingError`` unless a multiple of h."""
        n = round(self.noise_hold / h)
        if n < 1 or abs(n * h - self.noise_hold) > 1e-9 * max(h, self.noise_hold):
            raise ReadingError(f'noise_hold = {self.noise_hold!r} s is not a positive multiple '
                               f'of h = {h!r} s')
        return n

    def to_dict(self) -> dict[str, Any]:
        """Return the reading as plain values (for records, summaries and bag metadata)."""
        return dataclasses.asdict(self)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Reading:
        """Build from a mapping of known keys; an unknown key is a :class:`ReadingError`."""
        cls.check_keys(values)
        return cls(**dict(values))

    @classmethod
    def check_keys(cls, values: Mapping[str, Any]) -> None:
        """Raise :class:`ReadingError` naming the keys of ``values`` that are not reading keys."""
        known = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(values) - known)
        if unknown:
            raise ReadingError(f'unknown reading key(s) {unknown}; known: {sorted(known)}')

    def with_values(self, **values: Any) -> Reading:
        """Return a copy with some keys replaced (validated like the constructor)."""
        return Reading.from_mapping({**self.to_dict(), **values})

    def changes_from(self, base: Reading) -> dict[str, Any]:
        """Return the keys (other than ``name``) whose value differs from ``base``."""
        a, b = self.to_dict(), base.to_dict()
        return {k: v for k, v in a.items() if k != 'name' and b[k] != v}


#: The paper as printed, with the project's settled readings (paper-notes.md).
AS_PRINTED = Reading()

#: The project's default: the reading closest to the paper's tables in the reproduction
#: campaign (``docs/reproduction.md``: median |log10 ours/paper| 0.92 against 1.56 as printed,
#: the only single change below 1.0), i.e. the self-tuning factor scales what the GL integral
#: accumulates, ``kupi * I^lambda[alpha * U]``. The shipped gains are tuned under it.
DEFAULT = AS_PRINTED.with_values(name='default', alpha_integral='inside')


def _parse_value(key: str, text: str) -> Any:
    if key == 'gl_memory':
        if text.strip().lower() == 'full':
            return 'full'
        try:
            return int(text)
        except ValueError:
            raise ReadingError(f'--set gl_memory={text!r}: an integer or "full"') from None
    if key == 'noise_hold':
        try:
            return float(text)
        except ValueError:
            raise ReadingError(f'--set noise_hold={text!r}: a time in s, e.g. 0.1') from None
    return text


def _parse_sets(sets: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for spec in sets:
        key, sep, text = spec.partition('=')
        key = key.strip()
        if not sep or not key:
            raise ReadingError(f'--set {spec!r}: expected KEY=VALUE, e.g. gl_memory=1000')
        if key not in READING_HELP and key != 'name':
            raise ReadingError(f'--set {spec!r}: unknown key {key!r}; known: '
                               f'{sorted([*READING_HELP, "name"])}')
        out[key] = _parse_value(key, text.strip())
    return out


def load_reading(path: Path, base: Reading | None = None) -> Reading:
    """Read a reading from a YAML file: its keys replace those of ``base`` (:data:`DEFAULT`).

    The file is a mapping of keys, optionally under ``reading:``; a key it leaves out keeps
    the value of ``base``.
    """
    return (DEFAULT if base is None else base).with_values(**_load_mapping(path))


def _load_mapping(path: Path) -> dict[str, Any]:
    import yaml

    try:
        doc = yaml.safe_load(Path(path).read_text(encoding='utf8'))
    except OSError as exc:
        raise ReadingError(f'--reading {str(path)!r}: cannot read the file ({exc.strerror})') \
            from None
    except yaml.YAMLError as exc:
        raise ReadingError(f'--reading {str(path)!r}: not valid YAML ({exc})') from None
    if isinstance(doc, dict) and isinstance(doc.get('reading'), dict):
        doc = doc['reading']
    if not isinstance(doc, dict):
        raise ReadingError(f'--reading {str(path)!r}: expected a mapping key: value')
    try:
        Reading.check_keys(doc)
    except ReadingError as exc:
        raise ReadingError(f'--reading {str(path)!r}: {exc}') from None
    return dict(doc)


def add_reading_arguments(parser: argparse.ArgumentParser) -> None:
    """Add ``--reading FILE.yaml`` and ``--set KEY=VALUE`` (with every key explained)."""
    keys = '; '.join(f'{k}: {v}' for k, v in READING_HELP.items())
    group = parser.add_argument_group(
        'reading of the paper', 'the choices the paper leaves open (default: the project\'s '
        f'reading {DEFAULT.to_dict()}, which differs from the paper as printed in '
        f'{DEFAULT.changes_from(AS_PRINTED)}; --set alpha_integral=outside gives the paper as '
        f'printed). Keys: {keys}')
    group.add_argument('--reading', type=Path, default=None, metavar='FILE.yaml',
                       help='a reading as a YAML mapping of the keys below')
    group.add_argument('--set', dest='reading_set', action='append', default=[],
                       metavar='KEY=VALUE', help='override one key (repeatable; after --reading)')


def reading_from_args(args: argparse.Namespace) -> Reading:
    """Return the reading selected by :func:`add_reading_arguments`'s options.

    The file's keys, then each ``--set``, replace those of :data:`DEFAULT`. Unless a name is
    given, the result is named ``default``, ``as_printed`` when it is the paper as printed, or
    after its changes to the default (:func:`reading_label`).
    """
    values = _load_mapping(args.reading) if getattr(args, 'reading', None) else {}
    values.update(_parse_sets(getattr(args, 'reading_set', []) or []))
    out = DEFAULT.with_values(**values)
    if 'name' not in values:
        if not out.changes_from(AS_PRINTED):
            out = out.with_values(name=AS_PRINTED.name)
        elif out.changes_from(DEFAULT):
            out = out.with_values(name=reading_label(out, DEFAULT))
    return out


def reading_label(reading: Reading, base: Reading = AS_PRINTED) -> str:
    """Return a name for ``reading`` from its changes to ``base``: ``gl_memory=1000+...``."""
    changes = reading.changes_from(base)
    if not changes:
        return base.name
    return '+'.join(f'{k}={v:g}' if isinstance(v, float) else f'{k}={v}'
                    for k, v in changes.items())


# ---------------------------------------------------------------------------------------------
# Reading -> simulator
# ---------------------------------------------------------------------------------------------


class SimulatorOption(NamedTuple):
    """How one reading key reaches the simulator.

    ``field`` is the name of the ``SimulationConfig`` or ``ControllerConfig`` field that
    takes the key's value once the simulator has it; ``implicit`` is the value the simulator
    computes while it has no such field (``None``: the key has a dedicated mapping), and
    ``studies`` the studies in which the key changes the episode or its score (empty: all).
    """

    field: str
    implicit: Any
    studies: tuple[str, ...] = ()


#: One line per reading key. A key whose field the simulator lacks is computable only at
#: its ``implicit`` value (``noise_hold`` ``'step'``: one new draw per step of ``h``); once
#: the simulator gains the field, the value is passed through and every value is accepted.
SIMULATOR_OPTIONS: dict[str, SimulatorOption] = {
    'gl_memory': SimulatorOption('memory', None),
    'alpha_integral': SimulatorOption('alpha_integral', 'outside'),
    'output_metric': SimulatorOption('output_metric', 'true', ('output_disturbance',)),
    'noise_hold': SimulatorOption('noise_hold', 'step', ('noise',)),
    'noise_law': SimulatorOption('noise_law', 'uniform_pm1', ('noise',)),
    'initial_state': SimulatorOption('initial_state', None),
}


def _fields(cls: type) -> set[str]:
    return {f.name for f in dataclasses.fields(cls)}


def _config_classes() -> tuple[type, type]:
    from fost_controller.core.controllers import ControllerConfig

    from fost_study.simulator import SimulationConfig

    return SimulationConfig, ControllerConfig


def unsupported(reading: Reading, study: str | None = None, h: float = 1e-3) -> dict[str, str]:
    """Return ``{key: reason}`` for the keys of ``reading`` this simulator cannot compute.

    Parameters
    ----------
    reading : Reading
        The reading to check.
    study : str, optional
        The study the episode belongs to (a key acting only in other studies is then
        irrelevant, e.g. ``output_metric`` outside the output-disturbance study); ``None``
        checks every study.
    h : float
        Step (s) of the episode (for ``noise_hold``).

    """
    sim_cls, ctrl_cls = _config_classes()
    have = _fields(sim_cls) | _fields(ctrl_cls)
    out: dict[str, str] = {}
    for key, opt in SIMULATOR_OPTIONS.items():
        if opt.implicit is None or opt.field in have:
            continue
        if study is not None and opt.studies and study not in opt.studies:
            continue
        value = getattr(reading, key)
        if key == 'noise_hold':
            ok = abs(value - h) <= 1e-12 * max(h, value)
            implicit = f'{h!r} (one draw per step)'
        else:
            ok = value == opt.implicit
            implicit = repr(opt.implicit)
        if not ok:
            out[key] = (f'{key} = {value!r} is not supported by this simulator yet (it computes '
                        f'{key} = {implicit} only; no field {opt.field!r} in SimulationConfig '
                        'or ControllerConfig)')
    return out


def simulation_config(reading: Reading, *, study: str | None = None, duration: float = 10.0,
                      h: float = 1e-3, controller: str = 'fostfpid', base: Any = None) -> Any:
    """Return the simulator's ``SimulationConfig`` of ``reading`` (never a different reading).

    Parameters
    ----------
    reading : Reading
        The reading to map.
    study : str, optional
        The episode's study (see :func:`unsupported`); ``None``: valid for every study.
    duration, h : float
        Episode length and step (s); ``gl_memory = 'full'`` keeps every sample of the episode,
        ``L = duration / h`` (the Grünwald-Letnikov sum over all samples since t = 0).
    controller : str
        A fuzzy controller type or a baseline (``SimulationConfig.with_controller_type``).
    base : SimulationConfig, optional
        Everything else (arm, effort limit, reference); default ``SimulationConfig()``.

    Raises
    ------
    ReadingError
        For a key whose value this simulator cannot compute (:func:`unsupported`).

    """
    if not isinstance(reading, Reading):
        raise ReadingError(f'reading must be a Reading, got {type(reading).__name__}')
    missing = unsupported(reading, study, h)
    if missing:
        where = 'any study' if study is None else f'study {study!r}'
        raise ReadingError(f'reading {reading.name!r} in {where}: ' + '; '.join(missing.values()))
    sim_cls, ctrl_cls = _config_classes()
    cfg = sim_cls() if base is None else base
    n_steps = int(round(duration / h))
    ctrl_kw: dict[str, Any] = {'h': h, 'memory': reading.memory_samples(n_steps),
                               'gl_scheme': gl_scheme_of(reading)}
    sim_kw: dict[str, Any] = {'initial_state': reading.initial_state}
    ctrl_fields, sim_fields = _fields(ctrl_cls), _fields(sim_cls)
    for key, opt in SIMULATOR_OPTIONS.items():
        if opt.implicit is None:
            continue
        if opt.field in ctrl_fields:
            ctrl_kw[opt.field] = getattr(reading, key)
        elif opt.field in sim_fields:
            sim_kw[opt.field] = getattr(reading, key)
    try:
        ctrl = dataclasses.replace(cfg.controller, **ctrl_kw)
        return dataclasses.replace(cfg, controller=ctrl, **sim_kw).with_controller_type(controller)
    except ValueError as exc:
        raise ReadingError(f'reading {reading.name!r}: {exc}') from None


# ---------------------------------------------------------------------------------------------
# Reading -> node parameters
# ---------------------------------------------------------------------------------------------


def gl_scheme_of(reading: Reading) -> str:
    """Return the GL evaluation scheme of ``reading``: ``'blocked'`` for full memory.

    Full memory sums every sample since t = 0 (``L = 10,000`` at the end of a 10 s run); the
    blocked scheme computes the same sum to rounding at ~1/4 of the direct cost. A fixed
    ``L`` keeps the direct sum (bit-equal to the shipped records).
    """
    return 'blocked' if reading.gl_memory == 'full' else 'direct'


def node_parameters(reading: Reading, *, duration: float, h: float = 1e-3) -> dict[str, Any]:
    """Return the graph nodes' parameters of ``reading``: ``{node name: {parameter: value}}``.

    The same values :func:`simulation_config` gives the simulator, so that the lockstep graph
    equals the offline episode under every reading: the controller's ``memory`` (``L``;
    ``'full'``: ``duration / h``), ``alpha_integral`` and ``gl_scheme``; the noise node's
    ``hold`` (s) and ``law``; the plant's ``initial_state``. ``output_metric`` is a metric, not
    a parameter: the analysis of a recorded run reads it from the bag's run configuration.

    Raises
    ------
    ReadingError
        ``gl_memory = 'full'`` with an unbounded run (``duration = 0``).

    """
    if not isinstance(reading, Reading):
        raise ReadingError(f'reading must be a Reading, got {type(reading).__name__}')
    n_steps = int(round(duration / h))
    if reading.gl_memory == 'full' and n_steps < 1:
        raise ReadingError('gl_memory = "full" needs a bounded run: the memory is the run\'s '
                           f'duration / h (duration = {duration!r} s)')
    reading.noise_hold_steps(h)
    return {
        'fost_controller': {'memory': reading.memory_samples(n_steps),
                            'alpha_integral': reading.alpha_integral,
                            'gl_scheme': gl_scheme_of(reading)},
        'noise': {'hold': float(reading.noise_hold), 'law': reading.noise_law},
        'plant': {'initial_state': reading.initial_state},
    }
