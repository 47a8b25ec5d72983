"""The live tuning record: one JSON file, rewritten atomically after every episode.

``{"format": "fost_live_tuning/1", "setup": {...}, "episodes": [...], "best": {...},
"timing": [...]}``. ``setup`` is everything that decides the run (controller, start gains,
box, search, limits, episode timing, the arm's description); a resumed run must present the
same setup. Each episode: ``index`` (0 = the start gains, then the candidates 1, 2, ...),
``w`` (step units; null for the start), ``gains`` (the 18 gains set), ``obf``, ``iae``,
``iacco`` (null when aborted), ``abort`` (null or ``{limit, time, value, bound}``), ``scale``
(the search's step after the episode) and ``best_obf`` (the best so far). ``timing`` holds the
wall seconds of each episode apart from the rest, so two runs of a deterministic arm write
equal records but for it. Non-finite numbers are written as null.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

__all__ = ['FORMAT', 'RecordError', 'load_record', 'new_record', 'write_record']

FORMAT = 'fost_live_tuning/1'


class RecordError(ValueError):
    """A record that cannot be resumed (another format or another setup)."""


def new_record(setup: dict[str, Any]) -> dict[str, Any]:
    """Return an empty record of ``setup``."""
    return {'format': FORMAT, 'setup': setup, 'episodes': [], 'best': None, 'timing': []}


def write_record(path: Path, record: dict[str, Any]) -> None:
    """Write ``record`` to ``path`` atomically (a temporary file renamed over it)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + '.tmp')
    with tmp.open('w', encoding='utf8') as f:
        f.write(json.dumps(record, indent=1, allow_nan=False) + '\n')
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def load_record(path: Path, setup: dict[str, Any]) -> dict[str, Any]:
    """Read the record at ``path`` to resume it; RecordError if its setup differs."""
    try:
        rec = json.loads(path.read_text(encoding='utf8'))
    except (OSError, json.JSONDecodeError) as exc:
        raise RecordError(f'{path}: not a readable record ({exc})') from None
    if rec.get('format') != FORMAT:
        raise RecordError(f'{path}: format {rec.get("format")!r} is not {FORMAT!r}')
    old = json.loads(json.dumps(rec.get('setup')))
    new = json.loads(json.dumps(setup, allow_nan=False))
    if old != new:
        diff = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
        raise RecordError(f'{path}: recorded with another setup (differs in {diff}); use '
                          'another --record path or the same options')
    return rec
