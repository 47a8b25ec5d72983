"""What live tuning needs of an arm: the :class:`Arm` protocol and the samples it returns.

An arm runs a controller with live gains; its clock is the stamps of its joint states (s).
A backend gives the tuner: the newest state's time and position, setting the 18 gains, a
trajectory message started at a stamp, and the run of the loop up to a time, during which every
sample is checked by a callback that may abort at once. Two implementations:
:class:`fost_study.live_tuning.ros_arm.RosArm` (a running controller node through its parameter
services and topics: a real arm, the MuJoCo driver, the lockstep or realtime graph) and
:class:`fost_study.live_tuning.direct_arm.DirectArm` (the driver's and the controller's cores
stepped in this process, for the measurement).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np
from numpy.typing import NDArray

from fost_study.live_tuning.plan import Knots
from fost_study.live_tuning.safety import Abort

__all__ = ['Arm', 'Check', 'Samples']

#: ``check(t, theta, thetadot, u) -> Abort | None`` for one sample at stamp ``t`` (s).
Check = Callable[[float, NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]],
                 'Abort | None']


@dataclass(frozen=True)
class Samples:
    """The samples of a stretch of the loop, in stamp order.

    ``t`` (n,) stamps (s of the arm's clock); ``theta`` (n, 3) joint positions (rad);
    ``u`` (n, 3) the command that answered each state (N·m); ``abort`` what stopped the stretch
    early (None: it ran to its end).
    """

    t: NDArray[np.float64]
    theta: NDArray[np.float64]
    u: NDArray[np.float64]
    abort: Abort | None


class Arm(Protocol):
    """A running arm with a live-gain controller (see the module notes)."""

    h: float

    def now(self) -> float:
        """Stamp (s) of the newest state answered by the controller."""

    def position(self) -> NDArray[np.float64]:
        """Joint positions (rad) of that state."""

    def set_gains(self, x18: Sequence[float]) -> None:
        """Set the 18 gains (``kp1, kd1, kupd1, kupi1, mu1, lam1, kp2, ...``) at once."""

    def send(self, knots: Knots, t0: float, immediate: bool = False) -> None:
        """Send the trajectory ``knots`` started at stamp ``t0`` (s).

        ``immediate`` (the safe policy's hold): the arm may start it on reception instead, so
        that a message that comes late is not refused as past.
        """

    def run(self, t_from: float, t_end: float, check: Check | None) -> Samples:
        """Run the loop until the state stamped ``t_end`` (s) was answered.

        Returns the samples stamped in ``[t_from, t_end)``, each first given to ``check``; the
        first :class:`Abort` it returns ends the run at once (in the samples' ``abort``).
        """

    def close(self) -> None:
        """Release the arm (the controller keeps the gains it has)."""
