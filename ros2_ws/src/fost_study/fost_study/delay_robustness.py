"""OBF against loop delay for every controller and gain set (``scripts/delay_robustness``).

For each controller, each named gain set (``paper``: ``config/<controller>.yaml``, tuned on
the delay-free loop; ``delay``: ``config/<controller>_delay.yaml``, tuned on
``--objective delay``) and each delay ``d`` of the loop-delay study (0, 1, 2, 5 steps: the
plant applies each torque ``d`` steps late), the tracking OBF of the gains and of
:data:`ENSEMBLE` - 1 copies perturbed by 1e-12 (relative, random signs, seeded): a loop whose
OBF moves by more than 1e-6 relative under that perturbation is chaotic in that case and is
reported as the median and range of the ensemble, flagged.

*Tolerated delay*: the largest ``d`` of the sweep up to which every ``d' <= d`` keeps the
median OBF finite and at most :data:`LOSS_FACTOR` times the set's delay-free OBF (beyond it
the loop has lost the trajectory). A controller is called more robust than another at ``d``
only when the ensemble ranges of their OBF at ``d`` do not overlap.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from fost_study import rate_cost
from fost_study.ensemble_summary import (
    CHAOS_THRESHOLD,
    ENSEMBLE,
    PERTURBATION,
    format_cell,
    summarise,
)

__all__ = ['CHAOS_THRESHOLD', 'ENSEMBLE', 'LOSS_FACTOR', 'PERTURBATION', 'delay_table',
           'format_cell', 'main', 'summarise', 'tolerated_delay']

#: A loop has lost the trajectory when its OBF exceeds this factor times its delay-free OBF.
LOSS_FACTOR = 10.0
#: The gain sets and the file of each under the params directory.
GAIN_SETS = {'paper': '{controller}.yaml', 'delay': '{controller}_delay.yaml'}


def ensemble_obf(controller: str, gains: Any, d: int, *, duration: float = 10.0,
                 n: int = ENSEMBLE, seed: int = 0) -> list[float]:
    """Tracking OBF at loop delay ``d`` of ``gains`` and ``n - 1`` perturbed copies."""
    from fost_study.readings import DEFAULT, simulation_config
    from fost_study.run_study import gain_array, perturbed_copies
    from fost_study.simulator import StudyCase, simulate_batch

    G = np.concatenate([gain_array(gains)[None],
                        perturbed_copies(controller, gains, n - 1, rel=PERTURBATION,
                                         seed=seed)])
    cfg = simulation_config(DEFAULT, study='tracking', duration=duration, controller=controller)
    res = simulate_batch(controller, G, StudyCase('loop_delay', float(d), duration=duration),
                         cfg, n_threads=2)
    return [float(v) for v in res.obf]


def tolerated_delay(rows: dict[int, dict[str, Any]]) -> int | None:
    """Largest delay of the sweep the set keeps within :data:`LOSS_FACTOR` (None: not even 0)."""
    base = rows.get(0, {}).get('median', math.inf)
    best = None
    for d in sorted(rows):
        m = rows[d]['median']
        if not (math.isfinite(m) and math.isfinite(base) and m <= LOSS_FACTOR * base):
            break
        best = d
    return best


def gain_sets(params_dir: Path,
              controllers: Sequence[str]) -> dict[str, tuple[str, str, Path, Any]]:
    """Return ``'<controller>:<set>' -> (controller, set, file, gains)`` of the files found."""
    from fost_controller.params_file import check_params_file, read_params_file

    out: dict[str, tuple[str, str, Path, Any]] = {}
    for c in controllers:
        for name, pattern in GAIN_SETS.items():
            path = params_dir / pattern.format(controller=c)
            if not path.is_file():
                continue
            check_params_file(path, c)  # YAML, node key and types, naming file and line
            gains = [tuple(g.values()) for g in read_params_file(path, c).gains]
            out[f'{c}:{name}'] = (c, name, path, gains)
    return out


def delay_table(params_dir: Path, controllers: Sequence[str], delays: Sequence[int],
                duration: float = 10.0) -> dict[str, Any]:
    """Every controller, set and delay: ensemble figures and the tolerated delay."""
    out: dict[str, Any] = {}
    for key, (c, name, path, gains) in gain_sets(params_dir, controllers).items():
        rows = {int(d): summarise(ensemble_obf(c, gains, int(d), duration=duration))
                for d in delays}
        out[key] = {'controller': c, 'set': name, 'file': str(path),
                    'delays': {str(d): r for d, r in rows.items()},
                    'tolerated_delay': tolerated_delay(rows)}
    return out


def markdown(table: dict[str, Any], delays: Sequence[int]) -> str:
    """Return the table as markdown, one row per controller and set."""
    from fost_study.analysis.style import label

    head = '| controller | set | ' + ' | '.join(f'd = {d}' for d in delays) + \
        ' | tolerated d |'
    lines = [head, '|' + '---|' * (len(delays) + 3)]
    for entry in table.values():
        cells = [format_cell(entry['delays'][str(d)]) for d in delays]
        tol = entry['tolerated_delay']
        lines.append(f'| {label(entry["controller"])} | {entry["set"]} | ' + ' | '.join(cells)
                     + f' | {"none" if tol is None else tol} |')
    return '\n'.join(lines)


def figure(table: dict[str, Any], delays: Sequence[int], path: Path) -> None:
    """OBF against delay, log scale, ensemble ranges as bars; paper sets solid, delay dashed."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from fost_study.analysis.style import colour, label

    fig, ax = plt.subplots(figsize=(7.2, 4.4), dpi=100)
    for entry in table.values():
        xs, med, lo, hi = [], [], [], []
        for d in delays:
            r = entry['delays'][str(d)]
            if math.isfinite(r['median']):
                xs.append(d)
                med.append(r['median'])
                lo.append(r['median'] - r['min'])
                hi.append(r['max'] - r['median'])
        ls = '-' if entry['set'] == 'paper' else '--'
        ax.errorbar(xs, med, yerr=[lo, hi], fmt='o' + ls, color=colour(entry['controller']),
                    capsize=3, label=f'{label(entry["controller"])}, {entry["set"]} set')
    ax.set_yscale('log')
    ax.set_xticks(list(delays))
    ax.set_xlabel('loop delay d (steps of 1 ms)')
    ax.set_ylabel('tracking OBF (median of the ensemble; bars: range)')
    ax.set_title('OBF against loop delay (missing points: diverged)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: write ``delay_robustness.{md,json,png}`` to ``--out``; exit 0 or 2."""
    from fost_controller import registry
    from fost_controller.params_file import ParamsFileError

    from fost_study.run_study import shipped_params_dir
    from fost_study.simulator import LOOP_DELAY_STEPS

    controllers = registry.names()
    ap = argparse.ArgumentParser(prog='scripts/delay_robustness', description=__doc__.split(
        '\n\n')[0])
    ap.add_argument('--out', type=Path, required=True, metavar='DIR')
    ap.add_argument('--params-dir', type=Path, default=None,
                    help='gain files <controller>.yaml (paper set) and <controller>_delay.yaml '
                         '(delay set); default the shipped config dir')
    ap.add_argument('--controllers', default=','.join(controllers),
                    help=f'comma list (default {",".join(controllers)})')
    ap.add_argument('--duration', type=float, default=10.0, help='episode length, s')
    ap.add_argument('--no-rates', action='store_true',
                    help='skip the rate table (OBF at 1000 / 500 / 250 Hz, fost_study.rate_cost)')
    args = ap.parse_args(argv)
    ctrls = [c.strip() for c in args.controllers.split(',') if c.strip()]
    bad = [c for c in ctrls if c not in controllers]
    params_dir = args.params_dir or shipped_params_dir()
    if bad or not params_dir.is_dir():
        print(f'scripts/delay_robustness: error: unknown controllers {bad}' if bad else
              f'scripts/delay_robustness: error: --params-dir {params_dir} is not a directory',
              file=sys.stderr)
        return 2
    delays = [int(d) for d in LOOP_DELAY_STEPS]
    try:
        table = delay_table(params_dir, ctrls, delays, args.duration)
        rates = None if args.no_rates else rate_cost.rate_table(
            gain_sets(params_dir, ctrls), duration=args.duration)
    except ParamsFileError as exc:
        print(f'scripts/delay_robustness: error: {exc}', file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    md = markdown(table, delays)
    text = '# Tracking OBF against loop delay\n\n' + __doc__.split('\n\n', 1)[1] + '\n' + md
    if rates is not None:
        rate_md = rate_cost.rate_markdown(rates)
        text += ('\n\n# Tracking OBF against the loop rate\n\n'
                 + rate_cost.__doc__.split('\n\n', 1)[1] + '\n' + rate_md)
        md += '\n\n' + rate_md
    (args.out / 'delay_robustness.md').write_text(text + '\n', encoding='utf8')
    (args.out / 'delay_robustness.json').write_text(json.dumps(table, indent=2) + '\n',
                                                   encoding='utf8')
    if rates is not None:
        (args.out / 'rate_cost.json').write_text(json.dumps(rates, indent=2) + '\n',
                                                 encoding='utf8')
    figure(table, delays, args.out / 'delay_robustness.png')
    print(md)
    return 0


if __name__ == '__main__':
    sys.exit(main())
