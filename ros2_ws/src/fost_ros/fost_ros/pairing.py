"""Stamp sequencing of streams: pairing two streams by stamp, and stamp -> step ``k``.

:class:`StampPairer` joins measurement and reference by identical stamp;
:class:`StepSequencer` maps a stamp to step ``k`` for a streaming stage and classifies repeats,
gaps and out-of-order stamps (``docs/design.md``, "Lockstep").
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

from fost_ros.stamps import NS_PER_S, step_ns
from fost_ros.validation import Rejected


class StampPairer[A, B]:
    """Join two streams by identical stamp (integer ns); bounded, oldest dropped first.

    ``add_a``/``add_b`` return the matched pair ``(a, b)`` as soon as both halves of a stamp
    have arrived, else None. Entries older than a matched stamp are discarded (counted in
    :attr:`dropped`), so a lost message never blocks later ones.
    """

    def __init__(self, capacity: int = 64,
                 on_drop: Callable[[int, str], None] | None = None) -> None:
        if capacity < 1:
            raise ValueError(f'capacity must be >= 1, got {capacity}')
        self._a: OrderedDict[int, A] = OrderedDict()
        self._b: OrderedDict[int, B] = OrderedDict()
        self._cap = capacity
        self._on_drop = on_drop
        self.dropped = 0

    def _prune(self, store: OrderedDict[int, Any], upto: int, which: str) -> None:
        while store:
            ns = next(iter(store))
            if ns >= upto:
                break
            store.popitem(last=False)
            self.dropped += 1
            if self._on_drop is not None:
                self._on_drop(ns, which)

    def _bound(self, store: OrderedDict[int, Any], which: str) -> None:
        while len(store) > self._cap:
            ns, _ = store.popitem(last=False)
            self.dropped += 1
            if self._on_drop is not None:
                self._on_drop(ns, which)

    def add_a(self, ns: int, item: A) -> tuple[A, B] | None:
        """Offer the first stream's item with stamp ``ns``."""
        other = self._b.pop(ns, None)
        if other is None:
            self._a[ns] = item
            self._bound(self._a, 'a')
            return None
        self._prune(self._a, ns, 'a')
        self._prune(self._b, ns, 'b')
        return item, other

    def add_b(self, ns: int, item: B) -> tuple[A, B] | None:
        """Offer the second stream's item with stamp ``ns``."""
        other = self._a.pop(ns, None)
        if other is None:
            self._b[ns] = item
            self._bound(self._b, 'b')
            return None
        self._prune(self._a, ns, 'a')
        self._prune(self._b, ns, 'b')
        return other, item

    def clear(self) -> None:
        """Forget everything waiting."""
        self._a.clear()
        self._b.clear()


class StepSequencer:
    """Map the stamps of a stream to steps ``k = t / h`` that must come in order 0, 1, 2, ...

    For the streaming stages (output disturbance, sensor noise), whose value at step ``k``
    depends on the steps before it. :meth:`classify` says what to do with a stamp:

    * ``('new', k, skipped)``: the next step (``skipped`` > 0 when a gap of at most
      ``max_gap`` steps was jumped: the caller advances its generator through them);
    * ``('repeat', k, 0)``: the last step again (the plant's start-up re-publish): re-send;
    * raises :class:`Rejected` for a stamp off the ``h`` grid, going backwards, or jumping
      ahead by more than ``max_gap`` steps.

    The first stamp must be step 0 (or within ``max_gap`` of it).
    """

    def __init__(self, h: float, max_gap: int = 0) -> None:
        if not (isinstance(h, (int, float)) and math.isfinite(h) and h * NS_PER_S >= 1.0):
            raise ValueError(f'h = {h!r} s must be finite and at least 1 ns')
        if isinstance(max_gap, bool) or not isinstance(max_gap, int) or max_gap < 0:
            raise ValueError(f'max_gap = {max_gap!r} must be an integer >= 0')
        self.h = float(h)
        self.max_gap = max_gap
        self.last_k: int | None = None

    def step_of(self, ns: int) -> int:
        """Return ``k`` with ``step_ns(k, h) == ns``, else raise :class:`Rejected`."""
        k = round(ns / (self.h * NS_PER_S))
        if step_ns(k, self.h) != ns:
            raise Rejected('rejected_offgrid',
                           f'stamp {ns} ns is not on the grid k * h, h = {self.h:g} s')
        return k

    def reset(self) -> None:
        """Forget the last step: the next stamp must be step 0 again."""
        self.last_k = None

    def classify(self, ns: int) -> tuple[str, int, int]:
        """Classify stamp ``ns`` (see the class docstring) and advance on ``'new'``."""
        k = self.step_of(ns)
        last = self.last_k
        expected = 0 if last is None else last + 1
        if last is not None and k == last:
            return 'repeat', k, 0
        if k < expected:
            raise Rejected('rejected_out_of_order',
                           f'step {k} (stamp {ns} ns) is older than the last processed step '
                           f'{last}')
        gap = k - expected
        if gap > self.max_gap:
            raise Rejected('rejected_gap',
                           f'step {k} (stamp {ns} ns) jumps {gap} steps ahead of the expected '
                           f'step {expected} (max_gap = {self.max_gap}); the stream lost '
                           'messages or restarted')
        self.last_k = k
        return 'new', k, gap
