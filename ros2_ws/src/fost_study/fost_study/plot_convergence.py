r"""The paper's Fig. 13: best OBF vs. cuckoo-search iteration, from ``scripts/tune`` records.

Usage (in the workspace environment, ``source scripts/env.sh``)::

    python -m fost_study.plot_convergence -o docs/figures/fig13_convergence.png \
        ros2_ws/src/fost_controller/config/tuning/*.json [out/tuning/s*/*.json]

Every record (``FILE.json`` written by ``scripts/tune``) is one line: its ``history`` (best OBF
after iteration ``k``, ``k = 0`` the initial population) on a log y axis, coloured by controller.
The first record of a controller (in the order given) is drawn solid and labelled with its seed
and final OBF; further records of the same controller (other seeds) are thinner and dashed.
Dotted horizontal lines mark the paper's final tracking OBFs (FOSTFPID 0.0022, FOFPID 0.0090,
IOSTFPID 0.0340) unless ``--no-paper``.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from fost_controller import registry

COLORS = {'fostfpid': 'tab:blue', 'fofpid': 'tab:orange', 'iostfpid': 'tab:green'}
#: The paper's tracking OBFs (Section 6).
PAPER_OBF = {'fostfpid': 0.0022, 'fofpid': 0.0090, 'iostfpid': 0.0340}


class PlotError(Exception):
    """A bad input file, shown as one message."""


def load_record(path: Path) -> dict[str, Any]:
    """Read a tuning record; PlotError unless it has ``controller`` and a non-empty history."""
    try:
        data = json.loads(path.read_text(encoding='utf8'))
    except (OSError, ValueError) as exc:
        raise PlotError(f'{path}: cannot read a JSON tuning record ({exc})') from None
    if not isinstance(data, dict) or data.get('controller') not in registry.fuzzy_names() \
            or not data.get('history'):
        raise PlotError(f'{path}: not a scripts/tune record (needs controller and history)')
    return data


def plot(records: Sequence[dict[str, Any]], out: Path, *, paper: bool = True,
         title: str | None = None) -> Path:
    """Draw the convergence curves of ``records`` into the PNG ``out``; return ``out``."""
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 4.2))
    seen: set[str] = set()
    for rec in records:
        c = rec['controller']
        hist = [math.nan if v is None else float(v) for v in rec['history']]
        first = c not in seen
        seen.add(c)
        label = (f'{c.upper()} (seed {rec.get("seed", "?")}): {hist[-1]:.4g}' if first else
                 f'{c.upper()} seed {rec.get("seed", "?")}: {hist[-1]:.4g}')
        ax.plot(range(len(hist)), hist, color=COLORS[c], lw=1.8 if first else 1.0,
                ls='-' if first else '--', alpha=1.0 if first else 0.75, label=label)
    if paper:
        for c in registry.fuzzy_names():
            if c in seen:
                ax.axhline(PAPER_OBF[c], color=COLORS[c], ls=':', lw=1.0,
                           label=f'{c.upper()} paper: {PAPER_OBF[c]:g}')
    ax.set_yscale('log')
    ax.set_xlabel('iteration')
    ax.set_ylabel('best OBF = 0.999 IAE + 0.001 IACCO')
    ax.set_title(title or 'Cuckoo-search convergence, trajectory tracking (cf. paper Fig. 13)')
    ax.grid(True, which='both', alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=150)
    plt.close(fig)
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """Parse arguments, plot, return the exit status (2 on bad input)."""
    p = argparse.ArgumentParser(prog='plot_convergence',
                                description='OBF vs. iteration (log y) from tuning records.')
    p.add_argument('records', nargs='+', type=Path, help='scripts/tune JSON records')
    p.add_argument('-o', '--out', type=Path, required=True, help='PNG to write')
    p.add_argument('--title', help='figure title')
    p.add_argument('--no-paper', action='store_true', help="omit the paper's final OBFs")
    args = p.parse_args(argv)
    try:
        records = [load_record(r) for r in args.records]
    except PlotError as exc:
        print(f'plot_convergence: error: {exc}', file=sys.stderr)
        return 2
    plot(records, args.out, paper=not args.no_paper, title=args.title)
    print(f'plot_convergence: wrote {args.out}', file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
