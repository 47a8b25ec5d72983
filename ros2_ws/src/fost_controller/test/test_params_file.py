"""Tests of the controller params file reader/writer (``fost_controller.params_file``).

Oracles: the shipped tuned files (re-written byte for byte from what is read), PyYAML's own
parse of the written text, hand-written files in the nested and flattened layouts, and the
ROS rule that a double needs a decimal point.
"""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

import pytest
import yaml
from fost_controller.core.controllers import JointGains
from fost_controller.params_file import (
    ControllerParams,
    ParamsFileError,
    format_params,
    gains_block,
    read_params_file,
    write_params_file,
    yaml_float,
)

CONFIG = Path(__file__).resolve().parents[1] / 'config'
G = (JointGains(1.0, 2.0, 3.0, 4.0, 0.5, 0.25), JointGains(1e-5, 2.0, 3.0, 4.0, 0.5, 0.25),
     JointGains(1e6, 2.0, 3.0, 4.0, 1.0, 0.0))


@pytest.mark.parametrize('controller', ['fostfpid', 'fofpid', 'iostfpid'])
def test_shipped_tuned_files_rewrite_byte_identical(controller: str, tmp_path: Path) -> None:
    """Reading config/<c>.yaml and writing it back reproduces the file byte for byte."""
    path = CONFIG / f'{controller}.yaml'
    params = read_params_file(path)
    assert params.controller_type == controller and params.memory == 100
    out = write_params_file(tmp_path / 'x.yaml', params)
    assert out.read_bytes() == path.read_bytes()


def test_yaml_float_always_has_a_decimal_point() -> None:
    """1e-05 becomes 1.0e-05 and 200 becomes 200.0 (ROS types them as strings/ints otherwise)."""
    assert yaml_float(1e-5) == '1.0e-05'
    assert yaml_float(200) == '200.0'
    assert yaml_float(0.1) == '0.1'
    assert isinstance(yaml.safe_load(yaml_float(1e-5)), float)
    with pytest.raises(ParamsFileError, match='non-finite'):
        yaml_float(float('inf'))


def test_written_file_parses_to_the_same_values(tmp_path: Path) -> None:
    """PyYAML reads every written gain back as the float written, under the ROS names."""
    p = ControllerParams('fofpid', G, h=0.001, memory=100, effort_limit=200.0,
                         header=('first', '', 'third'))
    text = format_params(p)
    assert text.startswith('# first\n#\n# third\nfost_controller:\n')
    doc = yaml.safe_load(text)['fost_controller']['ros__parameters']
    assert doc['controller_type'] == 'fofpid' and doc['memory'] == 100
    for j, g in enumerate(G, 1):
        assert doc[f'joint{j}'] == {'kp': g.kp, 'kd': g.kd, 'kupd': g.kupd, 'kupi': g.kupi,
                                    'mu': g.mu, 'lambda': g.lam}
    back = read_params_file(write_params_file(tmp_path / 'p.yaml', p))
    assert back == p and back.joint_gains() == G


def test_flattened_keys_and_missing_type(tmp_path: Path) -> None:
    """Flattened 'joint1.kp' keys are read; without controller_type the caller's name is used."""
    lines = ['fost_controller:', '  ros__parameters:']
    for j in (1, 2, 3):
        lines += [f'    joint{j}.{k}: {v}' for k, v in
                  (('kp', 1.5), ('kd', 2.5), ('kupd', 3.5), ('kupi', 4.5), ('mu', 0.5),
                   ('lambda', 0.75))]
    path = tmp_path / 'flat.yaml'
    path.write_text('\n'.join(lines) + '\n')
    params = read_params_file(path, 'iostfpid')
    assert params.controller_type == 'iostfpid' and params.h is None
    assert params.joint_gains() == (JointGains(1.5, 2.5, 3.5, 4.5, 0.5, 0.75),) * 3
    with pytest.raises(ParamsFileError, match='no controller_type'):
        read_params_file(path)


def test_baseline_gains_use_their_own_fields(tmp_path: Path) -> None:
    """A pid file carries kp, ki, kd, tf per joint; fuzzy JointGains are refused for it."""
    gains = tuple({'kp': 10.0 * j, 'ki': 1.0, 'kd': 0.5, 'tf': 0.01} for j in (1, 2, 3))
    p = ControllerParams('pid', gains)
    assert gains_block('pid', gains)['joint2'] == {'kp': 20.0, 'ki': 1.0, 'kd': 0.5, 'tf': 0.01}
    assert read_params_file(write_params_file(tmp_path / 'pid.yaml', p)) == p
    with pytest.raises(ParamsFileError, match='not fuzzy'):
        p.joint_gains()


@pytest.mark.parametrize(('text', 'message'), [
    ('[1, 2]\n', 'expected a mapping'),
    ('fost_controller: {x: 1}\n', 'no ros__parameters'),
    ('fost_controller:\n  ros__parameters:\n    controller_type: bogus\n', "'bogus' is not one"),
    ('fost_controller:\n  ros__parameters:\n    controller_type: fofpid\n    joint1: {kp: 1.0}\n',
     'joint1: missing kd'),
    ('a: [1\n', 'cannot read'),
])
def test_bad_files_are_refused_with_the_reason(tmp_path: Path, text: str, message: str) -> None:
    """Malformed files raise ParamsFileError naming the file and what is wrong."""
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ParamsFileError, match=message) as exc:
        read_params_file(path)
    assert str(path) in str(exc.value)


def test_controller_mismatch_and_bad_values_refused() -> None:
    """A file of another controller, extra or non-finite gains and bad settings are refused."""
    with pytest.raises(ParamsFileError, match="controller_type 'fostfpid' != expected 'fofpid'"):
        read_params_file(CONFIG / 'fostfpid.yaml', 'fofpid')
    with pytest.raises(ParamsFileError, match='must be finite'):
        ControllerParams('fofpid', (G[0], G[1], {**asdict(G[2]), 'kp': float('nan')}))
    with pytest.raises(ParamsFileError, match=r"fields \['ki'\] are not gains of fofpid"):
        ControllerParams('fofpid', tuple({'ki': 1.0, **asdict(g)} for g in G))
    with pytest.raises(ParamsFileError, match='memory = 0'):
        ControllerParams('fofpid', G, memory=0)
    with pytest.raises(ParamsFileError, match='h = -0.001'):
        ControllerParams('fofpid', G, h=-0.001)


def test_alpha_integral_round_trips_and_is_checked(tmp_path: Path) -> None:
    """alpha_integral is written as a plain string, read back, and refused when invalid."""
    p = ControllerParams('fostfpid', G, memory=100, alpha_integral='inside')
    out = write_params_file(tmp_path / 'a.yaml', p)
    doc = yaml.safe_load(out.read_text())['fost_controller']['ros__parameters']
    assert doc['alpha_integral'] == 'inside'
    assert read_params_file(out).alpha_integral == 'inside'
    assert read_params_file(CONFIG / 'fofpid.yaml').alpha_integral is None  # not written
    with pytest.raises(ParamsFileError, match="alpha_integral = 'middle' is not one of"):
        ControllerParams('fostfpid', G, alpha_integral='middle')
    with pytest.raises(ParamsFileError, match='only the fuzzy controllers'):
        ControllerParams('pid', tuple({'kp': 1.0, 'ki': 1.0, 'kd': 1.0, 'tf': 0.01}
                                      for _ in G), alpha_integral='inside')
