"""The plant's realtime report (what a run did not hold, and only that) and its slot wait."""

from __future__ import annotations

import pytest

pytest.importorskip('rclpy')
from arm_sim import plant_timing  # noqa: E402
from arm_sim.plant_timing import BUDGET, not_held, wait_until  # noqa: E402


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


class _FakeClock:
    """perf_counter / sleep stand-ins: each reading advances 1 us, a sleep by its length."""

    def __init__(self, t: float) -> None:
        self.t = t
        self.sleeps: list[float] = []

    def perf_counter(self) -> float:
        self.t += 1e-6
        return self.t

    def sleep(self, s: float) -> None:
        self.sleeps.append(s)
        self.t += s


@pytest.mark.parametrize('now, due, spin, slept', [
    (0.0, 1e-3, 2e-4, 8e-4 - 1e-6),  # sleep to 0.2 ms before the slot, then wait actively
    (0.0, 1e-3, 0.0, 1e-3 - 1e-6),  # no spin: sleep to the slot
    (0.0, 1e-4, 2e-4, None),  # closer than the spin margin: active wait only
    (5e-3, 1e-3, 2e-4, None),  # a late slot: no wait at all
])
def test_wait_until_sleeps_to_the_margin_then_spins(monkeypatch: pytest.MonkeyPatch, now: float,
                                                    due: float, spin: float,
                                                    slept: float | None) -> None:
    """wait_until sleeps once, to due - spin (none inside the margin), returns a time >= due."""
    clock = _FakeClock(now)
    monkeypatch.setattr(plant_timing.time, 'perf_counter', clock.perf_counter)
    monkeypatch.setattr(plant_timing.time, 'sleep', clock.sleep)
    got = wait_until(due, spin)
    assert got >= due and got == clock.t
    if slept is None:
        assert clock.sleeps == []
    else:
        assert clock.sleeps == [pytest.approx(slept, abs=1e-12)]
    if due > now:  # the active wait ends within one clock reading of the slot
        assert got - due <= 1e-6 + 1e-12
