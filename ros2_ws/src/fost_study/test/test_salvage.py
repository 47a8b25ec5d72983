"""Salvage of killed recordings, without ROS: bags cut the way a SIGKILL leaves them.

A bag is written with :class:`fost_study.bag_writer.DurableWriter` (std_msgs/String and a
stamped sensor_msgs/JointState from the rosbags typestore), flushed part way, and its storage
copied as it is on disk at that moment (MCAP: plus a torn record, as a kill inside ``write``
leaves it; SQLite3: the ``.db3`` and its ``-wal``). :func:`fost_study.salvage.salvage_bag` must
return exactly the flushed messages, in a bag rosbags reads back, and report the rest missing.
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

pytest.importorskip('rosbags')
pytest.importorskip('mcap')

from fost_study.bag_writer import DurableWriter  # noqa: E402
from fost_study.salvage import SalvageError, salvage_bag  # noqa: E402
from rosbags.highlevel import AnyReader  # noqa: E402
from rosbags.rosbag2 import StoragePlugin  # noqa: E402
from rosbags.typesys import Stores, get_typestore  # noqa: E402

TS = get_typestore(Stores.ROS2_JAZZY)
H_NS = 1_000_000


def _js(k: int) -> bytes:
    JointState = TS.types['sensor_msgs/msg/JointState']
    Header = TS.types['std_msgs/msg/Header']
    Time = TS.types['builtin_interfaces/msg/Time']
    import numpy as np

    sec, nsec = divmod(k * H_NS, 10**9)
    msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id=''),
                     name=['joint1'], position=np.array([k * 1e-3]), velocity=np.array([0.0]),
                     effort=np.array([0.0]))
    return bytes(TS.serialize_cdr(msg, 'sensor_msgs/msg/JointState'))


def _text(s: str) -> bytes:
    return bytes(TS.serialize_cdr(TS.types['std_msgs/msg/String'](data=s), 'std_msgs/msg/String'))


def killed_bag(tmp: Path, plugin: StoragePlugin, flushed: int, after: int) -> Path:
    """Return a bag dir as on disk after ``flushed`` flushed steps and ``after`` unflushed."""
    src = tmp / 'live'
    w = DurableWriter(src, storage_plugin=plugin)
    w.open()
    js = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=TS)
    txt = w.add_connection('/note', 'std_msgs/msg/String', typestore=TS)
    for k in range(flushed + after):
        w.write(js, 10**9 + k * H_NS, _js(k))
        w.write(txt, 10**9 + k * H_NS, _text(f'step {k}'))
        if k == flushed - 1:
            w.flush()
            killed = tmp / 'killed'
            killed.mkdir()
            for f in src.iterdir():
                shutil.copyfile(f, killed / f.name)
    if flushed == 0:
        killed = tmp / 'killed'
        killed.mkdir()
        for f in src.iterdir():
            shutil.copyfile(f, killed / f.name)
    w.close()
    (killed / 'run_config.json').write_text(json.dumps({'duration': 1.0, 'h': 1e-3}))
    (killed / 'recorder.json').write_text(json.dumps({'flush_period': 0.5}))
    return killed


def read_back(bag: Path) -> dict[str, list]:
    """Topic -> decoded messages (rosbags, definitions from the bag)."""
    out: dict[str, list] = {}
    with AnyReader([bag]) as reader:
        for c in reader.connections:
            out.setdefault(c.topic, [])
        for conn, _t, raw in reader.messages():
            out[conn.topic].append(reader.deserialize(raw, conn.msgtype))
    return out


@pytest.mark.parametrize('plugin', [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_salvage_returns_exactly_the_flushed_messages(tmp_path: Path,
                                                      plugin: StoragePlugin) -> None:
    """300 flushed steps and 50 unflushed: 300 of each topic come back, stamps and data intact."""
    killed = killed_bag(tmp_path, plugin, 300, 50)
    assert not (killed / 'metadata.yaml').exists()
    if plugin == StoragePlugin.MCAP:  # a kill inside write(): a record cut short at the end
        (mcap,) = killed.glob('*.mcap')
        with mcap.open('ab') as f:
            f.write(b'\x06' + (5000).to_bytes(8, 'little') + b'\x00' * 100)
    report = salvage_bag(killed, tmp_path / 'fixed')
    msgs = read_back(tmp_path / 'fixed')
    assert report.counts() == {'/joint_states': 300, '/note': 300}
    assert [m.position[0] for m in msgs['/joint_states']] == [k * 1e-3 for k in range(300)]
    assert [m.data for m in msgs['/note']][-1] == 'step 299'
    js = report.topics['/joint_states']
    assert (js.first_stamp_ns, js.last_stamp_ns) == (0, 299 * H_NS)
    assert (js.first_ns, js.last_ns) == (10**9, 10**9 + 299 * H_NS)
    assert report.discarded_bytes == (109 if plugin == StoragePlugin.MCAP else 0)
    text = report.text()
    assert '/joint_states (sensor_msgs/msg/JointState): 300' in text
    assert 'flush_period = 0.5 s' in text
    assert '/joint_states stamps 0.300000000 .. 1.000000000 s (701 of 1001 states)' in text
    assert json.loads((tmp_path / 'fixed' / 'run_config.json').read_text())['h'] == 1e-3


@pytest.mark.parametrize('plugin', [StoragePlugin.MCAP, StoragePlugin.SQLITE3])
def test_definitions_survive_a_kill_before_any_flush(tmp_path: Path,
                                                     plugin: StoragePlugin) -> None:
    """Killed before its first flush: no message, but both connections with their types."""
    killed = killed_bag(tmp_path, plugin, 0, 20)
    report = salvage_bag(killed, tmp_path / 'fixed')
    assert report.counts() == {'/joint_states': 0, '/note': 0}
    with AnyReader([tmp_path / 'fixed']) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        digests = {c.topic: c.digest for c in reader.connections}
    assert types == {'/joint_states': 'sensor_msgs/msg/JointState', '/note': 'std_msgs/msg/String'}
    assert digests['/note'] == TS.hash_rihs01('std_msgs/msg/String')


def test_complete_bag_salvages_to_the_same_messages(tmp_path: Path) -> None:
    """A closed bag is copied whole and nothing is reported missing."""
    w = DurableWriter(tmp_path / 'bag', storage_plugin=StoragePlugin.MCAP)
    w.open()
    c = w.add_connection('/joint_states', 'sensor_msgs/msg/JointState', typestore=TS)
    for k in range(10):
        w.write(c, k, _js(k))
    w.close()
    report = salvage_bag(tmp_path / 'bag', tmp_path / 'fixed')
    assert report.was_complete and report.total == 10 and not report.missing
    with pytest.raises(SalvageError, match='exists already'):
        salvage_bag(tmp_path / 'bag', tmp_path / 'fixed')


def test_message_compressed_sqlite_is_salvaged_uncompressed(tmp_path: Path) -> None:
    """SQLite3 with zstd per message (the recorder's compression:=zstd): plain CDR comes back."""
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    w = DurableWriter(tmp_path / 'bag', storage_plugin=StoragePlugin.SQLITE3)
    w.set_compression(CompressionMode.MESSAGE, CompressionFormat.ZSTD)
    w.open()
    c = w.add_connection('/note', 'std_msgs/msg/String', typestore=TS)
    for k in range(5):
        w.write(c, k, _text(f'm{k}'))
    w.flush()
    killed = tmp_path / 'killed'
    killed.mkdir()
    for f in (tmp_path / 'bag').iterdir():
        shutil.copyfile(f, killed / f.name)
    w.close()
    salvage_bag(killed, tmp_path / 'fixed')
    assert [m.data for m in read_back(tmp_path / 'fixed')['/note']] == [f'm{k}' for k in range(5)]
