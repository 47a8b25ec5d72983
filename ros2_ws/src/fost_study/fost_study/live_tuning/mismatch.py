"""The mismatched arm of the sim-to-real measurement: a URDF variant and the driver options.

The nominal arm (arm_sim's ``three_link_arm.urdf``: point masses of 0.1 kg at the link tips)
with a payload on link 3 (its ``<mass>`` set to ``m3``, e.g. 0.125 kg), Coulomb friction on
every joint (the driver's ``joint_friction``, N·m) and a command delay of whole cycles (the
driver's ``command_delay``). The variant is written at run time next to the caller's files.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

__all__ = ['Mismatch', 'payload_urdf']

_LINK3 = re.compile(r'(<link name="link3">.*?<mass value=")([^"]+)(")', re.S)


def payload_urdf(source: Path, m3: float, out: Path) -> Path:
    """Write ``source`` with link 3's mass set to ``m3`` (kg, finite > 0) to ``out``."""
    if not (math.isfinite(m3) and m3 > 0.0):
        raise ValueError(f'm3 = {m3!r} must be finite > 0 (kg)')
    text = source.read_text(encoding='utf8')
    new, n = _LINK3.subn(lambda m: f'{m.group(1)}{m3!r}{m.group(3)}', text, count=1)
    if n != 1:
        raise ValueError(f'{source}: no <mass> of link3 found')
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(new, encoding='utf8')
    return out


@dataclass(frozen=True)
class Mismatch:
    """The arm's differences from the nominal model.

    ``m3`` (kg, > 0), ``friction`` (N·m per joint, >= 0), ``command_delay`` (cycles, >= 0).
    """

    m3: float = 0.125
    friction: tuple[float, float, float] = (0.3, 0.3, 0.3)
    command_delay: int = 1

    def __post_init__(self) -> None:
        if not (math.isfinite(self.m3) and self.m3 > 0.0):
            raise ValueError(f'm3 = {self.m3!r} must be finite > 0 (kg)')
        if len(self.friction) != 3 or not all(math.isfinite(f) and f >= 0.0
                                               for f in self.friction):
            raise ValueError(f'friction = {self.friction!r} must be 3 values >= 0 (N*m)')
        if isinstance(self.command_delay, bool) or not isinstance(self.command_delay, int) \
                or not 0 <= self.command_delay <= 100:
            raise ValueError(f'command_delay = {self.command_delay!r} must be an integer in '
                             '[0, 100] (cycles)')

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready values."""
        d = asdict(self)
        d['friction'] = list(self.friction)
        return d
