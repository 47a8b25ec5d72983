"""How every report and figure names and draws things: one place for controllers and cases.

* :data:`CONTROLLER_STYLE` — display label, colour and line style of every controller of the
  registry (:mod:`fost_controller.registry`, the project's one list of controllers: each
  spec's ``label``, ``color``, ``linestyle``), so a controller keeps its colour in every figure
  (per-case plots, study sweeps, bars, the animation and the scatter plots of
  ``scripts/reproduce``);
* :func:`sig` — a number with a fixed count of significant digits, positional between 1e-3
  and 1e5, else ``1.23e-04`` (never wider than 9 characters for 3 digits);
* :func:`case_label` — a readable case label (``A = +5.0 N·m``, ``m3 = 0.125 kg``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from fost_controller import registry

__all__ = ['CONTROLLER_STYLE', 'ControllerStyle', 'case_label', 'colour', 'label',
           'linestyle', 'sig']


@dataclass(frozen=True)
class ControllerStyle:
    """How one controller is named and drawn.

    Attributes
    ----------
    label : str
        Name printed in tables, legends and verdicts.
    colour : str
        Matplotlib colour (the same in every figure).
    linestyle : str
        Matplotlib line style of its time series.

    """

    label: str
    colour: str
    linestyle: str


_SPARE = ('tab:brown', 'tab:pink', 'tab:olive', 'tab:cyan', 'tab:gray')


def _spec_style(i: int, spec: Any) -> ControllerStyle:
    """Style of registry spec ``spec``, the ``i``-th (a spec without a colour: a spare one)."""
    return ControllerStyle(spec.label, spec.color or _SPARE[i % len(_SPARE)], spec.linestyle)


#: Style of every registered controller (at import; a controller registered later is styled
#: from its spec on use).
CONTROLLER_STYLE: dict[str, ControllerStyle] = {
    s.name: _spec_style(i, s) for i, s in enumerate(registry.specs())
}


def _style(controller: str) -> ControllerStyle:
    if controller in CONTROLLER_STYLE:
        return CONTROLLER_STYLE[controller]
    names = registry.names()
    if controller in names:
        return _spec_style(names.index(controller), registry.get(controller))
    return ControllerStyle(controller, 'tab:gray', '-')


def label(controller: str) -> str:
    """Display label of ``controller`` (its name when it is not a known controller)."""
    return _style(controller).label


def colour(controller: str) -> str:
    """Colour of ``controller`` in every figure."""
    return _style(controller).colour


def linestyle(controller: str) -> Any:
    """Line style of ``controller``'s time series."""
    return _style(controller).linestyle


def sig(x: Any, digits: int = 3) -> str:
    """Return ``x`` with ``digits`` significant digits: ``'0.0164'``, ``'7764'``, ``'1.60e-04'``.

    Positional for ``1e-3 <= |x| < 1e5`` (integers are not rounded away: ``7764.2 -> '7764'``),
    scientific otherwise; ``''`` for None, ``'nan'``/``'inf'`` for non-finite numbers, other
    objects as ``str``.
    """
    if x is None:
        return ''
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return str(x)
    x = float(x)
    if not math.isfinite(x):
        return 'nan' if math.isnan(x) else ('inf' if x > 0 else '-inf')
    if x == 0.0:
        return '0'
    rounded = float(f'{x:.{digits - 1}e}')
    e = math.floor(math.log10(abs(rounded)))
    if digits - 1 <= e < 5:  # all the integer digits, none after the point
        return f'{x:.0f}'
    if -3 <= e < 5:
        return f'{rounded:.{max(0, digits - 1 - e)}f}'
    return f'{x:.{digits - 1}e}'


_CASE_FORMAT = {
    'input_disturbance': lambda m: f'A = {m:+.1f} N·m',
    'output_disturbance': lambda m: f'A = {m:+.2f} rad',
    'noise': lambda m: f'per = {m:g}',
    'mass': lambda m: f'm3 = {m:.3f} kg',
    'loop_delay': lambda m: f'd = {int(m)} step' + ('' if int(m) == 1 else 's'),
}


def case_label(study: str | None, magnitude: float | None, case_id: str | None = None) -> str:
    """Readable label of a study case: ``'nominal'``, ``'A = +5.0 N·m'``, ``'m3 = 0.125 kg'``.

    The suffixes a case id carries for a non-default seed, duration or step (``_s3``,
    ``_T0.2``, ``_h0.002``) follow as ``(seed 3, T 0.2 s, h 0.002 s)``. Without a known study
    the case id (or the magnitude) is returned as it is.
    """
    if study == 'tracking':
        text = 'nominal'
    elif study in _CASE_FORMAT and magnitude is not None:
        text = _CASE_FORMAT[study](float(magnitude))
    else:
        return case_id or ('' if magnitude is None else f'{magnitude:g}')
    extra = []
    for part in (case_id or '').split('_')[1:]:
        if len(part) > 1 and part[0] in 'sTh' and _is_number(part[1:]):
            unit = {'s': '', 'T': ' s', 'h': ' s'}[part[0]]
            name = {'s': 'seed', 'T': 'T', 'h': 'h'}[part[0]]
            extra.append(f'{name} {part[1:]}{unit}')
    return text + (f' ({", ".join(extra)})' if extra else '')


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
