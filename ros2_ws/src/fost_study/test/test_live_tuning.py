"""Live tuning without an arm's physics: the box, the aborts, resuming, the score, the CLI.

The stand-in arm (:class:`FakeArm`) keeps the reference schedule of the controller node
(:class:`fost_controller.core.trajectory.ReferenceSchedule`) and answers state ``k`` (stamp
``k h``) with ``theta_k = r(t_k) + b(x)`` on every joint, ``b(x) = c |log10(kp1 / kp1*)|`` a bias
that grows as joint 1's kp leaves ``kp1*``, and the constant command ``u_k = (1, 2, 3)`` N·m.
Gains with ``kp1 > kp_unsafe`` add ``jump`` rad from ``t_jump`` s after their trajectory
started: that episode must be aborted there. ``interrupt_at`` raises KeyboardInterrupt in that
call of :meth:`FakeArm.run` (a kill in the middle of an episode).
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from arm_sim.signals import reference
from fost_controller.core.metrics import compute_metrics
from fost_controller.core.trajectory import NS_PER_S, ReferenceSchedule, TrajectoryPoints
from fost_study.live_tuning.backend import Samples
from fost_study.live_tuning.config import EpisodeConfig, Limits, SearchConfig
from fost_study.live_tuning.record import RecordError
from fost_study.live_tuning.runner import run_live
from fost_study.live_tuning.search import make_search
from fost_study.tuning.space import FIELDS, build_space, param_names, parse_bound

U = np.array([1.0, 2.0, 3.0])


class FakeArm:
    """See the module docstring."""

    def __init__(self, kp_best: float, c: float = 1e-2, kp_unsafe: float = math.inf,
                 jump: float = 1.0, t_jump: float = 0.05, h: float = 1e-3,
                 interrupt_at: int | None = None) -> None:
        self.h, self.kp_best, self.c = h, kp_best, c
        self.kp_unsafe, self.jump, self.t_jump = kp_unsafe, jump, t_jump
        self.interrupt_at = interrupt_at
        self.schedule = ReferenceSchedule(3)
        self.schedule.hold(np.zeros(3), None, 0, 'first_state')
        self.k = 0
        self.x = np.zeros(18)
        self.calls: list[tuple[str, object]] = []
        self.runs = 0
        self.t_traj = 0.0
        self.captured: list[Samples] = []

    def _theta(self, k: int) -> np.ndarray:
        t_ns = k * round(self.h * NS_PER_S)
        r = self.schedule.sample(t_ns).position
        b = self.c * abs(math.log10(self.x[0] / self.kp_best))
        if self.x[0] > self.kp_unsafe and k * self.h >= self.t_traj + self.t_jump - 1e-12:
            b += self.jump
        return r + b

    def _stamp(self, k: int) -> float:
        """Stamp of state ``k`` (s): on the grid ``k h``."""
        return k * self.h

    def now(self) -> float:
        """Stamp of the newest answered state (s)."""
        return self._stamp(max(self.k - 1, 0))

    def position(self) -> np.ndarray:
        """Joint positions of that state (rad)."""
        return self._theta(max(self.k - 1, 0))

    def set_gains(self, x18: Sequence[float]) -> None:
        """Take the gains (from the next state on)."""
        self.x = np.array(x18, dtype=float)
        self.calls.append(('set_gains', self.x.copy()))

    def send(self, knots: Any, t0: float, immediate: bool = False) -> None:
        """Schedule a trajectory as the controller node does."""
        self.calls.append(('send', t0))
        if knots.times.size > 2:
            self.t_traj = t0
        self.schedule.accept(TrajectoryPoints(knots.times, knots.positions, knots.velocities),
                             round(t0 * NS_PER_S), self.k * round(self.h * NS_PER_S))

    def run(self, t_from: float, t_end: float, check: Any) -> Samples:
        """Answer states stamped before ``t_end``; return those from ``t_from`` (``Arm.run``)."""
        self.runs += 1
        if self.interrupt_at is not None and self.runs == self.interrupt_at:
            raise KeyboardInterrupt
        tol = 1e-9 * self.h  # a stamp within it of a bound is on the bound
        ts, th, us, abort = [], [], [], None
        while self._stamp(self.k) < t_end - tol:
            k = self.k
            self.k += 1
            t = self._stamp(k)
            if t < t_from - tol:
                continue
            y = self._theta(k)
            ts.append(t)
            th.append(y)
            us.append(U.copy())
            if check is not None:
                abort = check(t, y, np.zeros(3), U.copy())
                if abort is not None:
                    break
        s = Samples(np.array(ts), np.array(th).reshape(-1, 3), np.array(us).reshape(-1, 3),
                    abort)
        self.captured.append(s)
        return s

    def close(self) -> None:
        """Nothing to release."""


class JitterArm(FakeArm):
    """A FakeArm whose driver stamps with its own clock: ``k h + 0.3 h sin(k)`` (off the grid)."""

    def _stamp(self, k: int) -> float:
        return k * self.h + 0.3 * self.h * math.sin(k)

    def _theta(self, k: int) -> np.ndarray:
        r = self.schedule.sample(round(self._stamp(k) * NS_PER_S)).position
        return r + self.c * abs(math.log10(self.x[0] / self.kp_best))


# the shipped delay set (inside the default box)
X0 = [930.6891101039231, 5.036401089811594, 8.009244149439192, 64.68783079192522,
      0.9832434109685434, 0.8167782876912222, 952.9601742234885, 2.1649478803728863,
      1.7589926480073703, 7.519503489660232, 0.9095358512726486, 0.7134571096892068,
      457.5922604118893, 4.089840840810839, 0.42598516794117136, 8.816813784340772,
      0.9857985627725808, 0.964547864649685]
SHORT = EpisodeConfig(duration=0.2, lead=0.005, move=0.02, settle=0.01, knot_step=0.05)


def _run(tmp: Path, arm: FakeArm, search: SearchConfig, name: str = 'r.json',
         limits: Limits | None = None, **kw: Any) -> dict[str, Any]:
    return run_live(arm, build_space('fostfpid'), X0, SHORT, limits or Limits(), search,
                    tmp / name, log=lambda s: None, **kw)


@pytest.mark.parametrize('search', ['cma', 'bayes'])
def test_candidates_never_leave_the_box(search: str) -> None:
    """A step as wide as the box: every candidate's 18 gains still lie inside the user's box."""
    bounds = ['kp1=900:960', 'kd=1:10', 'mu=0.9:0.99', 'kupd2=1:2']
    space = build_space('fostfpid', [parse_bound(b) for b in bounds])
    s = make_search(space, X0, SearchConfig(search=search, sigma=1.0, order_sigma=1.0,
                                            seed=3), fail_value=1.0)
    rng = np.random.default_rng(0)
    names = param_names('fostfpid')
    lo = {'kp1': 900.0, 'kd': 1.0, 'mu': 0.9, 'kupd2': 1.0}
    hi = {'kp1': 960.0, 'kd': 10.0, 'mu': 0.99, 'kupd2': 2.0}
    outside = 0
    for i in range(60):
        w = s.ask()
        _, x = s.candidate(w)
        outside += int(np.any(np.abs(w) > 1.0))
        for j, n in enumerate(names):
            key = n if n in lo else n.rstrip('123') if n.rstrip('123') in lo else None
            if key is not None:
                assert lo[key] <= x[j] <= hi[key], (i, n, x[j])
            else:  # the tuner's default box
                from fost_study.tuning.space import DEFAULT_BOUNDS
                a, b = DEFAULT_BOUNDS[n.rstrip('123')]
                assert a <= x[j] <= b, (i, n, x[j])
        s.tell(w, float(rng.uniform(0.0, 1.0)) if i % 7 else None)
    assert outside > 0  # the searches did propose beyond one step: the box had to hold them


def test_an_abort_fires_at_the_limit_and_discards_the_candidate(tmp_path: Path) -> None:
    """Gains past kp_unsafe jump 1 rad 0.05 s in: aborted there, best gains set, never best."""
    arm = FakeArm(kp_best=X0[0], kp_unsafe=X0[0] * 1.0001, t_jump=0.05)
    cfg = SearchConfig(search='cma', episodes=12, seed=1, popsize=6)
    rec = _run(tmp_path, arm, cfg)
    eps = rec['episodes']
    aborted = [e for e in eps if e['abort'] is not None]
    unsafe = [e for e in eps if e['gains'][0] > X0[0] * 1.0001]
    assert aborted and [e['index'] for e in aborted] == [e['index'] for e in unsafe]
    for e in aborted:
        assert e['abort']['limit'] == 'error' and e['obf'] is None
        assert math.isclose(e['abort']['time'], 0.05, abs_tol=1e-9)  # the first sample past it
        assert e['abort']['value'] > 1.0 > Limits().max_error
        assert rec['best']['index'] != e['index']
    # the step shrinks by `shrink` at each abort (CMA's sigma, before its own adaptation acts
    # at the end of a generation of 6): the scale just after the first abort in a generation
    first = aborted[0]
    before = eps[first['index'] - 1]['scale']
    if (first['index'] - 1) % 6 != 0:  # not the first member of a new generation
        assert math.isclose(first['scale'], before * cfg.shrink, rel_tol=1e-12)
    # right after each aborted run of the loop, the next call set the best gains (safe policy)
    sets = [c for c in arm.calls if c[0] == 'set_gains']
    for e in aborted:
        i = next(j for j, c in enumerate(sets) if np.array_equal(c[1], e['gains']))
        best_then = min((p for p in eps[:e['index']] if p['obf'] is not None),
                        key=lambda p: p['obf'])
        assert np.array_equal(sets[i + 1][1], best_then['gains'])
    assert len(rec['aborts']) == len(aborted)


def test_a_killed_run_resumes_the_same_record(tmp_path: Path) -> None:
    """Interrupted mid-episode, then rerun: the record equals that of an uninterrupted run."""
    cfg = SearchConfig(search='bayes', episodes=8, seed=2)
    whole = _run(tmp_path, FakeArm(kp_best=X0[0] * 1.05), cfg, 'whole.json')
    with pytest.raises(KeyboardInterrupt):
        _run(tmp_path, FakeArm(kp_best=X0[0] * 1.05, interrupt_at=9), cfg, 'cut.json')
    cut = json.loads((tmp_path / 'cut.json').read_text())
    assert 0 < len(cut['episodes']) < len(whole['episodes'])
    resumed = _run(tmp_path, FakeArm(kp_best=X0[0] * 1.05), cfg, 'cut.json')
    for key in ('setup', 'episodes', 'best'):
        assert resumed[key] == whole[key], key
    assert json.loads((tmp_path / 'cut.json').read_text())['episodes'] == whole['episodes']


def test_a_record_of_another_setup_is_refused(tmp_path: Path) -> None:
    """The same record path with another search seed: RecordError, the record untouched."""
    _run(tmp_path, FakeArm(kp_best=X0[0]), SearchConfig(episodes=1, seed=0))
    before = (tmp_path / 'r.json').read_text()
    with pytest.raises(RecordError, match='seed|search'):
        _run(tmp_path, FakeArm(kp_best=X0[0]), SearchConfig(episodes=1, seed=1))
    assert (tmp_path / 'r.json').read_text() == before


def test_the_score_is_compute_metrics_of_the_arrays(tmp_path: Path) -> None:
    """Each recorded OBF equals compute_metrics on the captured arrays and the paper's sine."""
    arm = FakeArm(kp_best=X0[0] * 1.1)
    rec = _run(tmp_path, arm, SearchConfig(episodes=3, seed=4))
    episodes = [s for s in arm.captured if s.t.size == round(SHORT.duration / arm.h) + 1]
    assert len(episodes) == len(rec['episodes'])
    for s, e in zip(episodes, rec['episodes'], strict=True):
        t0 = s.t[1]
        r = reference(s.t[1:] - t0)  # A sin(omega t + phi): the knots' curve within 2e-9 rad
        m = compute_metrics(r, s.theta[1:], s.u[1:], arm.h, u_initial=s.u[0])
        # Hermite vs sine: |dr| <= A (omega dt)^4 / 384 per sample; IAE moves by at most
        # 0.999 * 3 joints * duration * that
        bound = 0.999 * 3 * SHORT.duration * (0.2 * math.pi * SHORT.knot_step) ** 4 / 384
        assert abs(e['obf'] - float(m.obf)) <= bound
        bias = 1e-2 * abs(math.log10(e['gains'][0] / (X0[0] * 1.1)))  # the closed form
        assert math.isclose(e['obf'], 0.999 * 3 * SHORT.duration * bias, rel_tol=1e-6,
                            abs_tol=bound)


def test_every_episode_has_a_bag_of_what_it_used(tmp_path: Path) -> None:
    """--bag: one MCAP bag per episode, read back with rosbags: samples, commands, entry, OBF."""
    from rosbags.highlevel import AnyReader

    arm = FakeArm(kp_best=X0[0] * 1.1)
    rec = _run(tmp_path, arm, SearchConfig(episodes=2, seed=4), bag=tmp_path / 'bags')
    episodes = [s for s in arm.captured if s.t.size == round(SHORT.duration / arm.h) + 1]
    assert sorted(p.name for p in (tmp_path / 'bags').iterdir()) == [
        'episode_0000', 'episode_0001', 'episode_0002']
    for s, e in zip(episodes, rec['episodes'], strict=True):
        got: dict[str, list] = {}
        with AnyReader([tmp_path / 'bags' / f'episode_{e["index"]:04d}']) as reader:
            for conn, stamp, raw in reader.messages():
                got.setdefault(conn.topic, []).append((stamp, reader.deserialize(raw,
                                                                                 conn.msgtype)))
        js = got['/joint_states']
        assert [t for t, _ in js] == [round(t * 1e9) for t in s.t]
        np.testing.assert_array_equal([m.position for _, m in js], s.theta)
        u = np.array([m.data for _, m in got['/fost_controller/commands']])
        np.testing.assert_array_equal(u, s.u)
        r = np.array([m.position for _, m in got['/tune_live/reference']])
        m = compute_metrics(r[1:], s.theta[1:], s.u[1:], arm.h, u_initial=s.u[0])
        assert math.isclose(float(m.obf), e['obf'], rel_tol=1e-9)
        entry = json.loads(got['/tune_live/episode'][0][1].data)
        assert entry == {k: v for k, v in e.items() if k != 'best_obf'}


def test_stamps_off_the_grid_are_scored_against_the_reference_at_their_stamps(
        tmp_path: Path) -> None:
    """A driver on its own clock: every episode scored, the OBF the closed form of its bias."""
    arm = JitterArm(kp_best=X0[0] * 1.1)
    rec = _run(tmp_path, arm, SearchConfig(episodes=3, seed=4))
    assert all(e['abort'] is None for e in rec['episodes'])
    for e in rec['episodes']:  # |r - theta| = bias at every sample, U constant
        bias = 1e-2 * abs(math.log10(e['gains'][0] / (X0[0] * 1.1)))
        assert math.isclose(e['obf'], 0.999 * 3 * SHORT.duration * bias, rel_tol=1e-6,
                            abs_tol=1e-15)


def test_dry_run_prints_the_plan_and_touches_nothing(tmp_path: Path,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    """tune_live --dry-run: exit 0, the plan names the limits and the box; no record written."""
    from fost_study.tune_live import main

    gains = Path(__file__).resolve().parents[2] / 'fost_controller' / 'config' / \
        'fostfpid_delay.yaml'
    code = main(['--dry-run', '--params-file', str(gains), '--record',
                 str(tmp_path / 'x.json'), '--bound', 'kp1=500:2000', '--search', 'bayes'])
    out = capsys.readouterr().out
    assert code == 0 and not (tmp_path / 'x.json').exists()
    assert 'bayes' in out and '0.1 rad' in out and 'kp1    [500, 2000]' in out


def test_bad_options_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """A negative limit, start gains outside the box, a file as --bag: exit 2, it named."""
    from fost_study.tune_live import main

    gains = Path(__file__).resolve().parents[2] / 'fost_controller' / 'config' / \
        'fostfpid_delay.yaml'
    assert main(['--dry-run', '--max-error', '-1']) == 2
    assert 'max_error' in capsys.readouterr().err
    assert main(['--dry-run', '--params-file', str(gains), '--bound', 'kp1=1:2']) == 2
    assert 'kp1' in capsys.readouterr().err
    (tmp_path / 'f').write_text('x')
    assert main(['--dry-run', '--bag', str(tmp_path / 'f')]) == 2
    assert "--bag" in capsys.readouterr().err and (tmp_path / 'f').read_text() == 'x'
    assert len(FIELDS) == 6  # the 18-vector's layout this file assumes


def test_gap_closed_is_the_share_of_the_start_to_reference_gap() -> None:
    """gap_closed: (OBF_0 - best of 0..n) / (OBF_0 - OBF_ref), aborted episodes skipped."""
    from fost_study.live_tuning.measure import gap_closed

    obfs = [0.05, 0.06, None, 0.04, 0.045, 0.03]
    rec = {'episodes': [{'obf': v} for v in obfs]}
    got = gap_closed(rec, 0.01, [0, 1, 2, 3, 5])
    want = {0: 0.0, 1: 0.0, 2: 0.0, 3: (0.05 - 0.04) / 0.04, 5: (0.05 - 0.03) / 0.04}
    assert got.keys() == want.keys()
    for n, v in want.items():
        assert math.isclose(got[n], v, rel_tol=1e-15, abs_tol=1e-15), n


def test_the_payload_urdf_changes_link3_mass_only(tmp_path: Path) -> None:
    """payload_urdf: link3's <mass> becomes m3, every other element is unchanged (ElementTree)."""
    import xml.etree.ElementTree as ET

    from fost_study.live_tuning.mismatch import payload_urdf

    src = Path(__file__).resolve().parents[2] / 'arm_sim' / 'urdf' / 'three_link_arm.urdf'
    out = payload_urdf(src, 0.125, tmp_path / 'arm.urdf')
    a, b = ET.parse(src).getroot(), ET.parse(out).getroot()
    masses = {ln.get('name'): float(ln.find('inertial/mass').get('value'))
              for ln in b.iter('link') if ln.find('inertial/mass') is not None}
    assert masses == {'link1': 0.1, 'link2': 0.1, 'link3': 0.125}
    for ln in a.iter('link'):
        m = ln.find('inertial/mass')
        if m is not None and ln.get('name') == 'link3':
            m.set('value', '0.125')
    assert ET.tostring(a) == ET.tostring(b)
