"""The ranking of reports: the bootstrap verdict on constructed runs, the table formats.

The verdict is checked on runs whose order is known by construction (decades apart, tied,
one pair separated and one tied), against scipy's percentile bootstrap as a second
implementation of the interval, and for each refusal (not converged, one run, diverged).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fost_controller import registry
from fost_study.analysis.ranking import order_verdict, rank_study
from fost_study.analysis.report import render_table
from fost_study.analysis.style import CONTROLLER_STYLE, case_label, colour, sig


def _runs(centre: float, n: int = 6, seed: int = 0) -> list[float]:
    rng = np.random.default_rng(seed)
    return list(centre * np.exp(rng.normal(0.0, 0.05, n)))


def test_decades_apart_are_ordered_at_95_percent() -> None:
    """Runs 10x apart in OBF (5 % scatter) give 'FOSTFPID < FOFPID < IOSTFPID at 95 %'."""
    v = order_verdict({'iostfpid': _runs(1e-1, seed=1), 'fostfpid': _runs(1e-3, seed=2),
                       'fofpid': _runs(1e-2, seed=3)})
    assert v.text == 'FOSTFPID < FOFPID < IOSTFPID at 95 %'
    assert v.order == ('fostfpid', 'fofpid', 'iostfpid') and v.claimed
    for _a, _b, lo, hi in v.intervals:  # one decade apart: the interval holds 1
        assert 0.8 < lo < 1.0 < hi < 1.2


def test_tied_runs_support_no_order() -> None:
    """Two controllers with the same runs: the interval holds zero, nothing is claimed."""
    same = _runs(0.01, seed=4)
    v = order_verdict({'fofpid': same, 'pid': list(same)})
    assert not v.claimed and v.text.startswith('no order supported at 95 %')
    (_a, _b, lo, hi), = v.intervals
    assert lo < 0.0 < hi


def test_one_pair_separated_one_tied() -> None:
    """A decade below two tied controllers: 'A < B ~ C at 95 %'."""
    tied = _runs(0.05, seed=5)
    v = order_verdict({'fofpid': tied, 'fostfpid': _runs(0.005, seed=6),
                       'iostfpid': list(tied)})
    assert v.text == 'FOSTFPID < FOFPID ~ IOSTFPID at 95 %'


def test_interval_matches_scipy_percentile_bootstrap() -> None:
    """The interval of the mean log10 difference agrees with scipy.stats.bootstrap."""
    stats = pytest.importorskip('scipy.stats')
    a, b = _runs(0.010, n=8, seed=7), _runs(0.012, n=8, seed=8)
    v = order_verdict({'fostfpid': a, 'fofpid': b}, n_boot=20000, seed=3)
    (_x, _y, lo, hi), = v.intervals
    res = stats.bootstrap((np.log10(a), np.log10(b)), lambda x, y: np.mean(y) - np.mean(x),
                          method='percentile', n_resamples=20000, vectorized=False,
                          random_state=np.random.default_rng(11))
    ref = res.confidence_interval
    width = ref.high - ref.low
    assert abs(lo - ref.low) < 0.05 * width and abs(hi - ref.high) < 0.05 * width


def test_seeded_and_refusals() -> None:
    """Same seed, same verdict; not converged, one run and diverged runs claim nothing."""
    runs = {'fostfpid': _runs(1e-3), 'fofpid': _runs(2e-3, seed=9)}
    assert order_verdict(runs, seed=5) == order_verdict(runs, seed=5)
    v = order_verdict(runs, converged={'fostfpid': True, 'fofpid': False})
    assert v.text == 'not converged: no ranking claimed (tuning not converged: FOFPID)'
    v = order_verdict(runs, converged={'fostfpid': True})
    assert v.text.endswith('(no tuning record: FOFPID)') and not v.claimed
    assert order_verdict({'pid': [1.0], 'fofpid': [2.0, 3.0]}).text.startswith(
        'only one run: no ranking claimed')
    assert order_verdict({'pid': [1.0, math.inf], 'fofpid': [2.0, 3.0]}).text == (
        'diverged runs (PID): no ranking claimed')
    with pytest.raises(ValueError, match='level'):
        order_verdict(runs, level=1.0)
    with pytest.raises(ValueError, match='> 0'):
        order_verdict({'pid': [0.0, 1.0], 'fofpid': [2.0, 3.0]})


def test_rank_study_medians_ranges_and_ratios() -> None:
    """Median and range over cases, the paper's median OBF and the median ours/paper ratio."""
    rows = [{'study': 'mass', 'controller': c, 'obf': o, 'paper_obf': p, 'iae1': 1.0,
             'iae2': 1.0, 'iae3': 1.0, 'paper_iae1': 0.5, 'paper_iae2': 0.5, 'paper_iae3': 0.5}
            for c, o, p in (('fofpid', 4.0, 2.0), ('fofpid', 1.0, 1.0), ('fofpid', 9.0, 3.0),
                            ('pid', 0.5, None), ('pid', 0.7, None))]
    rk = rank_study(rows)
    assert [e.controller for e in rk.entries] == ['pid', 'fofpid']
    pid, fof = rk.entries
    assert (fof.obf_median, fof.obf_min, fof.obf_max, fof.cases) == (4.0, 1.0, 9.0, 3)
    assert fof.paper_obf == 2.0 and fof.obf_ratio == 2.0 and fof.iae_ratio == 2.0
    assert pid.paper_obf is None and pid.obf_ratio is None
    assert rk.verdict.text.startswith('only one run')


def test_numbers_labels_and_text_columns() -> None:
    """3 significant digits, readable case labels; text columns never run together."""
    assert [sig(x) for x in (0.0164145, 7764.16, 1.603e4, 1.9e-4, 9.996, 0.0, None)] == [
        '0.0164', '7764', '16030', '1.90e-04', '10.0', '0', '']
    assert sig(7.7e5) == '7.70e+05' and sig(math.inf) == 'inf'
    assert case_label('input_disturbance', 5.0) == 'A = +5.0 N·m'
    assert case_label('mass', 0.125) == 'm3 = 0.125 kg'
    assert case_label('tracking', 0.0, 'tracking_T0.2') == 'nominal (T 0.2 s)'
    text = render_table(['a', 'b', 'x', 'y'], [['1', '2', sig(77641.6), sig(1.603e4)],
                                              ['1', '2', sig(7.7e9), sig(2e-9)]],
                        markdown=False)
    for line in text.splitlines()[2:]:
        cells = line.split()
        assert len(cells) == 4, line


def test_one_colour_per_controller() -> None:
    """Every controller of the project's list has its own colour and label."""
    names = registry.names()
    assert set(CONTROLLER_STYLE) == set(names)
    assert len({colour(c) for c in names}) == len(names)
    assert len({s.label for s in CONTROLLER_STYLE.values()}) == len(names)


def _campaign_rows() -> list[dict]:
    rows = []
    for study, mags in (('tracking', (0.0,)), ('mass', (0.105, 0.125))):
        for c, obf in (('fostfpid', 0.002), ('fofpid', 0.02)):
            for m in mags:
                rows.append({'reading': 'as_printed', 'study': study, 'case': f'{study}_{m}',
                             'magnitude': m, 'controller': c, 'obf': obf * (1 + m),
                             'iae1': 1.0, 'iae2': 1.0, 'iae3': 1.0, 'paper_obf': float('nan'),
                             'paper_iae1': float('nan'), 'paper_iae2': float('nan'),
                             'paper_iae3': float('nan')})
    return rows


def test_campaign_ranking_uses_the_tuning_seeds_in_tracking_only() -> None:
    """Converged seeds a decade apart: tracking 'FOSTFPID < FOFPID'; mass has one run each."""
    from fost_study.reproduction.report import rankings

    tuning = {'as_printed': {'fostfpid': {'converged': True, 'best': [0.0020, 0.0021, 0.0020]},
                             'fofpid': {'converged': True, 'best': [0.020, 0.021, 0.0205]}}}
    track, mass = rankings(_campaign_rows(), tuning)
    assert (track.study, track.reading) == ('tracking', 'as_printed')
    assert track.verdict.text == 'FOSTFPID < FOFPID at 95 %'
    assert mass.verdict.text.startswith('only one run: no ranking claimed')
    tuning['as_printed']['fofpid']['converged'] = False
    track, _ = rankings(_campaign_rows(), tuning)
    assert track.verdict.text == ('not converged: no ranking claimed (tuning not converged: '
                                  'FOFPID)')


def test_campaign_summary_spread_in_percent_and_ranking(tmp_path) -> None:
    """summary.md gives a spread of 21.6 (max/min - 1) as 2160 % and has the ranking."""
    from fost_study.reproduction.report import rankings, write_summary

    tuning = [{'reading_label': 'as_printed', 'controller': 'fostfpid', 'label': '',
               'convergence': {'converged': False, 'best': [0.01, 0.226], 'spread': 21.6}}]
    settings = {'duration': 10.0, 'cases_per_study': 2, 'optimizer': 'de', 'seeds': [0, 1],
                'controllers': ['fostfpid', 'fofpid'], 'studies': ['tracking', 'mass']}
    conv = {'as_printed': {c: {'converged': False, 'best': [0.01, 0.2]}
                           for c in ('fostfpid', 'fofpid')}}
    path = tmp_path / 'summary.md'
    write_summary(path, settings=settings, readings={'as_printed': {}}, stats={}, tuning=tuning,
                  figures={}, notes=[], ranks=rankings(_campaign_rows(), conv))
    text = path.read_text()
    assert '| spread (%) |' in text and '| 2160 |' in text
    assert '## Ranking' in text and '- **tracking**: not converged: no ranking claimed' in text
