"""Recover the flushed messages of a killed recording into a complete, readable bag.

A recorder killed with SIGKILL leaves a bag directory without ``metadata.yaml``; its storage
holds what the recorder had flushed (:mod:`fost_study.bag_writer`): for MCAP the header, the
schema and channel records and every complete chunk, then possibly a partial record cut by the
kill; for SQLite3 a ``.db3`` plus its ``-wal`` file, whose committed transactions SQLite
replays when the database is opened (a torn last frame is ignored).

:func:`salvage_bag` reads that (the original is not modified: SQLite3 files are copied to a
temporary directory first), writes every recovered message to a new bag (same storage,
uncompressed, same connections, definitions, RIHS01 hashes and QoS, ``run_config`` in
``custom_data``) and returns a :class:`SalvageReport`: messages per topic with their time
ranges, the bytes discarded at the end, and what is missing: everything the recorder received
after the last recovered message (at most its ``flush_period`` before it died, as written to
``recorder.json``); for a run whose ``run_config`` has ``duration`` and ``h``, the
``/joint_states`` stamps that were never recovered.
"""

from __future__ import annotations

import json
import shutil
import sqlite3
import struct
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import Any

from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Schema
from mcap.stream_reader import breakup_chunk
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.metadata import parse_qos
from rosbags.rosbag2.storage_mcap import DECOMPRESSORS

from fost_study.bag_writer import RECORDER_INFO

__all__ = ['RECORDER_INFO', 'SalvageError', 'SalvageReport', 'TopicSalvage', 'salvage_bag',
           'salvage_main']


_MAGIC = b'\x89MCAP0\r\n'
_ZSTD_MAGIC = b'\x28\xb5\x2f\xfd'
_NS = 1_000_000_000


class SalvageError(ValueError):
    """The source is not a bag directory with readable storage, or the output exists."""


@dataclass
class TopicSalvage:
    """What was recovered of one topic (times in ns: bag receive time, header stamp)."""

    topic: str
    msgtype: str
    count: int = 0
    first_ns: int | None = None
    last_ns: int | None = None
    first_stamp_ns: int | None = None
    last_stamp_ns: int | None = None

    def add(self, t_ns: int, stamp_ns: int | None) -> None:
        """Count one message received at ``t_ns`` (header stamp ``stamp_ns`` if it has one)."""
        self.count += 1
        self.first_ns = t_ns if self.first_ns is None else min(self.first_ns, t_ns)
        self.last_ns = t_ns if self.last_ns is None else max(self.last_ns, t_ns)
        if stamp_ns is not None:
            self.first_stamp_ns = (stamp_ns if self.first_stamp_ns is None
                                   else min(self.first_stamp_ns, stamp_ns))
            self.last_stamp_ns = (stamp_ns if self.last_stamp_ns is None
                                  else max(self.last_stamp_ns, stamp_ns))


@dataclass
class SalvageReport:
    """Result of :func:`salvage_bag`."""

    source: Path
    output: Path
    storage: str
    topics: dict[str, TopicSalvage]
    discarded_bytes: int = 0
    was_complete: bool = False
    flush_period: float | None = None
    missing: list[str] = field(default_factory=list)

    @property
    def total(self) -> int:
        """Messages recovered, all topics."""
        return sum(t.count for t in self.topics.values())

    def counts(self) -> dict[str, int]:
        """Messages recovered per topic."""
        return {name: t.count for name, t in self.topics.items()}

    def text(self) -> str:
        """Human-readable summary: per-topic counts and ranges, then what is missing."""
        lines = [f'salvaged {self.source} -> {self.output} ({self.storage}): '
                 f'{self.total} messages'
                 + (' (the source was complete)' if self.was_complete else '')]
        for t in sorted(self.topics.values(), key=lambda t: t.topic):
            rng = ('' if t.first_ns is None
                   else f'  received {_s(t.first_ns)} .. {_s(t.last_ns)} s')
            if t.first_stamp_ns is not None:
                rng += f', stamps {_s(t.first_stamp_ns)} .. {_s(t.last_stamp_ns)} s'
            lines.append(f'  {t.topic} ({t.msgtype}): {t.count}{rng}')
        if self.discarded_bytes:
            lines.append(f'  discarded {self.discarded_bytes} bytes of an unfinished record at '
                         'the end of the file')
        lines += [f'  missing: {m}' for m in self.missing]
        return '\n'.join(lines)


def _s(ns: int | None) -> str:
    """Seconds with ns digits; a wall-clock time (after 2001) also as UTC date and time."""
    if ns is None:
        return 'n/a'
    text = f'{ns / _NS:.9f}'
    if ns > 10**18:
        from datetime import UTC, datetime

        text += datetime.fromtimestamp(ns / _NS, UTC).strftime(' (%Y-%m-%d %H:%M:%S.%f UTC)')
    return text


@dataclass
class _Conn:
    topic: str
    msgtype: str
    msgdef: str
    rihs01: str
    encoding: str
    qos: str
    stamped: bool


def _stamped(msgdef: str) -> bool:
    """Whether the first field of a ``ros2msg`` definition is a ``std_msgs/Header``."""
    for line in msgdef.splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            return line.split()[0] in ('std_msgs/Header', 'std_msgs/msg/Header', 'Header')
    return False


def _header_stamp(data: bytes) -> int | None:
    """Stamp of a CDR message whose first field is a Header (4-byte encapsulation, sec, nsec)."""
    if len(data) < 12:
        return None
    sec, nsec = struct.unpack_from('<iI' if data[1] == 1 else '>iI', data, 4)
    return sec * _NS + nsec


# -- MCAP ---------------------------------------------------------------------------------------
def _mcap_frames(data: bytes) -> tuple[list[tuple[int, bytes]], int, bool]:
    """Complete top-level records ``(opcode, body)``; bytes left over; whether a footer ended it.

    A record whose length runs past the end of the file is the one the kill cut: it and what
    follows are left over.
    """
    if data[:8] != _MAGIC:
        raise SalvageError('not an MCAP file (bad magic)')
    pos, frames = 8, []
    while pos + 9 <= len(data):
        op = data[pos]
        (length,) = struct.unpack_from('<Q', data, pos + 1)
        end = pos + 9 + length
        if end > len(data):
            break
        frames.append((op, data[pos + 9:end]))
        pos = end
        if op == Opcode.FOOTER:
            return frames, 0, True
    return frames, len(data) - pos, False


def _read_mcap(path: Path) -> tuple[dict[int, _Conn], Iterator[tuple[int, int, bytes]], int]:
    """Return connections by channel id, messages ``(channel, log_time, data)``, bytes left."""
    frames, left, _footer = _mcap_frames(path.read_bytes())
    schemas: dict[int, Schema] = {}
    conns: dict[int, _Conn] = {}
    records: list[Any] = []
    for op, body in frames:
        stream = ReadDataStream(BytesIO(body))
        if op == Opcode.DATA_END:
            break  # the summary repeats what the data section holds
        if op == Opcode.CHUNK:
            records += breakup_chunk(Chunk.read(stream), validate_crc=True)
        elif op == Opcode.SCHEMA:
            records.append(Schema.read(stream))
        elif op == Opcode.CHANNEL:
            records.append(Channel.read(stream))
        elif op == Opcode.MESSAGE:
            records.append(Message.read(stream, len(body)))
    messages: list[tuple[int, int, bytes]] = []
    for rec in records:
        if isinstance(rec, Schema):
            schemas[rec.id] = rec
        elif isinstance(rec, Channel) and rec.id not in conns:
            schema = schemas.get(rec.schema_id)
            if schema is None:
                raise SalvageError(f'{path}: channel {rec.topic} has no schema record')
            msgdef = schema.data.decode('utf8')
            conns[rec.id] = _Conn(rec.topic, schema.name, msgdef,
                                  rec.metadata.get('topic_type_hash', ''), rec.message_encoding,
                                  rec.metadata.get('offered_qos_profiles', ''), _stamped(msgdef))
        elif isinstance(rec, Message):
            if rec.channel_id not in conns:
                raise SalvageError(f'{path}: message on channel {rec.channel_id} before its '
                                   'channel record')
            messages.append((rec.channel_id, rec.log_time, rec.data))
    return conns, iter(messages), left


# -- SQLite3 ------------------------------------------------------------------------------------
def _read_sqlite(path: Path, tmp: Path) -> tuple[dict[int, _Conn],
                                                   Iterator[tuple[int, int, bytes]], int]:
    """Read a ``.db3`` like :func:`_read_mcap` (copied with its WAL into ``tmp`` first)."""
    copy = tmp / path.name
    for suffix in ('', '-wal'):
        src = path.with_name(path.name + suffix)
        if src.exists():
            shutil.copyfile(src, copy.with_name(copy.name + suffix))
    try:
        db = sqlite3.connect(f'file:{copy}', uri=True)
        defs = {row[0]: (row[1], row[2]) for row in db.execute(
            'SELECT topic_type, encoded_message_definition, type_description_hash '
            'FROM message_definitions')}
        conns: dict[int, _Conn] = {}
        for cid, name, msgtype, fmt, qos, digest in db.execute(
                'SELECT id, name, type, serialization_format, offered_qos_profiles, '
                'type_description_hash FROM topics'):
            msgdef = defs.get(msgtype, ('', ''))[0]
            conns[cid] = _Conn(name, msgtype, msgdef, digest or defs.get(msgtype, ('', ''))[1],
                               fmt, qos, _stamped(msgdef))
        rows = db.execute('SELECT topic_id, timestamp, data FROM messages ORDER BY id').fetchall()
        db.close()
    except sqlite3.DatabaseError as exc:
        raise SalvageError(f'{path}: unreadable SQLite3 database: {exc}') from None
    return conns, iter((int(c), int(t), bytes(d)) for c, t, d in rows), 0


def _decompress(data: bytes) -> bytes:
    """Undo the recorder's message-level zstd (SQLite3 ``compression: zstd``)."""
    if data[:4] != _ZSTD_MAGIC:
        return data
    return DECOMPRESSORS['zstd'](data, 0)


def _json(path: Path) -> dict[str, Any]:
    try:
        data = json.loads(path.read_text(encoding='utf8'))
    except (OSError, json.JSONDecodeError):
        return {}
    return data if isinstance(data, dict) else {}


def salvage_bag(source: str | Path, output: str | Path) -> SalvageReport:
    """Copy every recovered message of the bag ``source`` into a new bag ``output``.

    Parameters
    ----------
    source : str or Path
        Bag directory (complete or left by a killed recorder) or its storage file.
    output : str or Path
        Bag directory to create; must not exist.

    Raises
    ------
    SalvageError
        No storage file, an unreadable one, or an existing ``output``.

    """
    src = Path(source).expanduser()
    if src.is_file():
        src = src.parent
    out = Path(output).expanduser()
    if not src.is_dir():
        raise SalvageError(f'{src}: no such bag directory')
    if out.exists():
        raise SalvageError(f'{out} exists already; refusing to overwrite it')
    files = sorted(src.glob('*.mcap')) + sorted(src.glob('*.db3'))
    if len(files) != 1:
        raise SalvageError(f'{src}: expected one .mcap or .db3 file, found '
                           f'{[f.name for f in files] or "none"}')
    storage = files[0]
    info = _json(src / RECORDER_INFO)
    config = _json(src / 'run_config.json')
    with tempfile.TemporaryDirectory(prefix='salvage-') as tmp:
        if storage.suffix == '.mcap':
            conns, messages, left = _read_mcap(storage)
            plugin = StoragePlugin.MCAP
        else:
            conns, messages, left = _read_sqlite(storage, Path(tmp))
            plugin = StoragePlugin.SQLITE3
        report = SalvageReport(src, out, plugin.name.lower(), {}, discarded_bytes=left,
                               was_complete=(src / 'metadata.yaml').is_file(),
                               flush_period=info.get('flush_period'))
        writer = Writer(out, version=9, storage_plugin=plugin)
        writer.open()
        try:
            wconns = {}
            for cid, c in conns.items():
                wconns[cid] = writer.add_connection(
                    c.topic, c.msgtype, msgdef=c.msgdef, rihs01=c.rihs01 or 'RIHS01_unknown',
                    serialization_format=c.encoding or 'cdr',
                    offered_qos_profiles=parse_qos(c.qos) if c.qos else ())
                report.topics[c.topic] = TopicSalvage(c.topic, c.msgtype)
            for cid, t_ns, raw in messages:
                data = _decompress(raw)
                writer.write(wconns[cid], t_ns, data)
                report.topics[conns[cid].topic].add(
                    t_ns, _header_stamp(data) if conns[cid].stamped else None)
            if config:
                writer.set_custom_data('run_config', json.dumps(config, sort_keys=True))
            writer.close()
        except BaseException:
            writer.abort()
            raise
    for name in ('run_config.json', RECORDER_INFO):
        if (src / name).is_file():
            shutil.copyfile(src / name, out / name)
    report.missing = _missing(report, config)
    return report


def _missing(report: SalvageReport, config: dict[str, Any]) -> list[str]:
    """Describe what the source lost: after its last flush; the unrecovered step stamps."""
    if report.was_complete:
        return []
    ends = [t.last_ns for t in report.topics.values() if t.last_ns is not None]
    period = report.flush_period
    bound = f'at most its flush_period = {period:g} s' if period else 'an unknown span'
    last = f'{_s(max(ends))} s (receive time)' if ends else 'it opened the bag'
    out = [f'everything the recorder received after {last}, its last flush: {bound} '
           'before it died']
    js = report.topics.get('/joint_states')
    h, duration = config.get('h'), config.get('duration')
    if isinstance(h, (int, float)) and isinstance(duration, (int, float)) and h > 0:
        n_total = int(round(duration / h)) + 1  # states 0..N
        n_have = 0 if js is None or js.last_stamp_ns is None else (
            int(round(js.last_stamp_ns / _NS / h)) + 1)
        if n_have < n_total:
            first = n_have * h
            out.append(f'/joint_states stamps {first:.9f} .. {duration:.9f} s '
                       f'({n_total - n_have} of {n_total} states)')
    return out


def salvage_main(source: str | Path, output: str | Path) -> int:
    """``scripts/analyze --salvage BAG --out FIXED``: print the report; exit status 0 or 2."""
    import sys

    try:
        report = salvage_bag(source, output)
    except SalvageError as exc:
        print(f'analyze: error: {exc}', file=sys.stderr)
        return 2
    print(report.text())
    return 0
