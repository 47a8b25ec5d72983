"""The shipped delay sets (config/<controller>_delay.yaml) re-simulate and hold at d = 1.

Each set reproduces its record's delay-free and one-step-delay OBF exactly (the core computes
the same bits on every x86-64 CPU) and keeps its OBF at one step of delay within 2x of its own
delay-free OBF, the property it was tuned for. A controller ships a delay set only when a
non-chaotic one was found (``scripts/tune_campaign --ship`` or ``scripts/tune --pick eligible``).
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from fost_controller import registry
from fost_controller.core.controllers import JointGains
from fost_controller.params_file import read_params_file
from fost_study.simulator import StudyCase, simulate

CONFIG = Path(__file__).resolve().parents[2] / 'fost_controller' / 'config'
SHIPPED = [c for c in registry.names() if (CONFIG / f'{c}_delay.yaml').is_file()]


def _obf(controller: str, path: Path, d: int) -> float:
    rows = [tuple(g.values()) for g in read_params_file(path, controller).gains]
    gains = [JointGains(*r) for r in rows] if controller in registry.fuzzy_names() else rows
    case = StudyCase('loop_delay', d)
    return float(simulate(gains, case, controller_type=controller, record=False).metrics.obf)


def test_delay_sets_ship_with_their_records() -> None:
    """Some delay sets ship, each with its record; every paper set stays."""
    assert SHIPPED
    assert all((CONFIG / 'tuning' / f'{c}_delay.json').is_file() for c in SHIPPED)
    assert all((CONFIG / f'{c}.yaml').is_file() for c in registry.names())


@pytest.mark.parametrize('controller', SHIPPED)
def test_delay_set_reproduces_its_record_and_holds_at_one_step(controller: str) -> None:
    """The OBF without and with one step of delay equal the record's, the second <= 2x."""
    path = CONFIG / f'{controller}_delay.yaml'
    rec = json.loads((CONFIG / 'tuning' / f'{controller}_delay.json').read_text())
    assert rec['objective_kind'] == 'delay'
    d0, d1 = _obf(controller, path, 0), _obf(controller, path, 1)
    # a protocol run's record (tune_campaign --ship) or a scripts/tune record
    late = (rec['best_delayed']['obf'] if 'best_delayed' in rec
            else rec['delay_objective']['obf_delayed'])
    assert d0 == rec['best']['obf'] and d1 == late
    assert d1 <= 2.0 * d0
