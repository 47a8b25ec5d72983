"""The controller registry: the built-in specs, spec validation, entry points that fail.

The built-in specs are checked against records made without the registry: the shipped gains
files (``config/<controller>.yaml``: the ROS gain names) and the shipped tuning records
(``config/tuning/<controller>.json``: search boxes, units, scales, fixed gains). The entry-point
tests install small distributions (a ``.dist-info`` with ``entry_points.txt`` and a module, the
form pip writes) into a temporary directory on ``sys.path`` and rescan.
"""

from __future__ import annotations

import importlib
import json
import sys
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from fost_controller import registry
from fost_controller.registry import ControllerSpec, EntryPointError, GainSpec

CONFIG = Path(__file__).resolve().parents[1] / 'config'
BUILTIN = ('fostfpid', 'fofpid', 'iostfpid', 'pid', 'computed_torque')


def _gain(**kw: object) -> GainSpec:
    base = dict(name='kp', ros_name='kp', unit='N*m/rad', bounds=(0.0, 10.0), default=(1.0,),
                description='gain', search=(0.1, 10.0))
    return GainSpec(**{**base, **kw})  # type: ignore[arg-type]


def _spec(**kw: object) -> ControllerSpec:
    base = dict(name='mine', label='Mine', summary='a law', family='baseline', gains=(_gain(),),
                make_law=lambda ctx: None, log_rows=('error',))
    return ControllerSpec(**{**base, **kw})  # type: ignore[arg-type]


def test_builtins_in_the_papers_order() -> None:
    """The registry lists the five built-ins, the fuzzy family first, all built in."""
    assert registry.names()[:5] == BUILTIN
    assert registry.fuzzy_names() == BUILTIN[:3]
    assert set(registry.baseline_names()) >= {'pid', 'computed_torque'}
    assert all(registry.is_builtin(c) for c in BUILTIN)
    with pytest.raises(ValueError, match="'nope' is not one of"):
        registry.get('nope')


@pytest.mark.parametrize('name', BUILTIN)
def test_ros_names_are_those_of_the_shipped_gains_file(name: str) -> None:
    """Each spec's ROS gain names are the keys of joint1 in its shipped config/<name>.yaml."""
    doc = yaml.safe_load((CONFIG / f'{name}.yaml').read_text())
    block = doc['fost_controller']['ros__parameters']['joint1']
    assert [g.ros_name for g in registry.get(name).gains] == list(block)


@pytest.mark.parametrize('name', BUILTIN)
def test_search_box_is_that_of_the_shipped_tuning_record(name: str) -> None:
    """Search boxes, units, scales and fixed gains equal the shipped tuning record's."""
    rec = json.loads((CONFIG / 'tuning' / f'{name}.json').read_text())
    spec = registry.get(name)
    if spec.family == 'baseline':
        assert rec['bounds'] == {g.name: list(g.search) for g in spec.gains}
        assert rec['bounds_units'] == {g.name: g.unit for g in spec.gains}
        assert rec['bounds_rationale'] == {g.name: g.rationale for g in spec.gains}
        return
    for j in (1, 2, 3):
        for g in spec.gains:
            entry = rec['bounds'][f'{g.name}{j}']
            assert entry['unit'] == g.unit
            if g.name in spec.fixed:
                assert (entry['scale'], entry['value']) == ('fixed', spec.fixed[g.name])
                assert entry['reason'] == spec.fixed_reason
            else:
                assert (entry['lower'], entry['upper'], entry['scale']) == (*g.search, g.scale)


def test_defaults_lie_in_bounds_and_follow_the_joint_rule() -> None:
    """Joint i takes default[i], joints past the tuple the last entry."""
    g = _gain(default=(1.0, 2.0))
    assert [g.default_for(i) for i in range(4)] == [1.0, 2.0, 2.0, 2.0]
    assert _spec(gains=(g,)).default_gains(3) == [{'kp': 1.0}, {'kp': 2.0}, {'kp': 2.0}]


@pytest.mark.parametrize(('kw', 'match'), [
    ({'default': (11.0,)}, 'outside bounds'),
    ({'bounds': (1.0, 1.0)}, 'lower must be < upper'),
    ({'search': (0.0, 1.0)}, 'log10 search needs a lower end > 0'),
    ({'search': (1.0, 20.0)}, 'outside bounds'),
    ({'scale': 'cubic'}, 'scale'),
    ({'ros_name': '1kp'}, 'ros_name'),
    ({'default': (float('nan'),)}, 'finite'),
])
def test_gain_spec_rejects(kw: dict, match: str) -> None:
    """A malformed GainSpec is a ValueError naming what is wrong."""
    with pytest.raises(ValueError, match=match):
        _gain(**kw)


@pytest.mark.parametrize(('kw', 'match'), [
    ({'name': 'My-Law'}, 'must match'),
    ({'family': 'neural'}, 'family'),
    ({'gains': (_gain(), _gain())}, 'not unique'),
    ({'gains': ()}, 'non-empty tuple of GainSpec'),
    ({'log_rows': ('torque',)}, 'log_rows'),
    ({'fixed': {'kq': 1.0}}, "fixed gain 'kq'"),
    ({'fixed': {'kp': 1.0}}, 'fixed_reason'),
    ({'gains': (_gain(search=None),)}, 'neither a search box nor a fixed value'),
    ({'make_law': 3}, 'make_law must be callable'),
    ({'needs_model': 1}, 'needs_model'),
])
def test_controller_spec_rejects(kw: dict, match: str) -> None:
    """A malformed ControllerSpec is a ValueError naming the spec and the field."""
    with pytest.raises(ValueError, match=match):
        _spec(**kw)


# ------------------------------------------------------------------------------ entry points
PLUGIN = '''
import numpy as np
from fost_controller.registry import ControllerSpec, GainSpec

def _law(ctx):
    return None

SPEC = ControllerSpec(name={name!r}, label='x', summary='x', family='baseline',
                      gains=(GainSpec('k', 'k', '1', (0.0, 1.0), (0.5,), 'k', (0.1, 1.0)),),
                      make_law=_law, log_rows=())
NOT_A_SPEC = 42

def factory():
    return SPEC
'''


def _dist(site: Path, dist: str, module: str, points: dict[str, str], name: str) -> None:
    (site / f'{module}.py').write_text(PLUGIN.format(name=name))
    info = site / f'{dist.replace("-", "_")}-1.0.dist-info'  # as pip names it
    info.mkdir()
    (info / 'METADATA').write_text(f'Metadata-Version: 2.1\nName: {dist}\nVersion: 1.0\n')
    lines = ['[fost_controller.controllers]'] + [f'{k} = {v}' for k, v in points.items()]
    (info / 'entry_points.txt').write_text('\n'.join(lines) + '\n')


@pytest.fixture
def site(tmp_path: Path) -> Iterator[Path]:
    """Put a directory for throw-away distributions on sys.path; rescan the registry after."""
    sys.path.insert(0, str(tmp_path))
    importlib.invalidate_caches()
    yield tmp_path
    sys.path.remove(str(tmp_path))
    for mod in [m for m in sys.modules if m.startswith('plug_')]:
        del sys.modules[mod]
    importlib.invalidate_caches()
    registry.refresh()


def test_entry_point_spec_and_factory_register(site: Path) -> None:
    """An entry point naming a spec, or a factory of one, registers after the built-ins."""
    _dist(site, 'plug-a', 'plug_a', {'alpha': 'plug_a:SPEC'}, 'alpha')
    _dist(site, 'plug-b', 'plug_b', {'beta': 'plug_b:factory'}, 'beta')
    registry.refresh()
    assert registry.names()[5:] == ('alpha', 'beta')
    assert registry.origin('beta') == 'distribution plug-b 1.0'
    assert registry.get('alpha').default_gains(2) == [{'k': 0.5}, {'k': 0.5}]


@pytest.mark.parametrize(('points', 'spec_name', 'match'), [
    ({'gamma': 'plug_c:MISSING'}, 'gamma', 'cannot load it'),
    ({'gamma': 'plug_nowhere:SPEC'}, 'gamma', 'cannot load it.*ModuleNotFoundError'),
    ({'gamma': 'plug_c:NOT_A_SPEC'}, 'gamma', 'gives a int, not a ControllerSpec'),
    ({'gamma': 'plug_c:SPEC'}, 'delta', "named 'delta'"),
    ({'pid': 'plug_c:SPEC'}, 'pid',
     r"'pid' is already registered by fost_controller \(built in\)"),
])
def test_broken_entry_point_names_its_distribution(site: Path, points: dict, spec_name: str,
                                                   match: str) -> None:
    """A broken or duplicate entry point is an EntryPointError naming the distribution."""
    _dist(site, 'plug-c', 'plug_c', points, spec_name)
    registry.refresh()
    with pytest.raises(EntryPointError, match='distribution plug-c 1.0') as info:
        registry.names()
    assert info.match(match)


def test_two_distributions_with_one_name_are_refused(site: Path) -> None:
    """Two distributions registering one name: the error names both."""
    _dist(site, 'plug-d', 'plug_d', {'same': 'plug_d:SPEC'}, 'same')
    _dist(site, 'plug-e', 'plug_e', {'same': 'plug_e:SPEC'}, 'same')
    registry.refresh()
    with pytest.raises(EntryPointError, match='plug-e 1.0.*already registered by '
                                              'distribution plug-d 1.0'):
        registry.get('same')


def test_law_context_per_joint() -> None:
    """LawContext.per_joint reads one gain of every joint, in joint order."""
    ctx = registry.LawContext(controller_type='pid', h=1e-3, memory=1, joints=('a', 'b'),
                              gains=({'kp': 1.0}, {'kp': 2.5}), effort_limit=10.0)
    np.testing.assert_array_equal(ctx.per_joint('kp'), [1.0, 2.5])
