"""Tests of the Mamdani layers (``fost_controller.core.fuzzy``, Section 5.4, Tables 1-3).

Oracles: scikit-fuzzy's own MFs, min/max operators and centroid; a plain-loop rewrite over the
49 rules and 101 grid points with ``math.exp``; symmetry of Table 2; the numba kernel
``mamdani_eval`` against the numpy reference; the fused two-layer kernel of the controller step
(``fuzzy_pair``) against ``mamdani_eval``, bit for bit.

scikit-fuzzy integrates the centroid of the piecewise-linear interpolant of the aggregated MF,
whereas the paper (MATLAB) and this project use the discrete centroid
``sum y_j m_j / sum m_j`` on the 101-point grid. The discrete sum gives the two end points full
weight where an integral gives them half, so the two differ by O(dy) = O(0.02) times the end
memberships: measured on a 41 x 41 input grid, at most 0.0107 (layer I) and 0.0065 (layer II),
hence the tolerance 0.015. Giving the end points half weight (the trapezoid rule) leaves only
the O(dy^2) = 4e-4 difference between the trapezoid rule and the exact piecewise-linear
integral: measured at most 3.4e-4 (layer I) and 1.7e-4 (layer II), hence 5e-4. The aggregated
MFs themselves agree to rounding (1e-12).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import skfuzzy as fuzz
from fost_controller.core.controllers import ControllerConfig, FostController, JointGains, pack
from fost_controller.core.fuzzy import (
    LAYER1_CONFIG,
    LAYER2_CONFIG,
    OUTPUT_ALIASES,
    RULE_INDEX_LAYER1,
    RULE_INDEX_LAYER2,
    RULES_LAYER1,
    RULES_LAYER2,
    TERMS_IN,
    TERMS_OUT,
    MamdaniConfig,
    MamdaniLayer,
    make_layer1,
    make_layer2,
    parse_rules,
)
from fost_controller.core.kernels_fuzzy import fuzzy_pair, mamdani_eval
from hypothesis import given, settings
from hypothesis import strategies as st

LAYERS = {'layer1': make_layer1, 'layer2': make_layer2}
SKFUZZY_CENTROID_TOL = 0.015
SKFUZZY_TRAPEZOID_TOL = 5e-4


def _skfuzzy_aggregate(layer: MamdaniLayer, e: float, de: float) -> np.ndarray:
    """Build the aggregated output MF from scikit-fuzzy MFs and fuzzy operators only."""
    cfg = layer.config
    y = np.linspace(*cfg.universe_out, cfg.n_points)
    out_mfs = [fuzz.gaussmf(y, c, cfg.sigma_out) for c in cfg.centres_out]
    mu_e = [fuzz.gaussmf(np.array([e]), c, cfg.sigma_in)[0] for c in cfg.centres_in]
    mu_de = [fuzz.gaussmf(np.array([de]), c, cfg.sigma_in)[0] for c in cfg.centres_in]
    agg = np.zeros_like(y)
    for b in range(cfg.n_terms):
        for a in range(cfg.n_terms):
            strength = np.fmin(mu_e[a], mu_de[b])
            agg = np.fmax(agg, np.fmin(strength, out_mfs[layer.rules[b, a]]))
    return agg


@pytest.mark.parametrize('name', sorted(LAYERS))
def test_matches_scikit_fuzzy(name: str) -> None:
    """Aggregation equals scikit-fuzzy to 1e-12 and the centroid to the measured tolerances."""
    layer = LAYERS[name]()
    y = layer.grid
    xs = np.linspace(-1.0, 1.0, 21)
    for e in xs:
        for de in xs:
            agg = _skfuzzy_aggregate(layer, e, de)
            np.testing.assert_allclose(layer.aggregate(e, de), agg, rtol=0, atol=1e-12)
            sk = fuzz.defuzz(y, agg, 'centroid')
            ours = layer.evaluate(e, de)
            assert abs(ours - sk) <= SKFUZZY_CENTROID_TOL
            m = layer.aggregate(e, de)
            trapezoid = (np.dot(y, m) - 0.5 * (y[0] * m[0] + y[-1] * m[-1])) / (
                m.sum() - 0.5 * (m[0] + m[-1])
            )
            assert abs(trapezoid - sk) <= SKFUZZY_TRAPEZOID_TOL


def _plain_loop(cfg: MamdaniConfig, rules: np.ndarray, e: float, de: float) -> float:
    """Mamdani inference written out: 49 rules x grid points, no shortcut, math.exp."""
    lo, hi = cfg.universe_in
    e = min(max(e, lo), hi)
    de = min(max(de, lo), hi)
    n = cfg.n_terms
    c_in = [lo + (hi - lo) * k / (n - 1) for k in range(n)]
    s_in = (hi - lo) / (n - 1) / (2.0 * math.sqrt(2.0 * math.log(2.0)))
    ylo, yhi = cfg.universe_out
    c_out = [ylo + (yhi - ylo) * k / (n - 1) for k in range(n)]
    s_out = (yhi - ylo) / (n - 1) / (2.0 * math.sqrt(2.0 * math.log(2.0)))

    def gauss(x: float, c: float, s: float) -> float:
        return math.exp(-((x - c) ** 2) / (2.0 * s * s))

    num = den = 0.0
    for j in range(cfg.n_points):
        yj = ylo + (yhi - ylo) * j / (cfg.n_points - 1)
        m = 0.0
        for b in range(n):
            for a in range(n):
                w = min(gauss(e, c_in[a], s_in), gauss(de, c_in[b], s_in))
                m = max(m, min(w, gauss(yj, c_out[int(rules[b, a])], s_out)))
        num += yj * m
        den += m
    return num / den


@pytest.mark.parametrize('name', sorted(LAYERS))
def test_matches_plain_loop_rewrite(name: str) -> None:
    """evaluate() equals the literal 49-rule, 101-point loop (incl. saturated inputs) to 1e-12."""
    layer = LAYERS[name]()
    rng = np.random.default_rng(11)
    points = np.vstack([rng.uniform(-1.3, 1.3, size=(14, 2)), [[0.0, 0.0], [1.0, -1.0]]])
    for e, de in points:
        ref = _plain_loop(layer.config, layer.rules, float(e), float(de))
        assert layer.evaluate(e, de) == pytest.approx(ref, rel=0, abs=1e-12)


def test_layer1_is_odd() -> None:
    """Layer I is odd: U(-E, -DE) = -U(E, DE) (Table 2 is antisymmetric, MFs symmetric)."""
    layer = make_layer1()
    xs = np.linspace(-1.2, 1.2, 37)
    e, de = np.meshgrid(xs, xs)
    np.testing.assert_allclose(layer.evaluate(-e, -de), -layer.evaluate(e, de), atol=1e-12)
    assert layer.evaluate(0.0, 0.0) == pytest.approx(0.0, abs=1e-15)


@settings(max_examples=200, deadline=None, derandomize=True)
@given(st.floats(-1e6, 1e6), st.floats(-1e6, 1e6))
def test_outputs_inside_universes(e: float, de: float) -> None:
    """U lies in [-1, 1] and alpha in [0, 1] for any finite input (inputs saturate)."""
    u = make_layer1().evaluate(e, de)
    alpha = make_layer2().evaluate(e, de)
    assert -1.0 <= u <= 1.0
    assert 0.0 <= alpha <= 1.0


def test_saturation() -> None:
    """Inputs beyond the universe give the same output as the universe edge (also +-inf)."""
    layer = make_layer2()
    assert layer.evaluate(7.0, -3.0) == layer.evaluate(1.0, -1.0)
    assert layer.evaluate(np.inf, -np.inf) == layer.evaluate(1.0, -1.0)


@pytest.mark.parametrize('name', sorted(LAYERS))
def test_vectorised_equals_scalar(name: str) -> None:
    """Broadcast evaluation on a grid equals point-by-point scalar evaluation."""
    layer = LAYERS[name]()
    e = np.linspace(-1.1, 1.1, 9)[:, None]
    de = np.linspace(-0.9, 1.3, 7)[None, :]
    grid = layer.evaluate(e, de)
    assert grid.shape == (9, 7)
    for i in range(9):
        for j in range(7):
            assert grid[i, j] == pytest.approx(layer.evaluate(e[i, 0], de[0, j]), abs=1e-15)


def _kernel_eval(layer: MamdaniLayer, e: float, de: float) -> float:
    work = np.zeros((2, 3 * layer.config.n_terms))
    return mamdani_eval(
        e,
        de,
        *layer.universe_in,
        layer.centres_in,
        layer.k_in,
        layer.grid,
        np.ascontiguousarray(layer.mf_out),
        layer.rules,
        layer.centre_out,
        work,
        1,
    )


@pytest.mark.parametrize(
    'layer',
    [
        make_layer1(),
        make_layer2(),
        MamdaniLayer(MamdaniConfig(universe_out=(0.0, 1.0), n_points=51), RULE_INDEX_LAYER2),
    ],
    ids=['layer1', 'layer2', 'layer2-51-points'],
)
def test_kernel_equals_numpy_reference(layer: MamdaniLayer) -> None:
    """mamdani_eval (fast path for 7 x 101, generic path otherwise) equals evaluate() to 1e-12."""
    rng = np.random.default_rng(12)
    pts = rng.uniform(-1.5, 1.5, size=(400, 2))
    ref = layer.evaluate(pts[:, 0], pts[:, 1])
    got = np.array([_kernel_eval(layer, e, de) for e, de in pts])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def _packed_tables(n_points: int) -> list[np.ndarray]:
    layer1 = MamdaniConfig(universe_out=(-1.0, 1.0), n_points=n_points)
    layer2 = MamdaniConfig(universe_out=(0.0, 1.0), n_points=n_points)
    cfg = ControllerConfig(layer1=layer1, layer2=layer2)
    return [np.copy(a) for a in pack(FostController(cfg, [JointGains(1, 1, 1, 1, 0.5, 0.5)]))[10:]]


def _single_layer(tables: list[np.ndarray], lay: int, e: float, de: float) -> float:
    uin, cin, kin, grd, mf, rul, mid = tables
    work = np.zeros((1, 21))
    return mamdani_eval(
        e, de, uin[0], uin[1], cin[lay], kin[lay], grd[lay], mf[lay], rul[lay], mid[lay], work, 0
    )


@pytest.mark.parametrize('n_points', [101, 51, 300], ids=lambda m: f'{m}-points')
@pytest.mark.parametrize('shared_inputs', [True, False], ids=['shared-mfs', 'own-layer2-mfs'])
def test_fused_pair_equals_single_layer_kernel(n_points: int, shared_inputs: bool) -> None:
    """fuzzy_pair gives exactly mamdani_eval's U and alpha (also M > 128, own layer-II MFs)."""
    tables = _packed_tables(n_points)
    if not shared_inputs:  # layer II with its own input MFs: the kernel must not share them
        tables[1][1] = tables[1][1] * 0.8 + 0.05
        tables[2][1] *= 1.7
    _, cin, kin, grd, mf, rul, mid = tables
    rng = np.random.default_rng(13)
    pts = np.vstack([rng.uniform(-1.0, 1.0, size=(300, 2)), [[-1, -1], [1, 1], [0, 0], [1, -1]]])
    for e, de in pts:
        u, alpha = fuzzy_pair(e, de, True, cin, kin, grd, mf, rul, mid)
        assert u == _single_layer(tables, 0, e, de)
        assert alpha == _single_layer(tables, 1, e, de)
        u1, one = fuzzy_pair(e, de, False, cin, kin, grd, mf, rul, mid)  # FOFPID: layer I only
        assert (u1, one) == (u, 1.0)


def test_zero_strength_guard_returns_universe_centre() -> None:
    """If every output membership is 0 (impossible with Gaussians) the output is the centre."""
    layer = make_layer2()
    zeros = np.zeros_like(layer.mf_out)
    work = np.zeros((1, 21))
    got = mamdani_eval(
        0.2,
        0.1,
        -1.0,
        1.0,
        layer.centres_in,
        layer.k_in,
        layer.grid,
        zeros,
        layer.rules,
        layer.centre_out,
        work,
        0,
    )
    assert got == 0.5
    layer.mf_out = zeros
    assert layer.evaluate(0.2, 0.1) == 0.5


def test_nan_rejected_naming_argument() -> None:
    """NaN inputs raise ValueError naming E or DE."""
    layer = make_layer1()
    with pytest.raises(ValueError, match='E must not contain NaN'):
        layer.evaluate(np.nan, 0.0)
    with pytest.raises(ValueError, match='DE must not contain NaN'):
        layer.evaluate(0.0, [0.1, np.nan])


def test_mfs_cross_at_half() -> None:
    """Neighbouring Gaussian MFs (inputs and outputs) cross at membership 0.5."""
    for cfg in (LAYER1_CONFIG, LAYER2_CONFIG):
        layer = MamdaniLayer(cfg, RULE_INDEX_LAYER1)
        mid = 0.5 * (layer.centres_in[:-1] + layer.centres_in[1:])
        mu = layer.memberships(mid)
        for k in range(cfg.n_terms - 1):
            assert mu[k, k] == pytest.approx(0.5, abs=1e-14)
            assert mu[k, k + 1] == pytest.approx(0.5, abs=1e-14)
        s = cfg.sigma_out
        spacing = (cfg.universe_out[1] - cfg.universe_out[0]) / (cfg.n_terms - 1)
        assert math.exp(-((spacing / 2) ** 2) / (2 * s * s)) == pytest.approx(0.5, abs=1e-14)


def test_rule_tables_parsed_as_printed() -> None:
    """Spot entries of Tables 2 and 3 and the alias map land on the right term indices."""
    assert RULE_INDEX_LAYER1.shape == RULE_INDEX_LAYER2.shape == (7, 7)
    assert TERMS_IN[RULE_INDEX_LAYER1[0, 0]] == 'VN'
    assert TERMS_IN[RULE_INDEX_LAYER1[3, 3]] == 'ZE'
    assert TERMS_IN[RULE_INDEX_LAYER1[0, 6]] == 'ZE'
    assert TERMS_IN[RULE_INDEX_LAYER1[6, 6]] == 'VP'
    assert TERMS_OUT[RULE_INDEX_LAYER2[0, 0]] == 'VB'
    assert TERMS_OUT[RULE_INDEX_LAYER2[1, 4]] == 'SM'  # printed 'S'
    assert TERMS_OUT[RULE_INDEX_LAYER2[0, 3]] == 'MD'  # printed 'SB'
    assert TERMS_OUT[RULE_INDEX_LAYER2[0, 2]] == 'BM'  # printed 'MB'
    assert TERMS_OUT[RULE_INDEX_LAYER2[5, 5]] == 'BG'  # printed 'B'
    assert TERMS_OUT[RULE_INDEX_LAYER2[3, 3]] == 'ZE'
    assert set(OUTPUT_ALIASES.values()) <= set(TERMS_OUT)
    for table, idx, terms in (
        (RULES_LAYER1, RULE_INDEX_LAYER1, TERMS_IN),
        (RULES_LAYER2, RULE_INDEX_LAYER2, TERMS_OUT),
    ):
        for b in range(7):
            for a in range(7):
                name = table[b][a]
                assert terms[idx[b, a]] == OUTPUT_ALIASES.get(name, name)


def test_table2_is_antisymmetric() -> None:
    """Table 2 maps (b, a) and (6-b, 6-a) to mirrored terms (the source of oddness)."""
    assert np.array_equal(RULE_INDEX_LAYER1[::-1, ::-1], 6 - RULE_INDEX_LAYER1)


def test_parse_rules_rejects_unknown_terms_and_shapes() -> None:
    """parse_rules names an unknown term and rejects a non-square table."""
    bad = [list(row) for row in RULES_LAYER1]
    bad[2][5] = 'XX'
    with pytest.raises(ValueError, match="'XX'"):
        parse_rules(bad, TERMS_IN)
    with pytest.raises(ValueError, match='7x7'):
        parse_rules(RULES_LAYER1[:6], TERMS_IN)
    with pytest.raises(ValueError, match='unknown output term'):
        parse_rules(RULES_LAYER2, TERMS_OUT)  # aliases needed


@pytest.mark.parametrize(
    ('kwargs', 'match'),
    [
        ({'universe_in': (1.0, -1.0)}, 'universe_in'),
        ({'universe_out': (0.0, np.inf)}, 'universe_out'),
        ({'n_terms': 1}, 'n_terms'),
        ({'n_points': 2.5}, 'n_points'),
        ({'mf': 'triangular'}, 'mf'),
        ({'aggregation': 'sum'}, 'aggregation'),
        ({'defuzzification': 'bisector'}, 'defuzzification'),
    ],
)
def test_config_validation(kwargs: dict, match: str) -> None:
    """MamdaniConfig rejects bad universes, sizes and unimplemented operators by name."""
    with pytest.raises(ValueError, match=match):
        MamdaniConfig(**kwargs)


def test_layer_rejects_bad_rules() -> None:
    """MamdaniLayer rejects a rule array of the wrong shape or with out-of-range indices."""
    with pytest.raises(ValueError, match='shape'):
        MamdaniLayer(LAYER1_CONFIG, np.zeros((6, 7), dtype=int))
    with pytest.raises(ValueError, match='indices'):
        MamdaniLayer(LAYER1_CONFIG, np.full((7, 7), 7))
