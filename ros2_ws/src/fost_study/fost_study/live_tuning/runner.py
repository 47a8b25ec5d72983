"""The live tuning loop: episode by episode on an :class:`~.backend.Arm`, recorded, resumable.

Per episode ``i`` (0 = the start gains, then ``SearchConfig.episodes`` candidates):

1. the search proposes a candidate (clipped into the box) and its 18 gains are set at once;
2. the tuning trajectory (:func:`.plan.tuning_knots`) is sent started at ``t0 = now + lead``
   (on the stamp grid) and the loop runs to ``t0 + duration``; every sample is checked by a
   :class:`.safety.SafetyMonitor`: a crossed limit aborts the episode at that sample, then the
   **safe policy** runs at once: the best gains so far are set again and the arm holds where it
   is; the candidate is discarded (told the search's ``fail_value``, never the best) and the
   search's step shrinks;
3. a complete episode is scored by :func:`.scoring.score` (``compute_metrics`` on the
   reference, ``/joint_states`` positions and the commands of the samples stamped
   ``t0 ... t0 + duration - h``); a driver that stamps with its own clock (wall time, off the
   grid ``t0 + k h``) is scored on the samples of the window, each weighted the window's
   length over their number (about ``h``), against the reference at its stamp (the
   controller's with ``reference_time`` stamp); more than ``max(2, n / 200)`` samples missing
   or surplus discards the episode;
4. the episode is appended to the record, which is written atomically
   (:func:`.record.write_record`);
5. with the best gains the arm returns to the trajectory's start (a move the controller starts
   from its reference, then ``settle`` s held).

Resuming (the same ``record`` path and setup): the recorded episodes are replayed into the
search (each proposal must equal the recorded one) and the run continues with the next.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from fost_controller.core.trajectory import NS_PER_S, ReferenceSchedule, TrajectoryPoints
from numpy.typing import NDArray

from fost_study.live_tuning.backend import Arm, Samples
from fost_study.live_tuning.config import EpisodeConfig, Limits, SearchConfig
from fost_study.live_tuning.plan import Knots, move_knots, tuning_knots
from fost_study.live_tuning.record import load_record, new_record, write_record
from fost_study.live_tuning.safety import Abort, SafetyMonitor
from fost_study.live_tuning.scoring import score
from fost_study.live_tuning.search import make_search
from fost_study.tuning.space import SearchSpace

__all__ = ['FAIL_FACTOR', 'LiveError', 'episodes_on', 'run_live']

#: An aborted candidate is told ``FAIL_FACTOR`` times the start gains' OBF.
FAIL_FACTOR = 10.0


class LiveError(RuntimeError):
    """The run cannot go on safely.

    The start gains crossed a limit, the return to the start failed, or a resumed record does
    not replay.
    """


def _after(now: float, lead: float, h: float) -> float:
    """Return ``now + ceil(lead / h) h``: ``lead`` s after ``now``, on the arm's grid."""
    return now + math.ceil(lead / h - 1e-9) * h


class _Episodes:
    """Plays episodes and returns to the start on one arm.

    A copy of the controller's reference schedule (:class:`ReferenceSchedule`, fed the same
    messages at the same stamps) gives the reference of every sample, also of the moves the
    controller starts from its own reference.
    """

    def __init__(self, arm: Arm, episode: EpisodeConfig, limits: Limits,
                 log: Callable[[str], None]) -> None:
        self.arm, self.cfg, self.limits, self.log = arm, episode, limits, log
        self.h = float(arm.h)
        self.knots = tuning_knots(episode)
        self.n = round(episode.duration / self.h)
        self.ref = self.knots.reference(np.arange(self.n) * self.h)
        self.start = self.knots.positions[0]
        self.mirror = ReferenceSchedule(3)
        #: Keep :attr:`last`: the last episode's samples and the reference at each (the bag).
        self.keep_last = False
        self.last: tuple[Samples, NDArray[np.float64]] | None = None

    def _send(self, knots: Knots, t0: float, immediate: bool = False) -> None:
        """Send ``knots`` started at ``t0`` (after the newest state) to the arm and the copy."""
        now = self.arm.now()
        self.mirror.accept(TrajectoryPoints(knots.times, knots.positions, knots.velocities),
                           round(t0 * NS_PER_S), round(now * NS_PER_S) + 1)
        self.arm.send(knots, t0, immediate)

    def _reference(self, t: float) -> NDArray[np.float64]:
        p = self.mirror.sample(round(t * NS_PER_S))
        return self.start if p is None else p.position

    def _references(self, t: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the controller's reference at each stamp of ``t`` (rows of 3)."""
        return np.array([self._reference(v) for v in t]).reshape(-1, 3)

    def play(self, x18: NDArray[np.float64], best: NDArray[np.float64]) -> dict[str, Any]:
        """Run one episode with ``x18``; on an abort, the safe policy with ``best``."""
        arm, h = self.arm, self.h
        arm.set_gains(x18)
        t0 = _after(arm.now(), self.cfg.lead, h)
        self._send(self.knots, t0)
        mon = SafetyMonitor(self.limits, h)

        def check(t: float, y: NDArray[np.float64], yd: NDArray[np.float64],
                  u: NDArray[np.float64]) -> Abort | None:
            k = round((t - t0) / h)  # a driver on wall time stamps off the grid: nearest step
            if not 0 <= k < self.n:
                return None
            return mon.check(k * h, self.ref[k], y, yd, u)

        s = arm.run(t0 - h, t0 + self.n * h, check)
        refs = self._references(s.t) if self.keep_last else None
        self.last = None if refs is None else (s, refs)
        if s.abort is not None:
            # the safe policy: the best gains, then hold where the arm is (from the next
            # stamps on: it replaces the candidate's trajectory), for ``lead`` s
            arm.set_gains(best)
            t_hold = _after(arm.now(), 2 * h, h)
            self._send(Knots(np.zeros(1), arm.position()[None, :], np.zeros((1, 3))), t_hold,
                       immediate=True)
            arm.run(t_hold, t_hold + self.cfg.lead, None)
            return {'abort': s.abort.to_dict(), 'obf': None, 'iae': None, 'iacco': None}
        k = np.round((s.t - t0) / h).astype(int)
        if np.all(np.abs(s.t - (t0 + k * h)) < 1e-9):  # stamps on the grid t0 + k h
            if k.size != self.n + 1 or np.any(k != np.arange(-1, self.n)):
                return _lost(self.n + 1 - k.size, 0)
            m = score(self.ref, s.theta[1:], s.u[1:], h, s.u[0])
        else:  # a driver stamping with its own clock (wall time): samples in the window
            inside = np.flatnonzero((k >= 0) & (k < self.n))
            before = np.flatnonzero(k < 0)
            tol = max(2, self.n // 200)
            if inside.size == 0 or abs(inside.size - self.n) > tol:
                return _lost(self.n - inside.size, tol)
            # the command before the first sample (none stamped early enough: its own)
            u_before = s.u[before[-1]] if before.size else s.u[inside[0]]
            r = refs[inside] if refs is not None else self._references(s.t[inside])
            # the window's length shared by the samples in it (each ~h)
            m = score(r, s.theta[inside], s.u[inside], self.n * h / inside.size, u_before)
        return {'abort': None, 'obf': float(m.obf), 'iae': float(m.iae_total),
                'iacco': float(m.iacco_total)}

    def home(self, best: NDArray[np.float64], first: bool = False) -> None:
        """With the gains ``best`` move to the trajectory's start and hold it ``settle`` s.

        ``first``: from the arm's position at rest (the controller's reference is unknown);
        else from the controller's reference at the move's start (a smooth move).
        """
        arm, h = self.arm, self.h
        arm.set_gains(best)
        t0 = _after(arm.now(), self.cfg.lead, h)
        move = (move_knots(arm.position(), self.start, self.cfg.move) if first else
                Knots(np.array([self.cfg.move]), self.start[None, :], np.zeros((1, 3))))
        self._send(move, t0)
        mon = SafetyMonitor(self.limits, h)

        def check(t: float, y: NDArray[np.float64], yd: NDArray[np.float64],
                  u: NDArray[np.float64]) -> Abort | None:
            return mon.check(t - t0, self._reference(t), y, yd, u)

        s: Samples = arm.run(t0, t0 + self.cfg.move + self.cfg.settle, check)
        if s.abort is not None:
            raise LiveError(f'the return to the start with the best gains crossed a limit '
                            f'({s.abort.to_dict()}); the arm holds the move with them')


def _lost(missing: int, bound: int) -> dict[str, Any]:
    """Return the result of an episode discarded for missing (surplus: negative) samples."""
    return {'abort': {'limit': 'samples', 'time': None, 'value': float(missing),
                      'bound': float(bound)}, 'obf': None, 'iae': None, 'iacco': None}


def episodes_on(arm: Arm, episode: EpisodeConfig, limits: Limits,
                x18: Sequence[float], repeat: int = 1) -> dict[str, Any]:
    """Score ``repeat`` episodes of the gains ``x18``, each after a return to the start.

    Returns the first episode's result, with ``obf_repeats`` the OBF of every one (None:
    aborted). No search, no record.
    """
    play = _Episodes(arm, episode, limits, lambda s: None)
    x = np.asarray(x18, dtype=float)
    play.home(x, first=True)
    results = []
    for i in range(repeat):
        if i:
            play.home(x)
        results.append(play.play(x, x))
    return {**results[0], 'obf_repeats': [r['obf'] for r in results]}


def _setup(space: SearchSpace, x18: Sequence[float], episode: EpisodeConfig, limits: Limits,
           search: SearchConfig, arm_info: dict[str, Any]) -> dict[str, Any]:
    return {'controller': space.controller, 'start_gains': [float(v) for v in x18],
            'box': space.to_dict(), 'search': search.to_dict(), 'limits': limits.to_dict(),
            'episode': episode.to_dict(), 'arm': arm_info}


def run_live(arm: Arm, space: SearchSpace, x18: Sequence[float], episode: EpisodeConfig,
             limits: Limits, search: SearchConfig, record_path: Path,
             arm_info: dict[str, Any] | None = None,
             log: Callable[[str], None] = print,
             stop_after: int | None = None, bag: Path | None = None) -> dict[str, Any]:
    """Tune ``arm`` live from the gains ``x18`` (see the module notes); return the record.

    ``stop_after``: play at most this many episodes in this call (tests: a run cut short).
    ``bag``: a directory that gets one bag per episode (:mod:`.bag`).
    """
    x_start = np.asarray(x18, dtype=float)
    space.coordinates(x_start)  # the start must lie in the box
    setup = _setup(space, x_start, episode, limits, search, arm_info or {})
    rec = load_record(record_path, setup) if record_path.exists() else new_record(setup)
    eps = rec['episodes']
    if eps:
        log(f'[tune_live] resuming {record_path}: {len(eps)} episodes recorded')
    play = _Episodes(arm, episode, limits, log)
    bags = None
    if bag is not None:
        from fost_study.live_tuning.bag import EpisodeBags

        bags = EpisodeBags(bag, getattr(arm, 'joints', ('joint1', 'joint2', 'joint3')))
        play.keep_last = True

    def keep(entry: dict[str, Any]) -> None:
        if bags is not None and play.last is not None:
            bags.write(entry['index'], play.last[0], play.last[1], entry)

    best_x = np.array(rec['best']['gains']) if rec['best'] else x_start
    best_obf = rec['best']['obf'] if rec['best'] else math.inf
    played = 0

    def add(entry: dict[str, Any], wall: float) -> None:
        nonlocal best_x, best_obf
        if entry['obf'] is not None and entry['obf'] < best_obf:
            best_obf, best_x = entry['obf'], np.array(entry['gains'])
            rec['best'] = {'index': entry['index'], 'obf': best_obf, 'gains': entry['gains']}
        entry['best_obf'] = best_obf
        eps.append(entry)
        rec['timing'].append(wall)
        write_record(record_path, rec)

    play.home(best_x, first=True)
    if not eps:
        w0 = time.perf_counter()
        res = play.play(x_start, x_start)
        if res['abort'] is not None:
            rec['episodes'].append({'index': 0, 'w': None, 'gains': x_start.tolist(), **res,
                                    'scale': 1.0, 'best_obf': None})
            keep(rec['episodes'][-1])
            write_record(record_path, rec)
            raise LiveError(f'the start gains crossed a limit ({res["abort"]}): tune offline '
                            'first or loosen the limits')
        first = {'index': 0, 'w': None, 'gains': x_start.tolist(), **res, 'scale': 1.0}
        keep(first)
        add(first, time.perf_counter() - w0)
        log(f'[tune_live] episode 0 (start gains): OBF {res["obf"]:.6g}')
        played += 1
        play.home(best_x)
    obf0 = eps[0]['obf']
    s = make_search(space, x_start, search, FAIL_FACTOR * obf0)
    for e in eps[1:]:  # replay into the search
        w = s.ask()
        if not np.array_equal(w, np.array(e['w'])):
            raise LiveError(f'{record_path}: episode {e["index"]} does not replay (another '
                            'search library version?); start a new record')
        s.tell(w, e['obf'])
    while len(eps) <= search.episodes and (stop_after is None or played < stop_after):
        i = len(eps)
        w = s.ask()
        _, x = s.candidate(w)
        w0 = time.perf_counter()
        res = play.play(x, best_x)
        s.tell(w, res['obf'])
        entry = {'index': i, 'w': w.tolist(), 'gains': x.tolist(), **res, 'scale': s.scale()}
        if res['abort'] is not None:
            a = res['abort']
            log(f'[tune_live] episode {i}/{search.episodes}: ABORTED ({a["limit"]} '
                f'{a["value"]} > {a["bound"]} at {a["time"]} s): best gains set, holding; '
                f'candidate discarded, step x{s.scale():.3g}')
            rec.setdefault('aborts', []).append({'index': i, **a})
        keep(entry)
        play.home(best_x)
        add(entry, time.perf_counter() - w0)
        if res['abort'] is None:
            log(f'[tune_live] episode {i}/{search.episodes}: OBF {res["obf"]:.6g} '
                f'(best {best_obf:.6g}, gap to start {best_obf / obf0 - 1:+.1%})')
        played += 1
    return rec
