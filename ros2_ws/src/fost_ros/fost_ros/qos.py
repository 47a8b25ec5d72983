"""The QoS profiles of the graph (``docs/design.md``, "Transport")."""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

#: The lockstep data path (joint states, reference, commands): reliable, keep last 10, volatile.
#: Lockstep never has more than one message in flight per topic, so nothing is ever dropped.
QOS_DATA = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


#: Publishers of the data path: the same, with a deep writer history. Nodes in the loop never
#: have more than one message in flight, but a passive reader (a recorder, a test's capture) may
#: fall behind a fast lockstep run; a reliable writer re-sends only what its history still
#: holds, so 1000 samples (1 s at 1 kHz) let such a reader catch up without losing any.
QOS_DATA_PUB = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)


#: ``/clock``: reliable as well (the reference node is driven by it in lockstep).
QOS_CLOCK = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


#: ``/plant/status`` and ``~/counters``: latched (transient local, last message kept).
QOS_LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
