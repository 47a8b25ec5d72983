"""The paper's published numbers, for "paper vs. ours" tables and figures.

``data/paper_tables.csv`` (installed to ``share/fost_controller/data``) is the long-form IAE
table of ``shared/paper/paper_iae_tables.csv`` (Tables 7, 9, 11, 13, 15) extended with the OBF
values that survive in the paper's text: the tuned trajectory-tracking OBFs of Section 6
(FOSTFPID 0.0022, FOFPID 0.0090, IOSTFPID 0.0340) and Table 16 (OBF vs. m3). Every other OBF
table (8, 10, 12, 14) and Table 6 were lost in the extraction, so those cells are blank:
an OBF is never derived from the IAEs here (the paper's IACCO is unknown).

Columns: ``study, x_name, x, controller, iae_link1..3, obf, source``. The paper's study names
differ from the project's; :func:`paper_study` maps one to the other.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

__all__ = [
    'PAPER_IMPROVEMENTS',
    'PaperRow',
    'load_paper_tables',
    'paper_row',
    'paper_study',
    'paper_tables_path',
]

#: Reported OBF improvement (%) of FOSTFPID over (FOFPID, IOSTFPID) per study and case
#: (Sections 6-7 and the conclusion), as ``(study, magnitude) -> (vs FOFPID, vs IOSTFPID)``.
PAPER_IMPROVEMENTS: dict[tuple[str, float | None], tuple[float, float]] = {
    ('tracking', None): (75.55, 93.52),
    ('input_disturbance', 5.0): (98.87, 86.62),
    ('output_disturbance', 0.5): (98.70, 99.99),
    ('noise', 0.01): (93.29, 99.96),
}

_PKG_DATA = Path(__file__).resolve().parents[2] / 'data' / 'paper_tables.csv'


def paper_tables_path() -> Path:
    """Path of ``paper_tables.csv``: the installed share dir, else the package source dir."""
    try:
        from ament_index_python.packages import (
            PackageNotFoundError,
            get_package_share_directory,
        )

        try:
            p = Path(get_package_share_directory('fost_study')) / 'data' / 'paper_tables.csv'
            if p.is_file():
                return p
        except PackageNotFoundError:
            pass
    except ImportError:  # pragma: no cover
        pass
    if _PKG_DATA.is_file():
        return _PKG_DATA
    raise FileNotFoundError(f'paper_tables.csv not installed and not at {_PKG_DATA}')


@dataclass(frozen=True)
class PaperRow:
    """One row of the paper's tables (NaN where the paper gives no number)."""

    study: str
    x_name: str
    x: float | None
    controller: str
    iae: tuple[float, float, float]
    obf: float
    source: str

    @property
    def iae_total(self) -> float:
        """IAE_1 + IAE_2 + IAE_3 (NaN if any is missing)."""
        return float(sum(self.iae))


def _num(text: str) -> float:
    return float(text) if text.strip() else math.nan


def load_paper_tables(path: Path | None = None) -> tuple[PaperRow, ...]:
    """Read ``paper_tables.csv`` (default :func:`paper_tables_path`)."""
    return _load(str(path or paper_tables_path()))


@lru_cache(maxsize=4)
def _load(path: str) -> tuple[PaperRow, ...]:
    rows = []
    with open(path, newline='', encoding='utf8') as f:
        for rec in csv.DictReader(f):
            rows.append(PaperRow(
                study=rec['study'], x_name=rec['x_name'],
                x=float(rec['x']) if rec['x'].strip() else None,
                controller=rec['controller'].lower(),
                iae=(_num(rec['iae_link1']), _num(rec['iae_link2']), _num(rec['iae_link3'])),
                obf=_num(rec['obf']), source=rec['source']))
    return tuple(rows)


def paper_study(study: str, magnitude: float | None) -> str | None:
    """Return the paper's table name for a project study/case (None if it has no table).

    ``tracking -> trajectory_tracking``, ``input_disturbance -> input_disturbance_positive`` or
    ``_negative`` by the sign of the magnitude, ``output_disturbance``, ``noise ->
    sensor_noise``, ``mass -> link3_mass``.
    """
    if study == 'tracking':
        return 'trajectory_tracking'
    if study == 'input_disturbance':
        if magnitude is None or magnitude == 0:
            return None
        return 'input_disturbance_positive' if magnitude > 0 else 'input_disturbance_negative'
    return {'output_disturbance': 'output_disturbance', 'noise': 'sensor_noise',
            'mass': 'link3_mass'}.get(study)


def paper_row(study: str | None, magnitude: float | None, controller: str,
              rows: tuple[PaperRow, ...] | None = None) -> PaperRow | None:
    """Return the paper's row for a project case, or None when the paper has none."""
    if study is None:
        return None
    name = paper_study(study, magnitude)
    if name is None:
        return None
    for row in rows if rows is not None else load_paper_tables():
        if row.study != name or row.controller != controller.lower():
            continue
        if row.x is None or (magnitude is not None and math.isclose(row.x, magnitude,
                                                                    rel_tol=1e-9, abs_tol=1e-12)):
            return row
    return None
