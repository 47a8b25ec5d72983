"""The plan's writer wiring, the per-run key files, and the shipped SROS2 policies.

* ``allowed_writers`` of every node of :func:`plan_graph` is the set of nodes the plan wires to
  its inputs, written out here by hand for the tracking and the full graph;
* ``scripts/run_graph`` writes the parameters file and the run key readable by the owner only;
* ``docker/sros2/`` holds exactly what :func:`fost_study.security.policy_files` generates, and in
  every policy each data topic may be published only by the node the plan has publish it and
  subscribed only by the nodes the plan has read it.
"""

from __future__ import annotations

import argparse
import stat
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

pytest.importorskip('rclpy')
from fost_study.graph_container import GraphOptions, plan_graph  # noqa: E402
from fost_study.security import (  # noqa: E402
    ENCLAVE_ROOT,
    POLICY_GRAPHS,
    policy_files,
    write_run_key,
)

ROOT = Path(__file__).resolve().parents[4]
SROS2 = ROOT / 'docker' / 'sros2'


def _allowed(opts: GraphOptions) -> dict[str, list[str]]:
    return {s.name: s.parameters['allowed_writers'] for s in plan_graph(opts)
            if 'allowed_writers' in s.parameters}  # the loop's nodes; not the state publisher


def test_tracking_graph_writers() -> None:
    """Tracking: the plant hears the controller, the controller the plant and the reference."""
    assert _allowed(GraphOptions(study='tracking')) == {
        'reference': ['plant'], 'fost_controller': ['plant', 'reference'],
        'plant': ['fost_controller']}


def test_full_graph_writers() -> None:
    """All stages: each node hears its upstream stages (the disturbance drives the plant)."""
    assert _allowed(GraphOptions(study='noise', magnitude=0.01, all_stages=True)) == {
        'reference': ['plant'], 'disturbance': ['fost_controller', 'plant'],
        'noise': ['disturbance', 'reference'], 'fost_controller': ['noise', 'reference'],
        'plant': ['disturbance']}


def test_recorder_may_report_progress() -> None:
    """A plant waiting for a recorder also hears the recorder (its /recorder/progress)."""
    assert _allowed(GraphOptions(record='/tmp/bag'))['plant'] == ['fost_controller', 'recorder']


def test_run_key_and_params_file_are_private(tmp_path: Path) -> None:
    """run_graph's parameters file and run key are mode 0600; every node points at the key."""
    from fost_study.run_graph import build_children

    args = argparse.Namespace(composed=False, intra_process=False, exe=None,
                              deployment='separate')
    _, specs = build_children(args, GraphOptions(study='tracking'), tmp_path)
    for name in ('params.yaml', 'run.key'):
        assert stat.S_IMODE((tmp_path / name).stat().st_mode) == 0o600, name
    key = (tmp_path / 'run.key').read_text().strip()
    assert len(bytes.fromhex(key)) == 32
    assert {s.parameters.get('auth_key_file') for s in specs} == {str(tmp_path / 'run.key')}
    assert key not in (tmp_path / 'params.yaml').read_text()


def test_each_run_gets_a_new_key(tmp_path: Path) -> None:
    """Two runs never share a key."""
    specs = plan_graph(GraphOptions())
    (tmp_path / 'a').mkdir()
    (tmp_path / 'b').mkdir()
    a = write_run_key(specs, tmp_path / 'a').read_text()
    b = write_run_key(specs, tmp_path / 'b').read_text()
    assert a != b


def test_shipped_sros2_files_are_the_generated_ones() -> None:
    """docker/sros2/ equals policy_files() (regenerate: python -m fost_study.security DIR)."""
    files = policy_files()
    assert sorted(p.name for p in SROS2.glob('*.xml')) == sorted(files)
    for name, text in files.items():
        assert (SROS2 / name).read_text() == text, name


def _rights(path: Path) -> dict[str, tuple[set[str], set[str]]]:
    out = {}
    for enclave in ET.parse(path).getroot().iter('enclave'):
        profile = enclave.find('profiles/profile')
        assert profile is not None
        assert enclave.get('path') == f"{ENCLAVE_ROOT}/{profile.get('node')}"
        pub = {'/' + t.text for ts in profile.findall("topics[@publish='ALLOW']")
               for t in ts if t.text}
        sub = {'/' + t.text for ts in profile.findall("topics[@subscribe='ALLOW']")
               for t in ts if t.text}
        out[profile.get('node')] = (pub, sub)
    return out


@pytest.mark.parametrize('name', sorted(POLICY_GRAPHS))
def test_policy_rights_follow_the_wiring(name: str) -> None:
    """Each topic: publishable by its producer only, readable by its consumers only."""
    specs = plan_graph(GraphOptions(**POLICY_GRAPHS[name]))
    rights = _rights(SROS2 / f'policy.{name}.xml')
    assert set(rights) == {s.name for s in specs} | {'recorder'}
    for s in specs:
        for topic in s.outputs.values():
            writers = {n for n, (pub, _) in rights.items() if topic in pub}
            readers = {n for n, (_, sub) in rights.items() if topic in sub} - {'recorder'}
            assert writers == {s.name}, topic
            want = {c.name for c in specs if topic in c.inputs.values()
                    or (topic == '/clock' and c.parameters.get('use_sim_time'))}
            assert readers == want, topic
    commands = [t for s in specs for t in s.inputs.values() if 'commands' in t]
    plant_pub, plant_sub = rights['plant']
    assert not plant_pub & set(commands)  # the plant can never command itself
    assert set(commands) & plant_sub
