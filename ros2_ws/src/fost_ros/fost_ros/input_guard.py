"""Only the wired writers drive a node: the input guard of the plant, controller and stages.

A node constructs one :class:`InputGuard` after its subscriptions, registers each input
(:meth:`InputGuard.watch`) and passes every received message through
:meth:`InputGuard.admit` before acting on it; its outputs go through :attr:`InputGuard.signer`.
Parameters (read-only, declared here):

``allowed_writers`` (string array)
    Node names that may publish on the node's inputs (the plan's wiring); empty: no check.
``auth_key_file`` (string)
    File holding the run key (hex, mode 0600; written next to the graph's parameters file).
    With a key the node tags its outputs and accepts a tagged input only when the tag verifies
    with the key of an allowed writer (:mod:`fost_ros.command_auth`). The key is read from a file,
    never declared as a parameter: parameter values are readable by any participant of the
    domain (``/parameter_events``, the parameter services).
``writer_policy``
    What a message that cannot be attributed to an allowed writer causes: ``reject`` (dropped
    and counted; the default with a key, where every genuine message is attributed by its tag)
    or ``stop`` (the node stops safely through its ``on_stop`` callback, with a reason naming
    the writer: the plant commands zero torque and ends the run FAILED; the default without a
    key, where attribution rests on the graph alone). ``auto`` picks that default.

Attribution per message: with a key, the tag; without one, the graph
(:class:`fost_ros.writers.WriterWatch`: a message received while the matched publishers are
exactly the identified allowed writers). Counters (in ``~/counters``):
``rejected_unauthenticated`` (no tag, a forged tag, another writer's tag),
``rejected_unattributed`` (no key and an unexpected or unidentified writer on the topic),
``unexpected_writers`` (distinct unexpected writers seen). The first rejection of each kind and
every new unexpected writer is logged with the writer's node name.
"""

from __future__ import annotations

import os
import stat
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from fost_ros.command_auth import AuthError, Signer, Verifier, parse_run_key, writer_key
from fost_ros.params import descriptor
from fost_ros.runtime import steady_clock
from fost_ros.writers import WriterWatch, normalize_writer

__all__ = ['KINDS', 'LOCKSTEP_INPUT_QOS', 'POLICIES', 'InputGuard', 'read_key_file']

POLICIES = ('auto', 'reject', 'stop')
#: Message kinds of the inputs: tagged commands, tagged joint states, untaggable others.
KINDS = ('command', 'joint_state', 'other')
COUNTER_NAMES = ('rejected_unauthenticated', 'rejected_unattributed', 'unexpected_writers')
#: Stop after a matched writer stayed unnamed by the graph this long (s, policy stop).
UNIDENTIFIED_GRACE_S = 1.0
POLL_PERIOD_S = 0.1
#: Reader history of a lockstep input: deep, so that a flood from another writer on the topic
#: cannot overwrite the one genuine message in flight before the node takes it (with keep last
#: 10 it did, and the run stalled). Realtime inputs keep 10: there a backlog is stale data.
LOCKSTEP_INPUT_DEPTH = 1000
LOCKSTEP_INPUT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=LOCKSTEP_INPUT_DEPTH,
                                reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.VOLATILE)


def read_key_file(path: str) -> bytes | None:
    """Return the run key in ``path`` ('' -> None); ValueError if unreadable or not private."""
    if not path:
        return None
    p = Path(path)
    try:
        mode = p.stat().st_mode
        text = p.read_text(encoding='ascii').strip()
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f'auth_key_file = {path!r} cannot be read: {exc}') from None
    if mode & (stat.S_IRWXG | stat.S_IRWXO):
        raise ValueError(f'auth_key_file = {path!r} has mode {stat.S_IMODE(mode):o}; valid: '
                         'readable by its owner only (0600)')
    return parse_run_key(text)


@dataclass
class _Input:
    role: str
    topic: str
    kind: str
    watch: WriterWatch | None
    in_process: bool = False
    unidentified_since: float | None = None
    reported: set[str] = field(default_factory=set)


class InputGuard:
    """Writer checks of one node's inputs (see the module docstring).

    Parameters
    ----------
    node
        The rclpy node (parameters, graph, logger, timers).
    counters
        The node's :class:`fost_ros.counters.Counters`.
    on_stop : callable
        ``on_stop(reason)``: stop safely (called once, policy ``stop``).

    Raises
    ------
    ValueError
        An invalid ``writer_policy``, an unreadable or group/world-readable key file.

    """

    def __init__(self, node: Any, counters: Any, on_stop: Callable[[str], None]) -> None:
        self._node = node
        self._counters = counters
        self._on_stop = on_stop
        allowed = node.declare_parameter('allowed_writers', [''], descriptor(
            'Node names allowed to publish on this node\'s inputs (the wiring); empty: no '
            'check.', read_only=True)).value
        self.allowed: tuple[str, ...] = tuple(a for a in allowed if a)
        key_file = node.declare_parameter('auth_key_file', '', descriptor(
            'File with the per-run key (hex, mode 0600): tag the outputs, verify the inputs\' '
            "tags; '' = no tags.", read_only=True)).value
        policy = node.declare_parameter('writer_policy', 'auto', descriptor(
            "A message not attributable to an allowed writer: 'reject' it (counted) or 'stop' "
            "safely; 'auto' = reject with a key, stop without.", read_only=True,
            constraints='one of ' + ', '.join(POLICIES))).value
        if policy not in POLICIES:
            raise ValueError(f'writer_policy = {policy!r} is not one of {POLICIES}')
        run_key = read_key_file(str(key_file))
        self.signer = Signer(writer_key(run_key, node.get_name()) if run_key else None)
        self.verifier = (Verifier({normalize_writer(w): writer_key(run_key, w)
                                   for w in self.allowed})
                         if run_key is not None and self.allowed else None)
        self.policy = ('reject' if run_key is not None else 'stop') if policy == 'auto' \
            else policy
        self.enabled = bool(self.allowed)
        self.stopped = ''
        self._inputs: dict[str, _Input] = {}
        self._logged: set[str] = set()
        for name in COUNTER_NAMES:
            counters.inc(name, 0)
        self._timer = (node.create_timer(POLL_PERIOD_S, self.poll, clock=steady_clock())
                       if self.enabled else None)

    def watch(self, role: str, topic: str, subscription: Any | None, kind: str) -> None:
        """Register input ``role`` on ``topic`` (``subscription`` None: delivered in-process)."""
        if kind not in KINDS:
            raise ValueError(f'kind = {kind!r} is not one of {KINDS}')
        topic = (subscription.topic_name if subscription is not None
                 else self._node.resolve_topic_name(topic))
        watch = (WriterWatch(self._node, topic, self.allowed, subscription)
                 if self.enabled else None)
        self._inputs[role] = _Input(role, topic, kind, watch, in_process=subscription is None)

    def describe(self) -> str:
        """One line for the node's start-up log."""
        if not self.enabled:
            return 'writer checks off (no allowed_writers)'
        tags = 'tags verified' if self.verifier is not None else 'no tags'
        return f'allowed writers {list(self.allowed)}, {tags}, writer_policy {self.policy}'

    # ------------------------------------------------------------------ per message
    def admit(self, role: str, msg: Any) -> Any:
        """Return the message to act on (tagged CDR: the untagged CDR) or None (rejected).

        An input delivered in-process (registered without a subscription) is a call from a node
        of this process: it is not a topic's message, carries no tag and is admitted as is
        (until a stop).
        """
        if not self.enabled:
            return msg
        if self.stopped:
            return None
        inp = self._inputs[role]
        if inp.in_process:
            return msg
        if self.verifier is not None and inp.kind != 'other':
            if not isinstance(msg, (bytes, bytearray, memoryview)):
                from rclpy.serialization import serialize_message

                msg = serialize_message(msg)
            try:
                if inp.kind == 'command':
                    plain, _ = self.verifier.command(bytes(msg))
                else:
                    plain, _ = self.verifier.joint_state(bytes(msg))
            except AuthError as exc:
                self._reject(inp, exc.key, str(exc))
                return None
            return plain
        if inp.watch is None or inp.watch.clean():
            inp.unidentified_since = None
            return msg
        self._reject(inp, 'rejected_unattributed', 'received while a writer that is not '
                     'allowed is on the topic (no tag to tell the messages apart)')
        return None

    def _reject(self, inp: _Input, key: str, reason: str) -> None:
        self._counters.inc(key)
        report = inp.watch.report if inp.watch is not None else None
        if key not in self._logged:
            if inp.watch is not None:
                report = inp.watch.refresh()
            self._logged.add(key)
            writers = f'; {report.describe()}' if report is not None else ''
            self._node.get_logger().warning(
                f'rejected {inp.role} on {inp.topic!r} [{key}] (first of its kind; the next '
                f'are counted): {reason}{writers}')
        if inp.watch is not None:
            self._report_new(inp)
        self._counters.last_rejection = f'{key}: {inp.role}: {reason}'
        if self.policy == 'stop':
            self._check_stop(inp, force=key == 'rejected_unauthenticated')

    # ------------------------------------------------------------------ graph
    def poll(self) -> None:
        """Timer: re-read the graph of every input; log new unexpected writers, maybe stop."""
        if self.stopped:
            return
        for inp in self._inputs.values():
            if inp.watch is None:
                continue
            report = inp.watch.poll()
            self._report_new(inp)
            if self.policy == 'stop' and inp.watch.subscription is not None \
                    and not report.clean:
                self._check_stop(inp)

    def _report_new(self, inp: _Input) -> None:
        """Count and log the unexpected writers of ``inp`` not reported yet."""
        assert inp.watch is not None
        for name in sorted(inp.watch.seen_unexpected - inp.reported):
            inp.reported.add(name)
            self._counters.inc('unexpected_writers')
            reach = ('' if inp.watch.subscription is not None else
                     ' (input delivered in-process: it cannot reach this node)')
            self._node.get_logger().warning(
                f'unexpected writer {name} on {inp.topic!r} ({inp.role}); allowed '
                f'{list(self.allowed)}; writer_policy {self.policy}{reach}')
            self._counters.last_rejection = f'unexpected_writers: {name} on {inp.topic}'

    def _check_stop(self, inp: _Input, force: bool = False) -> None:
        watch = inp.watch
        if watch is None or self.stopped:
            return
        report = watch.refresh() if force else watch.report  # name the writer if it can
        now = time.monotonic()
        if report.unexpected or force:
            self._stop(f'{report.describe()}; {inp.role} not attributable to an allowed writer')
        elif report.unidentified:
            if inp.unidentified_since is None:
                inp.unidentified_since = now
            elif now - inp.unidentified_since > UNIDENTIFIED_GRACE_S:
                self._stop(f'{report.describe()} for more than {UNIDENTIFIED_GRACE_S:g} s')
        else:
            inp.unidentified_since = None

    def _stop(self, reason: str) -> None:
        self.stopped = f'stopped by writer_policy = stop: {reason}'
        self._node.get_logger().error(self.stopped)
        self._counters.last_rejection = self.stopped
        self._on_stop(self.stopped)

    def summary(self) -> str:
        """Return '' or a clause for a failure detail: what was rejected, from which writers."""
        if not self.enabled:
            return ''
        n = sum(self._counters.get(k) for k in ('rejected_unauthenticated',
                                                 'rejected_unattributed'))
        seen = sorted({w for i in self._inputs.values() if i.watch is not None
                       for w in i.watch.seen_unexpected})
        if not n and not seen:
            return ''
        return (f'; meanwhile {n} message(s) not attributable to an allowed writer were rejected '
                f'on the inputs of this node (unexpected writers {seen}): a flood of them can '
                'delay genuine messages')

    def inputs(self) -> Sequence[str]:
        """Return the registered input roles."""
        return tuple(self._inputs)


def write_private(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` readable by its owner only (mode 0600, set before writing)."""
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    os.fchmod(fd, 0o600)
    with os.fdopen(fd, 'w', encoding='ascii') as f:
        f.write(text)
