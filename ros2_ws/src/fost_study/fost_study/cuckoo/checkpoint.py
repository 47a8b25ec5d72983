"""Checkpoints of the cuckoo search: the full run state in one ``.npz``, bit-identical resume."""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fost_study.cuckoo.config import Bounds, CuckooSettings, FloatArray

__all__ = ['CheckpointMismatchError', 'State', 'load_state', 'save_state']

_CHECKPOINT_FORMAT = 'fost-cuckoo-checkpoint'
_CHECKPOINT_VERSION = 1


class CheckpointMismatchError(ValueError):
    """A checkpoint's settings or bounds differ from those of the run trying to resume it."""



@dataclass
class State:
    """Mutable state of a run: population, costs, best, counters and the generator."""

    nests: FloatArray
    fitness: FloatArray
    best_x: FloatArray
    best_f: float
    iteration: int
    history: list[float]
    n_evaluations: int
    elapsed_s: float
    rng: np.random.Generator



def save_state(st: State, path: Path, settings: CuckooSettings, bounds: Bounds) -> None:
    """Write the full search state to ``path`` atomically (temporary file + ``os.replace``)."""
    meta = {
        'format': _CHECKPOINT_FORMAT,
        'version': _CHECKPOINT_VERSION,
        'iteration': st.iteration,
        'n_evaluations': st.n_evaluations,
        'elapsed_s': st.elapsed_s,
        'rng_state': st.rng.bit_generator.state,
        'settings': settings.to_dict(),
        'bounds': bounds.to_dict(),
    }
    tmp = path.with_name(path.name + '.tmp')
    with open(tmp, 'wb') as fh:
        np.savez(
            fh,
            nests=st.nests,
            fitness=st.fitness,
            best_x=st.best_x,
            best_f=np.array(st.best_f),
            history=np.asarray(st.history, dtype=np.float64),
            meta=np.array(json.dumps(meta)),
        )
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)



def load_state(path: Path, settings: CuckooSettings, bounds: Bounds) -> State:
    """Read a checkpoint; its settings and bounds must equal ``settings`` and ``bounds``."""
    if not path.is_file():
        raise FileNotFoundError(f'cannot resume: checkpoint {str(path)!r} does not exist')
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
        meta = json.loads(str(data['meta']))
    except Exception as exc:  # any parse failure means "not a checkpoint"
        raise ValueError(f'{str(path)!r} is not a readable cuckoo checkpoint: {exc}') from exc
    if meta.get('format') != _CHECKPOINT_FORMAT or meta.get('version') != _CHECKPOINT_VERSION:
        raise ValueError(
            f'{str(path)!r} is not a cuckoo checkpoint of format {_CHECKPOINT_FORMAT} '
            f'v{_CHECKPOINT_VERSION}'
        )
    problems = []
    saved_settings = CuckooSettings.from_dict(meta['settings'])
    if saved_settings != settings:
        diff = [
            f'{f.name}: checkpoint {getattr(saved_settings, f.name)!r} != '
            f'run {getattr(settings, f.name)!r}'
            for f in dataclasses.fields(CuckooSettings)
            if getattr(saved_settings, f.name) != getattr(settings, f.name)
        ]
        problems.append('settings differ (' + '; '.join(diff) + ')')
    saved_bounds = Bounds.from_dict(meta['bounds'])
    if saved_bounds != bounds:
        problems.append(
            f'bounds differ (checkpoint {saved_bounds.as_dict()} != run '
            f'{bounds.as_dict()})'
        )
    if problems:
        raise CheckpointMismatchError(
            f'cannot resume from {str(path)!r}: ' + '; '.join(problems)
        )
    rng = np.random.Generator(np.random.PCG64())
    rng.bit_generator.state = meta['rng_state']
    return State(
        nests=np.array(data['nests'], dtype=np.float64),
        fitness=np.array(data['fitness'], dtype=np.float64),
        best_x=np.array(data['best_x'], dtype=np.float64),
        best_f=float(data['best_f']),
        iteration=int(meta['iteration']),
        history=[float(h) for h in data['history']],
        n_evaluations=int(meta['n_evaluations']),
        elapsed_s=float(meta['elapsed_s']),
        rng=rng,
    )

# ---------------------------------------------------------------- driver
