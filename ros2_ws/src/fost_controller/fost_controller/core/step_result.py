"""The signals of one controller step: a read-only view of the (8, N) output rows.

Rows (:data:`STEP_FIELDS`, eqs. 20-41): ``e = r - y`` (rad), ``de = D^mu e`` (rad/s^mu),
``E = sat(kp e)``, ``DE = sat(kd de)``, ``U = FLC_I(E, DE)``, ``alpha = FLC_II(E, DE)``, the
integral ``I^lam`` and the unsaturated torque ``u`` (N·m).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

__all__ = ['STEP_FIELDS', 'StepResult']

#: Names of the rows of the step output, in order (see :class:`StepResult`).
STEP_FIELDS = ('e', 'de', 'E', 'DE', 'U', 'alpha', 'integral', 'u')


class StepResult:
    """Signals of one step, each of shape (N,): e, de, E, DE, U, alpha, integral, u.

    A thin read-only view of an (8, N) array (:attr:`array`, rows :data:`STEP_FIELDS`). Unless
    the step was taken with ``copy=False`` it owns its data; with ``copy=False`` it views the
    controller's output buffer, which the next step overwrites.
    """

    __slots__ = ('_data',)

    def __init__(self, data: NDArray[np.float64]) -> None:
        self._data = data

    @property
    def array(self) -> NDArray[np.float64]:
        """The (8, N) data, rows in :data:`STEP_FIELDS` order."""
        return self._data

    @property
    def e(self) -> NDArray[np.float64]:
        """Tracking error ``r - y`` (rad)."""
        return self._data[0]

    @property
    def de(self) -> NDArray[np.float64]:
        """GL derivative ``D^mu e`` (rad/s^mu)."""
        return self._data[1]

    @property
    def E(self) -> NDArray[np.float64]:  # noqa: N802 - the paper's symbol
        """Saturated fuzzy input ``sat(kp e)``."""
        return self._data[2]

    @property
    def DE(self) -> NDArray[np.float64]:  # noqa: N802 - the paper's symbol
        """Saturated fuzzy input ``sat(kd de)``."""
        return self._data[3]

    @property
    def U(self) -> NDArray[np.float64]:  # noqa: N802 - the paper's symbol
        """Layer-I output in [-1, 1]."""
        return self._data[4]

    @property
    def alpha(self) -> NDArray[np.float64]:
        """Layer-II output in [0, 1] (1 for FOFPID)."""
        return self._data[5]

    @property
    def integral(self) -> NDArray[np.float64]:
        """GL integral ``I^lam[U]`` (``I^lam[alpha U]`` with ``alpha_integral = 'inside'``)."""
        return self._data[6]

    @property
    def u(self) -> NDArray[np.float64]:
        """Unsaturated torque (N·m): ``alpha (kupd U + kupi I)``, or ``alpha kupd U + kupi I``."""
        return self._data[7]

    def as_dict(self) -> dict[str, NDArray[np.float64]]:
        """``{field: array (N,)}`` for the fields of :data:`STEP_FIELDS`."""
        return {name: self._data[k] for k, name in enumerate(STEP_FIELDS)}

    def __repr__(self) -> str:
        inner = ', '.join(f'{k}={v!r}' for k, v in self.as_dict().items())
        return f'StepResult({inner})'
