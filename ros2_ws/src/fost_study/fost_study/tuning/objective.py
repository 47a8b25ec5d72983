"""Objectives of ``scripts/tune`` on the cuckoo search's box (picklable, batched).

:class:`SpaceObjective` maps a CSA population (log10 gains) to the simulator's natural-unit
18-vectors and returns the objective of :func:`fost_study.simulator.make_objective` (the
paper's OBF, eqs. 46-47).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from fost_study.tuning.space import SearchSpace, expand_population

__all__ = ['SpaceObjective', 'make_space_objective']


@dataclass(frozen=True)
class SpaceObjective:
    """Picklable objective on the CSA box: ``Z (P, d) -> inner(X (P, 18))``.

    ``X[:, columns[i]] = 10**Z[:, i]`` where ``log_mask[i]``, else ``Z[:, i]``; the other
    entries of X are ``base`` (IOSTFPID's fixed orders). Log values are clipped into the
    natural-unit bounds, so rounding of ``10**log10(b)`` never leaves them.
    """

    inner: Any
    columns: tuple[int, ...]
    log_mask: tuple[bool, ...]
    base: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @staticmethod
    def expand(Z: np.ndarray, columns: Sequence[int], log_mask: Sequence[bool],
               base: Sequence[float]) -> np.ndarray:
        """Return the (P, 18) natural-unit matrix of a (P, d) CSA population."""
        return expand_population(Z, columns, log_mask, base)

    def __call__(self, Z: np.ndarray) -> np.ndarray:
        """OBF of every row of ``Z``."""
        X = self.expand(Z, self.columns, self.log_mask, self.base)
        cols = list(self.columns)
        X[:, cols] = np.clip(X[:, cols], self.lower, self.upper)
        return self.inner(X)


def make_space_objective(space: SearchSpace, inner: Any) -> SpaceObjective:
    """Wrap the simulator's objective ``inner`` for the CSA box of ``space``."""
    cols, logs, base = space.transform()
    lo = tuple(space.bounds[n][0] for n in space.searched)
    hi = tuple(space.bounds[n][1] for n in space.searched)
    return SpaceObjective(inner, cols, logs, base, lo, hi)
