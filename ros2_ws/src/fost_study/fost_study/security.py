"""The graph's SROS2 policy: one enclave per node, rights exactly as the plan wires it.

:func:`sros2_policy` is the SROS2 access-control policy of a plan: one enclave per node
(``/fost/<node>``), publish and subscribe rights exactly as the wiring, plus what every rclpy
node needs (``rosout``, parameters, ``/clock``). ``python -m fost_study.security DIR`` writes
the policies of the studies' graphs and the governance document to ``DIR`` (the files under
``docker/sros2/``; a test keeps them equal to the plans). The writers each node may hear and
the run key are :mod:`fost_study.writer_wiring` (re-exported here).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any
from xml.sax.saxutils import escape

from fost_study.graph_plan import GraphOptions, plan_graph
from fost_study.writer_wiring import GUARDED, use_run_key, wire_writers, write_run_key

__all__ = ['ENCLAVE_ROOT', 'GOVERNANCE', 'GUARDED', 'POLICY_GRAPHS', 'sros2_policy',
           'use_run_key', 'wire_writers', 'write_run_key']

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
