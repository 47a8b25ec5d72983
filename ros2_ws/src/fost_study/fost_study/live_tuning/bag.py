"""One crash-safe rosbag2 (MCAP) per live-tuning episode: what the tuner saw and did.

``tune_live --bag DIR`` writes ``DIR/episode_NNNN`` for every episode it plays (the start gains
are episode 0), with :class:`fost_study.bag_writer.DurableWriter`, bag time = the arm's stamps:

* ``/joint_states`` (``sensor_msgs/msg/JointState``): the measured positions (rad) of every
  sample the episode used, the state before its first step included;
* ``/fost_controller/commands`` (``std_msgs/msg/Float64MultiArray``): the command that
  answered each of them (N·m, joint order);
* ``/tune_live/reference`` (``sensor_msgs/msg/JointState``): the controller's reference at
  each sample (rad; the tuner's copy of its schedule, fed the same trajectories);
* ``/tune_live/episode`` (``std_msgs/msg/String``): the episode's record entry as JSON (gains,
  OBF or the abort), stamped at the episode's last sample.

A bag is closed before the record lists its episode, so a run killed mid-episode leaves at most
that episode's bag unfinished; the resumed run plays the episode again and writes it anew.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from fost_study.live_tuning.backend import Samples

__all__ = ['EPISODE_TOPICS', 'EpisodeBags']

#: Topic -> message type of an episode bag.
EPISODE_TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/fost_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/tune_live/reference': 'sensor_msgs/msg/JointState',
    '/tune_live/episode': 'std_msgs/msg/String',
}

_NS = 1_000_000_000


class EpisodeBags:
    """Writes ``root/episode_NNNN`` bags; ``joints`` name the columns of the samples."""

    def __init__(self, root: Path, joints: Sequence[str]) -> None:
        from fost_study.analysis.typestore import project_typestore

        self.root = Path(root)
        self.joints = [str(j) for j in joints]
        self.root.mkdir(parents=True, exist_ok=True)
        self._ts = project_typestore()

    def path(self, index: int) -> Path:
        """Return the bag directory of episode ``index``."""
        return self.root / f'episode_{index:04d}'

    def _joint_state(self, ns: int, values: NDArray[np.float64]) -> bytes:
        t = self._ts.types
        header = t['std_msgs/msg/Header'](stamp=t['builtin_interfaces/msg/Time'](
            sec=ns // _NS, nanosec=ns % _NS), frame_id='')
        empty = np.zeros(0, dtype=np.float64)
        msg = t['sensor_msgs/msg/JointState'](header=header, name=self.joints,
                                               position=np.asarray(values, dtype=np.float64),
                                               velocity=empty, effort=empty)
        return self._ts.serialize_cdr(msg, 'sensor_msgs/msg/JointState')

    def _command(self, values: NDArray[np.float64]) -> bytes:
        t = self._ts.types
        layout = t['std_msgs/msg/MultiArrayLayout'](dim=[], data_offset=0)
        msg = t['std_msgs/msg/Float64MultiArray'](layout=layout,
                                                  data=np.asarray(values, dtype=np.float64))
        return self._ts.serialize_cdr(msg, 'std_msgs/msg/Float64MultiArray')

    def write(self, index: int, samples: Samples, reference: NDArray[np.float64],
              entry: dict[str, Any]) -> Path:
        """Write episode ``index``: its samples, ``reference`` (one row per sample), ``entry``."""
        from rosbags.rosbag2 import StoragePlugin

        from fost_study.bag_writer import DurableWriter

        path = self.path(index)
        if path.exists():  # an episode a killed run did not finish: played again
            shutil.rmtree(path)
        writer = DurableWriter(path, storage_plugin=StoragePlugin.MCAP, fsync=False)
        writer.open()
        try:
            conn = {topic: writer.add_connection(topic, msgtype, typestore=self._ts)
                    for topic, msgtype in EPISODE_TOPICS.items()}
            stamps = [round(float(t) * _NS) for t in samples.t]
            for k, ns in enumerate(stamps):
                writer.write(conn['/joint_states'], ns, self._joint_state(ns, samples.theta[k]))
                writer.write(conn['/fost_controller/commands'], ns, self._command(samples.u[k]))
                writer.write(conn['/tune_live/reference'], ns,
                             self._joint_state(ns, reference[k]))
            text = json.dumps(entry, allow_nan=False)
            msg = self._ts.types['std_msgs/msg/String'](data=text)
            writer.write(conn['/tune_live/episode'], stamps[-1] if stamps else 0,
                         self._ts.serialize_cdr(msg, 'std_msgs/msg/String'))
        finally:
            writer.close()
        return path
