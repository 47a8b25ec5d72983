"""In-process wiring: an :class:`Outlet` is a publisher plus in-process sinks.

Used by the composing container (``docs/design.md``, "Composition").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from fost_ros.cdr import is_cdr


class Outlet:
    """A publisher plus in-process sinks: how a node emits a message.

    Standalone, an outlet is just its publisher. In a composed process (``graph_container``)
    with intra-process delivery, the container connects another node's input handler with
    :meth:`connect`; :meth:`publish` then calls it directly (no serialisation, no executor
    round trip) and still publishes on the topic for recorders and other processes. The
    receiving node must then not subscribe to that topic itself (its ``wired_inputs``). While
    sinks are connected, the DDS write is skipped when the topic has no subscriber (nobody could
    observe it; a recorder or another process subscribing makes it happen again).

    A node may also publish serialized bytes (:meth:`publish_cdr`, what the arm_sim nodes do:
    rclpy's message conversion costs several times the DDS write). Sinks connected with
    ``raw=True`` accept CDR bytes *or* message objects and get what was published; the others
    get a message object (built once per publish by the ``build`` callable, or deserialized).
    A ``sign`` callable (the node's authentication tag, :mod:`fost_ros.command_auth`) applies
    to the topic's copy only, and only when it is written: an in-process sink is a function
    call no other process can make, so it gets the untagged CDR and its node does not verify
    it (:meth:`fost_ros.input_guard.InputGuard.admit`).

    Convention for in-process delivery: a producer never mutates a message (or a field
    object) it has published; a sink that keeps something past its call copies it unless the
    producer documents fresh objects.
    """

    def __init__(self, publisher: Any) -> None:
        self.publisher = publisher
        self._sinks: list[Callable[[Any], None]] = []
        self._raw: list[bool] = []

    @property
    def connected(self) -> bool:
        """True when in-process sinks are connected."""
        return bool(self._sinks)

    @property
    def observed(self) -> bool:
        """True when anything reads what is published: an in-process sink or a subscription."""
        return bool(self._sinks) or self.publisher.get_subscription_count() > 0

    def connect(self, sink: Callable[[Any], None], *, raw: bool = False) -> None:
        """Deliver every published message to ``sink`` in-process as well."""
        self._sinks.append(sink)
        self._raw.append(bool(raw))

    def _to_topic(self, msg: Any, sign: Callable[[bytes], bytes] | None = None) -> None:
        # With in-process sinks the DDS copy only serves other subscribers (a recorder, another
        # process): skip the write (tens of microseconds) and its tag while there are none.
        if not self._sinks or self.publisher.get_subscription_count() > 0:
            self.publisher.publish(msg if sign is None else sign(msg))

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` (a message object or CDR bytes) on the topic, then to the sinks."""
        self._to_topic(msg)
        if self._sinks:
            obj = None
            for sink, raw in zip(self._sinks, self._raw, strict=True):
                if raw or not is_cdr(msg):
                    sink(msg)
                else:
                    if obj is None:
                        from rclpy.serialization import deserialize_message

                        obj = deserialize_message(bytes(msg), self.publisher.msg_type)
                    sink(obj)

    def publish_cdr(self, data: bytes, build: Callable[[], Any] | None = None,
                    sign: Callable[[bytes], bytes] | None = None) -> None:
        """Publish CDR bytes; raw sinks get them, the others ``build()`` (once).

        ``sign(data)`` is what the topic gets, computed only when the topic is written.
        """
        self._to_topic(data, sign)
        if self._sinks:
            obj = None
            for sink, raw in zip(self._sinks, self._raw, strict=True):
                if raw:
                    sink(data)
                else:
                    if obj is None:
                        if build is not None:
                            obj = build()
                        else:
                            from rclpy.serialization import deserialize_message

                            obj = deserialize_message(data, self.publisher.msg_type)
                    sink(obj)
