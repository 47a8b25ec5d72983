"""The plant's realtime report: what a run did not hold of the budget, and only that."""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')
from arm_sim.plant_timing import BUDGET, not_held  # noqa: E402


def _stats(**kw: float) -> dict[str, float]:
    base = {'cycles': 10_000, 'late_pct': 0.5, 'latency_us_p99': 800, 'stale_commands': 50,
            'worst_late_us': 900, 'resyncs': 0}
    base.update(kw)
    return base


def test_within_budget_reports_nothing() -> None:
    """Figures at or under every budget give no phrase (the boundary is held)."""
    assert not_held(_stats()) == []
    assert not_held(_stats(late_pct=BUDGET['late_pct'],
                           latency_us_p99=BUDGET['latency_us_p99'], stale_commands=100)) == []


def test_each_missed_budget_named_with_its_figure() -> None:
    """Late cycles, latency p99 and stale commands over budget each get one phrase, in order."""
    got = not_held(_stats(late_pct=3.25, latency_us_p99=2214, stale_commands=544,
                          worst_late_us=12_345, resyncs=2))
    assert len(got) == 3
    assert got[0].startswith('3.25 % late cycles') and '12345 us late' in got[0]
    assert '2 re-anchored' in got[0]
    assert got[1] == 'latency p99 2214 us (budget 1000 us)'
    assert got[2].startswith('5.44 % of the cycles applied a stale command')
    assert not_held(_stats(cycles=0, stale_commands=0)) == []
