"""The writers each node of a plan may hear, the per-run key, and the graph's SROS2 policy.

* :func:`wire_writers` sets every node's ``allowed_writers`` to the nodes the plan wires to its
  inputs (:func:`fost_study.graph_container.plan_graph` calls it): the writers of the topics in
  :attr:`NodeSpec.inputs`, plus ``recorder`` for a plant with a ``recorder_window``.
* :func:`write_run_key` writes a fresh run key (mode 0600) next to the graph's parameters file
  and points every node's ``auth_key_file`` at it (``scripts/run_graph``, ``graph_container``);
  :func:`use_run_key` points the nodes of another process of the same graph at that key.
* :func:`sros2_policy` is the SROS2 access-control policy of a plan: one enclave per node
  (``/fost/<node>``), publish and subscribe rights exactly as the wiring, plus what every rclpy
  node needs (``rosout``, parameters, ``/clock``). ``python -m fost_study.security DIR`` writes
  the policies of the studies' graphs and the governance document to ``DIR`` (the files under
  ``docker/sros2/``; a test keeps them equal to the plans).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from fost_ros.command_auth import new_run_key
from fost_ros.input_guard import LOCKSTEP_INPUT_DEPTH, write_private

__all__ = ['ENCLAVE_ROOT', 'GOVERNANCE', 'POLICY_GRAPHS', 'sros2_policy', 'use_run_key',
           'wire_writers', 'write_run_key']

#: Enclave of node ``n``: ``/fost/n``.
ENCLAVE_ROOT = '/fost'
#: Policy file name -> GraphOptions keywords of the graph it covers.
POLICY_GRAPHS: dict[str, dict[str, Any]] = {
    'tracking': {'study': 'tracking'},
    'input_disturbance': {'study': 'input_disturbance', 'magnitude': 1.0},
    'output_disturbance': {'study': 'output_disturbance', 'magnitude': 0.1},
    'noise': {'study': 'noise', 'magnitude': 0.01},
    'all_stages': {'study': 'tracking', 'all_stages': True},
}
_SERVICES = ('describe_parameters', 'get_parameter_types', 'get_parameters',
             'list_parameters', 'set_parameters', 'set_parameters_atomically',
             'get_type_description')
#: Services of a node beyond every rclpy node's.
_OWN_SERVICES = {'fost_controller': ('reset',)}


#: The nodes that check their writers (``fost_ros.input_guard``): the loop's data path. The
#: visualisation-side nodes (state publisher, recorder) command nothing and are not checked.
GUARDED = frozenset({'plant', 'fost_controller', 'reference', 'disturbance', 'noise'})


def wire_writers(specs: Sequence[Any]) -> None:
    """Set ``allowed_writers`` of every spec to the producers of its input topics.

    In lockstep the controller's input subscriptions also get a deep reader history
    (``qos_overrides``, :data:`fost_ros.input_guard.LOCKSTEP_INPUT_DEPTH`; the plant chooses its
    own from its mode): a flood from another writer must not displace the message in flight.
    """
    lockstep = any(s.name == 'plant' and s.parameters.get('mode') == 'lockstep' for s in specs)
    for s in specs:
        if s.name not in GUARDED:
            continue
        if lockstep and s.name == 'fost_controller':
            for topic in s.inputs.values():
                s.parameters[f'qos_overrides.{topic}.subscription.depth'] = LOCKSTEP_INPUT_DEPTH
        writers = {p.name for p in specs for t in p.outputs.values()
                   if p is not s and t in s.inputs.values()}
        if s.name == 'plant' and s.parameters.get('recorder_window'):
            writers.add('recorder')
        s.parameters['allowed_writers'] = sorted(writers)


def write_run_key(specs: Sequence[Any], directory: Path) -> Path:
    """Write a new run key to ``directory/run.key`` (0600); point the specs' nodes at it."""
    path = Path(directory) / 'run.key'
    write_private(path, new_run_key() + '\n')
    use_run_key(specs, path)
    return path


def use_run_key(specs: Sequence[Any], path: Path) -> None:
    """Point the guarded nodes of ``specs`` at the run key ``path`` (their ``auth_key_file``).

    A graph whose nodes run in several processes shares one key: each process's nodes are
    pointed at the file its launcher wrote (``graph_container --auth-key-file``).
    """
    for s in specs:
        if s.name in GUARDED:
            s.parameters['auth_key_file'] = str(path)


def _topic(name: str) -> str:
    return escape(name.lstrip('/'))


def node_topics(spec: Any) -> tuple[list[str], list[str]]:
    """Return ``(published, subscribed)``: the absolute topics of a node (data and support)."""
    pub = set(spec.outputs.values()) | {f'/{spec.name}/counters', '/rosout', '/parameter_events'}
    sub = set(spec.inputs.values()) | {'/parameter_events'}
    if spec.name == 'plant':
        pub.add('/plant/status')
        if spec.parameters.get('recorder_window'):
            sub.add('/recorder/progress')
    if spec.parameters.get('use_sim_time'):
        sub.add('/clock')
    return sorted(pub), sorted(sub)


def recorder_topics(specs: Sequence[Any]) -> tuple[list[str], list[str]]:
    """Return ``(published, subscribed)`` of ``recorder_node`` recording the plan ``specs``."""
    pub = {'/recorder/progress', '/recorder/counters', '/rosout', '/parameter_events'}
    sub = ({t for s in specs for t in s.outputs.values()} | {f'/{s.name}/counters' for s in specs}
           | {'/plant/status', '/parameter_events', '/clock'})
    return sorted(pub), sorted(sub)


def sros2_policy(specs: Sequence[Any], recorder: bool = True) -> str:
    """Return the SROS2 policy (XML, version 0.2.0) of a plan: one enclave per node.

    ``recorder`` adds the enclave of ``recorder_node`` (``scripts/run_graph --record``).
    """
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', '<policy version="0.2.0">',
             '  <enclaves>']
    rights = [(s.name, *node_topics(s)) for s in specs]
    if recorder:
        rights.append(('recorder', *recorder_topics(specs)))
    for name, pub, sub in rights:
        services = _SERVICES + _OWN_SERVICES.get(name, ())
        lines += [f'    <enclave path="{ENCLAVE_ROOT}/{name}">', '      <profiles>',
                  f'        <profile ns="/" node="{escape(name)}">',
                  '          <topics publish="ALLOW">']
        lines += [f'            <topic>{_topic(t)}</topic>' for t in pub]
        lines += ['          </topics>', '          <topics subscribe="ALLOW">']
        lines += [f'            <topic>{_topic(t)}</topic>' for t in sub]
        lines += ['          </topics>', '          <services reply="ALLOW">']
        lines += [f'            <service>~{srv}</service>' for srv in services]
        lines += ['          </services>', '        </profile>', '      </profiles>',
                  '    </enclave>']
    lines += ['  </enclaves>', '</policy>', '']
    return '\n'.join(lines)


#: DDS Security governance: no unauthenticated participant joins, discovery and data encrypted.
GOVERNANCE = """<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>232</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"""


def policy_files() -> dict[str, str]:
    """File name -> content of ``docker/sros2/`` (the policies and the governance)."""
    from fost_study.graph_container import GraphOptions, plan_graph

    out = {f'policy.{name}.xml': sros2_policy(plan_graph(GraphOptions(**kw)))
           for name, kw in POLICY_GRAPHS.items()}
    out['governance.xml'] = GOVERNANCE
    return out


def main(argv: list[str] | None = None) -> int:
    """Write :func:`policy_files` into a directory (``python -m fost_study.security DIR``)."""
    p = argparse.ArgumentParser(prog='fost_study.security', description=__doc__.split('\n')[0])
    p.add_argument('directory', type=Path)
    ns = p.parse_args(argv)
    ns.directory.mkdir(parents=True, exist_ok=True)
    for name, text in policy_files().items():
        (ns.directory / name).write_text(text, encoding='utf8')
        print(ns.directory / name)
    return 0


if __name__ == '__main__':
    sys.exit(main())
