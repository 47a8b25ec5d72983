"""Readings of the paper as one validated option set: defaults, validation, CLI, round trip."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest
from fost_study.readings import (
    AS_PRINTED,
    DEFAULT,
    READING_HELP,
    Reading,
    ReadingError,
    add_reading_arguments,
    reading_from_args,
)


def _parse(argv: list[str]) -> Reading:
    p = argparse.ArgumentParser()
    add_reading_arguments(p)
    return reading_from_args(p.parse_args(argv))


def test_as_printed_and_the_project_default() -> None:
    """As printed: L = 100, alpha outside, IAE on y, 1 ms noise on [-1, 1]; the default: inside."""
    assert AS_PRINTED.to_dict() == {
        'gl_memory': 100, 'alpha_integral': 'outside', 'output_metric': 'plant_output',
        'noise_hold': 0.001, 'noise_law': 'uniform_pm1', 'initial_state': 'reference',
        'name': 'as_printed'}
    assert DEFAULT.changes_from(AS_PRINTED) == {'alpha_integral': 'inside'}
    assert DEFAULT.name == 'default' and _parse([]) == DEFAULT


@pytest.mark.parametrize('values, match', [
    ({'gl_memory': 0}, 'gl_memory'), ({'gl_memory': 'some'}, 'gl_memory'),
    ({'gl_memory': True}, 'gl_memory'), ({'alpha_integral': 'middle'}, 'alpha_integral'),
    ({'output_metric': 'y'}, 'output_metric'), ({'noise_hold': 0.0}, 'noise_hold'),
    ({'noise_hold': float('nan')}, 'noise_hold'), ({'noise_law': 'gauss'}, 'noise_law'),
    ({'initial_state': 'rest'}, 'initial_state'), ({'colour': 1}, 'unknown reading key'),
])
def test_invalid_values_are_named(values: dict, match: str) -> None:
    """Every invalid key or value raises ReadingError naming it."""
    with pytest.raises(ReadingError, match=match):
        Reading.from_mapping(values)


def test_full_memory_and_hold_steps() -> None:
    """'full' memory spans the episode; the noise hold converts to steps only on the h grid."""
    r = Reading(gl_memory='FULL', noise_hold=0.1)
    assert r.gl_memory == 'full' and r.memory_samples(10_000) == 10_000
    assert Reading(gl_memory=1000).memory_samples(10_000) == 1000
    assert r.noise_hold_steps(1e-3) == 100 and AS_PRINTED.noise_hold_steps(1e-3) == 1
    with pytest.raises(ReadingError, match='multiple'):
        Reading(noise_hold=0.0015).noise_hold_steps(1e-3)


def test_cli_file_then_sets(tmp_path: Path) -> None:
    """--reading FILE then --set KEY=VALUE (later wins); the file may nest under 'reading:'."""
    f = tmp_path / 'r.yaml'
    f.write_text('reading:\n  gl_memory: 1000\n  noise_hold: 0.01\n  name: long\n')
    r = _parse(['--reading', str(f), '--set', 'alpha_integral=inside', '--set', 'gl_memory=full'])
    assert (r.gl_memory, r.noise_hold, r.alpha_integral, r.name) == ('full', 0.01, 'inside',
                                                                    'long')
    assert r.changes_from(AS_PRINTED) == {'gl_memory': 'full', 'noise_hold': 0.01,
                                          'alpha_integral': 'inside'}
    f.write_text('gl_memory: 1000\n')  # keys the file leaves out keep the default's
    assert _parse(['--reading', str(f)]).changes_from(DEFAULT) == {'gl_memory': 1000}


@pytest.mark.parametrize('argv, match', [
    (['--set', 'gl_memory'], 'KEY=VALUE'), (['--set', 'speed=3'], 'unknown key'),
    (['--set', 'gl_memory=ten'], 'integer'), (['--set', 'noise_hold=slow'], 'time'),
])
def test_bad_cli_values(argv: list[str], match: str) -> None:
    """Malformed --set options are ReadingErrors that say what was expected."""
    with pytest.raises(ReadingError, match=match):
        _parse(argv)


def test_help_lists_every_key() -> None:
    """--help explains every reading key."""
    p = argparse.ArgumentParser()
    add_reading_arguments(p)
    text = p.format_help()
    for key in READING_HELP:
        assert key in text
    assert set(READING_HELP) | {'name'} == set(AS_PRINTED.to_dict())


def test_simulation_config_maps_memory_and_initial_state() -> None:
    """gl_memory and initial_state reach ControllerConfig.memory and SimulationConfig."""
    from fost_study.readings import simulation_config

    c = simulation_config(AS_PRINTED.with_values(gl_memory=1000, initial_state='zero'),
                          study='tracking', controller='fofpid')
    assert (c.controller.memory, c.initial_state, c.controller.controller_type.value) == (
        1000, 'zero', 'fofpid')
    full = simulation_config(AS_PRINTED.with_values(gl_memory='full'), study='tracking',
                             duration=0.25)
    assert full.controller.memory == 250  # every sample of a 0.25 s episode at 1 ms


def test_simulation_config_refuses_what_it_cannot_compute(monkeypatch: pytest.MonkeyPatch) -> None:
    """A key the simulator has no field for is refused unless at the value it computes."""
    from fost_study import readings as rd

    monkeypatch.setitem(rd.SIMULATOR_OPTIONS, 'noise_law',
                        rd.SimulatorOption('no_such_field', 'uniform_pm1', ('noise',)))
    other = AS_PRINTED.with_values(noise_law='uniform_01')
    with pytest.raises(ReadingError, match='noise_law .* not supported by this simulator'):
        rd.simulation_config(other, study='noise')
    with pytest.raises(ReadingError, match='not supported'):
        rd.simulation_config(other)  # every study
    assert rd.simulation_config(other, study='tracking').initial_state == 'reference'
    assert 'noise_law' not in rd.unsupported(AS_PRINTED, 'noise')


def test_set_names_the_reading_by_its_changes() -> None:
    """--set names the reading after its changes to the default; as printed is 'as_printed'."""
    assert _parse(['--set', 'gl_memory=1000', '--set', 'initial_state=zero']).name == \
        'gl_memory=1000+initial_state=zero'
    assert _parse([]).name == 'default'
    assert _parse(['--set', 'alpha_integral=outside']) == AS_PRINTED


@pytest.mark.parametrize('text, match', [
    ('colour: 1\n', r"--reading '.*r\.yaml': unknown reading key\(s\) \['colour'\]"),
    ('- gl_memory\n', 'expected a mapping'),
    ('alpha_integral: middle\n', 'alpha_integral'),
    ('gl_memory: [1\n', r"--reading '.*r\.yaml'"),
])
def test_bad_reading_files(tmp_path: Path, text: str, match: str) -> None:
    """A reading file with an unknown key, no mapping, a bad value or bad YAML names the file."""
    f = tmp_path / 'r.yaml'
    f.write_text(text)
    with pytest.raises(ReadingError, match=match):
        _parse(['--reading', str(f)])
