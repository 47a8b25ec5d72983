"""Crash-safe rosbag2 writer: what it has flushed survives a SIGKILL of the writing process.

:class:`DurableWriter` is ``rosbags.rosbag2.Writer`` (which builds ``metadata.yaml`` on close)
with two storage plugins that put data on disk on demand (:meth:`DurableWriter.flush`) instead
of only when a 1 MiB MCAP chunk fills up or the SQLite3 transaction is committed at close:

* MCAP (:class:`FlushingMcapStorage`): the schema and channel records of a connection are
  written to the data section (outside any chunk) and flushed when the connection is added, so
  every chunk after them can be decoded even if the file has no summary. ``flush()`` closes the
  pending chunk (chunk record + its message indexes, the layout the summary's chunk indexes
  describe) and flushes the file. Each channel's metadata carries ``offered_qos_profiles`` and
  ``topic_type_hash`` (RIHS01), so a salvaged bag keeps the type hashes.
* SQLite3 (:class:`CommittingSqlite3Storage`): the database is in WAL mode; the schema,
  message definitions and topics are committed as soon as they are added and ``flush()``
  commits the open transaction. A kill in the middle of a commit leaves an incomplete WAL frame
  that SQLite ignores on the next open: the database holds every committed message. ``close``
  checkpoints the WAL and switches back to a rollback journal, so a closed bag is one ``.db3``.

A SIGKILL ends the process, not the kernel: bytes handed to ``write(2)`` are in the page cache
and reach the file. Power loss or an OS crash is another matter: with ``fsync=True`` every
flush also waits for the disk (``os.fsync``; SQLite ``synchronous=FULL``).
"""

from __future__ import annotations

import os
from io import BytesIO
from pathlib import Path
from typing import Any

from rosbags.interfaces import Connection, ConnectionExtRosbag2
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionMode
from rosbags.rosbag2.storage_mcap import (
    Channel,
    McapWriter,
    Schema,
    write_channel,
    write_schema,
    write_string,
)
from rosbags.rosbag2.storage_sqlite3 import Sqlite3Writer

__all__ = ['RECORDER_INFO', 'CommittingSqlite3Storage', 'DurableWriter', 'FlushingMcapStorage']

#: File the recorder writes beside the storage when it opens a bag (flush period, storage).
RECORDER_INFO = 'recorder.json'


class FlushingMcapStorage(McapWriter):
    """rosbags' MCAP storage with schemas/channels outside chunks and an explicit flush."""

    fsync = False

    def configure(self, *, fsync: bool) -> None:
        """Whether every flush also waits for the disk (``os.fsync``)."""
        self.fsync = fsync

    def add_msgtype(self, connection: Connection) -> None:
        """Write the schema record of ``connection.msgtype`` to the data section, flushed."""
        fmt = 'ros2idl' if connection.msgdef.data.startswith('=' * 80 + '\nIDL: ') else 'ros2msg'
        schema = Schema(len(self.schemas) + 1, connection.msgtype, fmt, connection.msgdef.data)
        self.schemas.append(schema)
        write_schema(self.bio, schema)
        self._sync()

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Write the channel record (QoS and RIHS01 hash in its metadata), flushed."""
        meta = BytesIO()
        for key, value in (('offered_qos_profiles', offered_qos_profiles),
                           ('topic_type_hash', connection.digest)):
            write_string(meta, key)
            write_string(meta, value)
        ext = connection.ext
        encoding = ext.serialization_format if isinstance(ext, ConnectionExtRosbag2) else 'cdr'
        channel = Channel(connection.id, connection.msgtype, connection.topic, encoding,
                          meta.getvalue())
        self.channels.append(channel)
        self.channel_stats[connection.id] = 0
        write_channel(self.bio, channel, self.schemas)
        self._sync()

    #: Whether the last :meth:`write` put everything on disk (it closed a full chunk).
    last_write_flushed = False

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> None:
        """Append a message to the pending chunk; a chunk past 1 MiB is written."""
        before = len(self.chunks)
        super().write(connection, timestamp, data)
        self.last_write_flushed = len(self.chunks) != before
        if self.last_write_flushed:  # the base class closed the full chunk
            self._sync()

    def flush(self) -> None:
        """Close the pending chunk (if it holds a message) and flush the file."""
        if self.chunk.msgs:
            self.close_chunk()
        self._sync()

    def _sync(self) -> None:
        self.bio.flush()
        if self.fsync:
            os.fsync(self.bio.fileno())


class CommittingSqlite3Storage(Sqlite3Writer):
    """rosbags' SQLite3 storage in WAL mode, committing definitions at once and on flush."""

    def __init__(self, path: Path, compression: CompressionMode) -> None:
        super().__init__(path, compression)  # creates and commits the schema
        self.conn.execute('PRAGMA journal_mode=WAL')
        self.configure(fsync=False)

    def configure(self, *, fsync: bool) -> None:
        """``synchronous=FULL`` (wait for the disk on commit) or ``NORMAL`` (WAL: crash-safe)."""
        self.conn.execute(f'PRAGMA synchronous={"FULL" if fsync else "NORMAL"}')

    def add_connection(self, connection: Connection, offered_qos_profiles: str) -> None:
        """Insert the topic and commit it with its message definition."""
        super().add_connection(connection, offered_qos_profiles)
        self.conn.commit()

    #: Messages are committed by :meth:`flush` only.
    last_write_flushed = False

    def flush(self) -> None:
        """Commit the messages inserted since the last flush."""
        self.conn.commit()

    def close(self, version: int, metadata: str) -> None:
        """Insert the metadata row, commit, checkpoint the WAL into the ``.db3`` and close."""
        self.cursor.execute('INSERT INTO metadata(metadata_version, metadata) VALUES(?, ?)',
                            (version, metadata))
        self.conn.commit()
        self.conn.execute('PRAGMA wal_checkpoint(TRUNCATE)')
        self.conn.execute('PRAGMA journal_mode=DELETE')
        self.conn.execute('PRAGMA optimize')
        self.conn.close()


class DurableWriter(Writer):
    """``rosbags.rosbag2.Writer`` whose storage can be flushed (see the module docstring).

    Parameters
    ----------
    path : Path or str
        Bag directory to create (must not exist).
    storage_plugin : StoragePlugin
        ``StoragePlugin.MCAP`` or ``StoragePlugin.SQLITE3``.
    fsync : bool
        Also wait for the disk on every flush (power-loss safety; not needed for a SIGKILL).

    """

    STORAGE_PLUGINS: Any = {StoragePlugin.MCAP: FlushingMcapStorage,
                            StoragePlugin.SQLITE3: CommittingSqlite3Storage}

    def __init__(self, path: Path | str, *, storage_plugin: StoragePlugin,
                 fsync: bool = False) -> None:
        super().__init__(path, version=9, storage_plugin=storage_plugin)
        self.fsync = bool(fsync)
        #: Messages per connection id that are on disk (as of the last flush).
        self.flushed_counts: dict[int, int] = {}

    def open(self) -> None:
        """Create the bag directory and the storage file."""
        super().open()
        assert self.storage is not None
        self.storage.configure(fsync=self.fsync)  # type: ignore[attr-defined]

    def add_connection(self, topic: str, msgtype: str, **kwargs: Any) -> Connection:
        """Add a connection; its definition is on disk when this returns."""
        conn = super().add_connection(topic, msgtype, **kwargs)
        self.flushed_counts[conn.id] = 0
        return conn

    def write(self, connection: Connection, timestamp: int, data: bytes | memoryview) -> bool:
        """Write a message; returns whether the storage flushed everything by itself with it."""
        storage = self.storage
        super().write(connection, timestamp, data)
        assert storage is not None
        if not storage.last_write_flushed:  # type: ignore[attr-defined]
            return False
        self.flushed_counts = dict(self.counts)
        return True

    def flush(self) -> None:
        """Put every message written so far on disk (see the storage plugins)."""
        if self.storage is None:
            return
        self.storage.flush()  # type: ignore[attr-defined]
        self.flushed_counts = dict(self.counts)

    def unflushed(self) -> int:
        """Messages written but not yet flushed."""
        return sum(self.counts.values()) - sum(self.flushed_counts.values())
